import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'spline_msgs_py'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['py.typed', 'scenarios/*.yaml', 'runtime/*.xml']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='spline-stack maintainers',
    description='ROS 2 message types, conversions, topic/QoS table, runtime (rclpy or Cyclone DDS adapter) and MCAP bag tools.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            
        ],
    },
)
