"""Build script of the vaa_ros2cli ament_python package."""

from setuptools import find_packages, setup

PACKAGE = 'vaa_ros2cli'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='VAA stack maintainers',
    maintainer_email='maintainers@vaa-stack.org',
    description=(
        'The ros2 command subset of the pip environment: topic, bag, param, '
        'interface and node verbs with the grammar of ros2cli.'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
        ],
    },
)
