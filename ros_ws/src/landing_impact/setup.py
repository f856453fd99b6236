from setuptools import find_packages, setup

package_name = 'landing_impact'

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
    description='Landing impact: the drop-test plant of thesis Sec. 3.4 and its coupling to the oleo-pneumatic strut.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'drop_test_node = landing_impact.drop_test_node:main',
            'test_machine_node = landing_impact.test_machine_node:main'
        ],
    },
)
