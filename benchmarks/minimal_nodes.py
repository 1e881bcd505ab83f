"""Minimal rclpy twins of the suite's nodes, the reference of ``bench_startup``.

Each twin is the plain rclpy idiom (``rclpy.init``, one ``Node``, ``rclpy.spin``) with the
same node name, publishers, subscriptions, services and action server as the node it stands
for (same message types, topic names and QoS from :mod:`ride_common.names`), and the
least behaviour that shows it is ready from outside: the road twin publishes a Path once
``road/profile`` has a subscriber, the vehicle twin answers a road block with a seat Imu, the
comfort and recorder twins answer a seat Imu with ``~/progress``, the optimiser twin accepts a
goal, the player twin publishes an Imu once its topic has a subscriber. No parameters, no
numerics, no imports beyond rclpy and the message packages.

    python benchmarks/minimal_nodes.py ROLE        # road vehicle comfort optimizer recorder player
    python benchmarks/minimal_nodes.py hello NAME  # publishes std_msgs/Header on NAME/hello
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from ride_common import names
from ridecomfort_ros import profiles
from ridecomfort_ros.transport import configure_transport

#: The player twin's topic (the bag ``bench_startup`` writes for the player holds it).
PLAYED_TOPIC = '/vehicle/seat/imu'


def road(node: Node):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Header
    from std_srvs.srv import Trigger
    pub = node.create_publisher(Path, names.ROAD_PROFILE, profiles.ROAD_QOS)
    node.create_publisher(Clock, names.CLOCK, 10)
    for topic in names.PACE_TOPICS:
        node.create_subscription(Header, topic, lambda msg: None, profiles.PROGRESS_QOS)
    node.create_service(Trigger, '~/restart', lambda request, response: response)

    def tick():
        if pub.get_subscription_count() >= 1:
            pub.publish(Path(poses=[PoseStamped() for _ in range(50)]))
    node.create_timer(0.002, tick)


def vehicle(node: Node):
    from nav_msgs.msg import Path
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from std_srvs.srv import Trigger
    from tf2_msgs.msg import TFMessage
    seat = node.create_publisher(Imu, names.SEAT_IMU, profiles.STREAM_QOS)
    node.create_publisher(Imu, names.BODY_FRONT_IMU, profiles.STREAM_QOS)
    node.create_publisher(Imu, names.BODY_REAR_IMU, profiles.STREAM_QOS)
    node.create_publisher(JointState, names.AXLES, profiles.STREAM_QOS)
    node.create_publisher(JointState, names.STATE, profiles.STREAM_QOS)
    node.create_publisher(JointState, names.STATIC_TIRE_LOAD, profiles.LATCHED_QOS)
    progress = node.create_publisher(Header, names.PROGRESS, profiles.PROGRESS_QOS)
    node.create_publisher(TFMessage, names.TF, 100)
    node.create_publisher(TFMessage, names.TF_STATIC, profiles.LATCHED_QOS)
    node.create_service(Trigger, '~/reset', lambda request, response: response)

    def on_road(msg):
        seat.publish(Imu())
        progress.publish(Header())
    node.create_subscription(Path, names.ROAD_PROFILE, on_road, profiles.ROAD_QOS)


def comfort(node: Node):
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header
    from std_srvs.srv import Trigger

    from ride_comfort_interfaces.msg import ComfortMetrics, RideSafety
    node.create_publisher(DiagnosticArray, names.COMFORT_METRICS, profiles.STATUS_QOS)
    node.create_publisher(DiagnosticArray, names.DIAGNOSTICS, profiles.STATUS_QOS)
    node.create_publisher(ComfortMetrics, names.COMFORT_SEAT, profiles.STATUS_QOS)
    node.create_publisher(RideSafety, names.COMFORT_SAFETY, profiles.STATUS_QOS)
    progress = node.create_publisher(Header, names.PROGRESS, profiles.PROGRESS_QOS)
    node.create_subscription(Imu, names.SEAT_IMU, lambda msg: progress.publish(Header()), profiles.STREAM_QOS)
    node.create_subscription(JointState, names.AXLES, lambda msg: None, profiles.STREAM_QOS)
    node.create_subscription(JointState, names.STATIC_TIRE_LOAD, lambda msg: None, profiles.LATCHED_QOS)
    node.create_service(Trigger, '~/reset', lambda request, response: response)
    node.create_service(Trigger, '~/summary', lambda request, response: response)


def optimizer(node: Node):
    from rclpy.action import ActionServer
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    from ride_comfort_interfaces.action import Optimize
    node.create_publisher(String, names.OPTIMIZER_PROGRESS, 10)
    node.create_publisher(String, names.OPTIMIZER_RESULT, profiles.LATCHED_QOS)
    node.create_service(Trigger, '~/optimize', lambda request, response: response)

    def execute(goal):
        goal.succeed()
        return Optimize.Result(success=True)
    node.twin_action = ActionServer(node, Optimize, '~/optimize', execute)


def recorder(node: Node):
    from sensor_msgs.msg import Imu
    from std_msgs.msg import Header
    progress = node.create_publisher(Header, names.PROGRESS, profiles.PROGRESS_QOS)
    node.create_subscription(Imu, names.SEAT_IMU, lambda data: progress.publish(Header()), profiles.STREAM_QOS,
                             raw=True)


def player(node: Node):
    from sensor_msgs.msg import Imu
    from std_srvs.srv import Trigger
    pub = node.create_publisher(Imu, PLAYED_TOPIC, profiles.STREAM_QOS)
    node.create_service(Trigger, '~/pause', lambda request, response: response)
    node.create_service(Trigger, '~/resume', lambda request, response: response)

    def tick():
        if pub.get_subscription_count() >= 1:
            pub.publish(Imu())
    node.create_timer(0.005, tick)


def hello(node: Node):
    from std_msgs.msg import Header
    pub = node.create_publisher(Header, f'{node.get_name()}/hello', 10)
    node.create_timer(0.01, lambda: pub.publish(Header()))


#: role -> (node name, the twin's set-up)
TWINS = {
    'road': ('road_profile', road),
    'vehicle': ('halfcar_model', vehicle),
    'comfort': ('comfort_eval', comfort),
    'optimizer': ('suspension_optimizer', optimizer),
    'recorder': ('bag_recorder', recorder),
    'player': ('bag_player', player),
}


def main(argv: list[str]) -> None:
    role = argv[0]
    name, setup = (argv[1], hello) if role == 'hello' else TWINS[role]
    configure_transport()
    rclpy.init()
    node = Node(name)
    setup(node)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main(sys.argv[1:])
