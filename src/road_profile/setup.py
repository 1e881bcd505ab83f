from glob import glob

from setuptools import find_packages, setup

package_name = 'road_profile'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    package_data={package_name: ['data/*']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/docs', glob('docs/*.md')),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    # `colcon test` runs pytest on test/ (the Jazzy ament_python template's marker)
    extras_require={'test': ['pytest']},
    maintainer='Ride comfort toolkit maintainers',
    maintainer_email='ridecomfort@example.com',
    description='ISO 8608 road profiles: classes, synthesis, measured-profile processing, road node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'road_profile_node = road_profile.road_node:main',
        ],
    },
)
