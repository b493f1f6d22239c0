import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'spline_stack'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'scenarios/*.yaml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.py')),
        (os.path.join('share', package_name, 'config'), glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spline-stack maintainers',
    description='Scenarios, the spline-stack command line (simulate, launch, record, replay, analyze) and launch files.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'spline-stack = spline_stack.cli:main',
            'recorder_node = spline_stack.nodes.recorder_node:main'
        ],
    },
)
