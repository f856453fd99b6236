from setuptools import find_packages, setup

package_name = 'hils_bridge'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml', 'PROTOCOL.md']),
        ('share/' + package_name + '/config', ['config/calibration.yaml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='MR suspension maintainers',
    maintainer_email='maintainers@mr-suspension.dev',
    description='HILS bridge (thesis ch. 6): lifecycle node with the damper topics over rig I/O; UDP rig simulator.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'hils_bridge_node = hils_bridge.bridge_node:main',
            'udp_rig_sim = hils_bridge.udp_rig_sim:main',
        ],
    },
)
