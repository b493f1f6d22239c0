import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'spline_plant'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'scenarios/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spline-stack maintainers',
    description='Plant models (scalar, spacecraft fuel slosh, aircraft with synthetic jets), closed-loop engine and the plant simulator node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_node = spline_plant.nodes.plant_node:main'
        ],
    },
)
