from setuptools import find_packages, setup

package_name = 'mr_core'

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
    description=('The pure core of every block: block protocol, parameter specs, topic contract, compiled kernels, '
                 'command watchdog.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [

        ],
    },
)
