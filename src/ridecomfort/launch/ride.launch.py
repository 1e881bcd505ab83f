"""The suite's graph for a real ROS 2 Jazzy install: ``ros2 launch suspension_optimizer ride.launch.py``.

Starts road_profile_node, halfcar_model_node, comfort_eval_node and suspension_optimizer_node
with the parameter files installed with the workspace (share/halfcar_model/config), and
optionally bag_recorder_node (``record:=true``). The same graph runs without ``launch`` as
``ridecomfort graph`` (processes started by the suite itself).

Arguments: ``vehicle`` (vehicle parameter file), ``road_class``, ``source`` (iso | file),
``speed_kmh``, ``mode`` (fast | realtime), ``record``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    config = os.path.join(get_package_share_directory('halfcar_model'), 'config')
    vehicle = LaunchConfiguration('vehicle')
    road = {
        'source': LaunchConfiguration('source'),
        'road_class': LaunchConfiguration('road_class'),
        'speed_kmh': LaunchConfiguration('speed_kmh'),
        'mode': LaunchConfiguration('mode'),
    }
    return LaunchDescription([
        DeclareLaunchArgument('vehicle', default_value=os.path.join(config, 'emorv.yaml'),
                              description='vehicle parameter file'),
        DeclareLaunchArgument('source', default_value='iso', description='iso or file'),
        DeclareLaunchArgument('road_class', default_value='C', description='ISO 8608 class A-H'),
        DeclareLaunchArgument('speed_kmh', default_value='30.0', description='driving speed, km/h'),
        DeclareLaunchArgument('mode', default_value='realtime', description='fast or realtime'),
        DeclareLaunchArgument('record', default_value='false', description='record a bag'),
        Node(package='halfcar_model', executable='halfcar_model_node', name='halfcar_model',
             parameters=[vehicle, os.path.join(config, 'halfcar_model.yaml')], output='screen'),
        Node(package='comfort_eval', executable='comfort_eval_node', name='comfort_eval',
             parameters=[os.path.join(config, 'comfort_eval.yaml')], output='screen'),
        Node(package='suspension_optimizer', executable='suspension_optimizer_node', name='suspension_optimizer',
             parameters=[vehicle, os.path.join(config, 'suspension_optimizer.yaml')], output='screen'),
        Node(package='road_profile', executable='road_profile_node', name='road_profile',
             parameters=[os.path.join(config, 'road_profile.yaml'), road], output='screen'),
        Node(package='ride_bag', executable='bag_recorder_node', name='bag_recorder',
             parameters=[os.path.join(config, 'bag_recorder.yaml')], output='screen',
             condition=IfCondition(LaunchConfiguration('record'))),
    ])
