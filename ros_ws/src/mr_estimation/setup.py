from setuptools import find_packages, setup

package_name = 'mr_estimation'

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
    description='Accelerometer and travel sensor models, state estimators; sensor and state_estimator nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sensor_node = mr_estimation.sensor_node:main',
            'state_estimator = mr_estimation.state_estimator_node:main',
        ],
    },
)
