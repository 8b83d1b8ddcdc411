"""Build script of the vaa_controller ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'vaa_controller'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='VAA stack maintainers',
    maintainer_email='maintainers@vaa-stack.org',
    description=(
        'mc_att_vel_controller: the Lyapunov velocity controller (Bangura et '
        'al. 2015 Sec. 4), quaternion attitude control, mixer, manual/auto '
        'modes and failsafes.'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'mc_att_vel_controller = vaa_controller.mc_att_vel_controller_node:main',
        ],
    },
)
