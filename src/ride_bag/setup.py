from glob import glob
import os
from pathlib import Path
import sys

from setuptools import Extension, find_packages, setup

package_name = 'ride_bag'


def ros_include_dirs() -> list[str]:
    """The ROS 2 headers of this environment (rcl, rmw, rcutils, rosidl...): the venv's ROS
    wheels or a ROS install on AMENT_PREFIX_PATH, each package in include/<pkg>/<pkg>/."""
    prefixes = [sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)]
    dirs = []
    for prefix in dict.fromkeys(p for p in prefixes if p):
        include = Path(prefix) / 'include'
        if include.is_dir():
            dirs += [str(d) for d in sorted(include.iterdir()) if (d / d.name).is_dir()]
            dirs.append(str(include))
    return dirs


# The recorder's compiled take loop; optional: without a compiler or the rcl headers the build
# goes on and the recorder uses rclpy's take (ride_bag.recorder_node says which it uses).
rcltake = Extension('ride_bag._rcltake', sources=['ride_bag/_rcltake.c'],
                    include_dirs=ros_include_dirs(), libraries=['dl'],
                    extra_compile_args=['-O2'], optional=True)

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    ext_modules=[rcltake],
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
