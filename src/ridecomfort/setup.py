from glob import glob

from setuptools import find_packages, setup

package_name = 'ridecomfort'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        # the workspace's parameter files (config/ at the top stays their source of truth)
        ('share/' + package_name + '/config', glob('../../config/*.yaml')),
        ('share/' + package_name + '/config/foxglove', glob('../../config/foxglove/*.json')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    # `colcon test` runs pytest on test/ (the Jazzy ament_python template's marker)
    extras_require={'test': ['pytest']},
    maintainer='Ride comfort toolkit maintainers',
    maintainer_email='ridecomfort@example.com',
    description='The ridecomfort application: the CLI (one module per verb over library pipelines), the '
                'report, the graph runner, the launch file and the installed parameter files.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ridecomfort = ridecomfort.cli:main',
        ],
    },
)
