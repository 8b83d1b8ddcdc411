"""Build script of the vaa_tools ament_python package."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'vaa_tools'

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
    description='Command-line tools of the VAA stack (the vaa command).',
    license='BSD-3-Clause',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'vaa = vaa_tools.cli:main',
            'foxglove_bridge = vaa_tools.foxglove_bridge_node:main',
        ],
    },
)
