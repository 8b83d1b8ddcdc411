"""Build script of the ground_station_fsm ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'ground_station_fsm'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/web', glob('web/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='VAA stack maintainers',
    maintainer_email='maintainers@vaa-stack.org',
    description=(
        'Ground station: integer-state finite state machine with a terminal, '
        'trajectory generator and geofence, and the phone web bridge.'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'ground_station_fsm = ground_station_fsm.ground_station_fsm_node:main',
            'phone_bridge = ground_station_fsm.phone_bridge_node:main',
            'status_line = ground_station_fsm.status_line_node:main',
        ],
    },
)
