import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'spline_controller'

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
    description='B-spline approximators, adaptive laws, controllers and references; controller and reference nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'controller_node = spline_controller.nodes.controller_node:main',
            'reference_node = spline_controller.nodes.reference_node:main'
        ],
    },
)
