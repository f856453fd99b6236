from setuptools import find_packages, setup

package_name = 'mr_runtime'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='MR suspension maintainers',
    maintainer_email='maintainers@mr-suspension.dev',
    description=('The rclpy node layer of every block node: node runtime, process host, intra-process bus, schedules, '
                 'message I/O.'),
    license='Apache-2.0',
)
