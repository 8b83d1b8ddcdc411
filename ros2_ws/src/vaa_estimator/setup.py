"""Build script of the vaa_estimator ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'vaa_estimator'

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
        'av_estimator (coupled body/inertial nonlinear complementary filters, '
        'Bangura et al. 2015 Sec. 3) and mc_quat_pos_control (velocity from '
        'motion capture or GPS).'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'av_estimator = vaa_estimator.av_estimator_node:main',
            'mc_quat_pos_control = vaa_estimator.mc_quat_pos_control_node:main',
        ],
    },
)
