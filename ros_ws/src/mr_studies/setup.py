from setuptools import find_packages, setup

package_name = 'mr_studies'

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
    description='The thesis studies (chapters 3, 5 and 6) and their sweep, operating-point and report toolkit.',
    license='Apache-2.0',
    entry_points={
        # the verbs of `mrs study NAME` (a module with run(out, duration)) and `mrs tune-fl`
        'mrs.studies': [
            'sdof = mr_studies.sdof',
            'quarter-car = mr_studies.quarter_car',
            'landing = mr_studies.landing',
            'ch4 = mr_studies.ch4',
            'hils-sdof = mr_studies.hils_sdof',
            'hils-quarter-car = mr_studies.hils_quarter_car',
            'estimation = mr_studies.estimation',
        ],
        'mrs.tools': ['tune-fl = mr_studies.tune_fl'],
    },
)
