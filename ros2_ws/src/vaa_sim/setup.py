"""Build script of the vaa_sim ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'vaa_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/scenarios', glob('scenarios/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='VAA stack maintainers',
    maintainer_email='maintainers@vaa-stack.org',
    description=(
        'Simulated quadrotor: rigid-body physics with rotor drag and wind, '
        'IMU/magnetometer/ESC/Vicon sensors, the radio link emulation and '
        'faults.'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim = vaa_sim.sim_node:main',
            'radio_link = vaa_sim.radio_link_node:main',
        ],
    },
)
