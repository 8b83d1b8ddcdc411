"""Build script of the vaa_bag ament_python package."""

from setuptools import find_packages, setup

PACKAGE = 'vaa_bag'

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
        'rosbag2 bags in pure Python: MCAP writer, reader, stored-order scan, '
        'metadata, recovery of a killed recording.'
    ),
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
        ],
    },
)
