from glob import glob

from setuptools import find_packages, setup

package_name = 'ride_bag'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/docs', glob('docs/*.md')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    # `colcon test` runs pytest on test/ (the Jazzy ament_python template's marker)
    extras_require={'test': ['pytest']},
    maintainer='Ride comfort toolkit maintainers',
    maintainer_email='ridecomfort@example.com',
    description='rosbag2-compatible MCAP bags: writer, recorder and player nodes; a reader of rosbag2 '
                'MCAP and sqlite3 and of ROS 1 bags (fast Imu, JointState, Odometry paths).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_recorder_node = ride_bag.recorder_node:main',
            'bag_player_node = ride_bag.player_node:main',
        ],
    },
)
