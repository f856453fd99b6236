import os
from glob import glob

from setuptools import find_packages, setup

package_name = 'mr_bringup'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'config', 'scenarios'), glob('config/scenarios/*.yaml')),
        (os.path.join('share', package_name, 'config'), ['config/fastdds_localhost.xml', *glob('config/*.json')]),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='MR suspension maintainers',
    maintainer_email='maintainers@mr-suspension.dev',
    description='Scenarios, graph runner, bag recorder, offline engine and the mrs command line.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_recorder = mr_bringup.recorder_node:main',
            'graph_container = mr_bringup.container:main',
            'live_view = mr_bringup.live_view_node:main',
        ],
    },
)
