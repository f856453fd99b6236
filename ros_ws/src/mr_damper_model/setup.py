from setuptools import find_packages, setup

package_name = 'mr_damper_model'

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
    description='MR damper physics: the dynamic bi-viscous damper model and the ideal viscous damper; damper node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mr_damper_node = mr_damper_model.damper_node:main',
            'strut_node = mr_damper_model.strut_node:main',
            'valve_field_node = mr_damper_model.valve_field_node:main'
        ],
    },
)
