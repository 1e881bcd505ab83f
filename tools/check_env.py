"""``make check-env``: whether the project's environment works from this shell.

Loads rclpy and the suite's interface package (their libraries come from the venv's ROS wheels
and from ``.venv/lib``), sends one ``ride_comfort_interfaces/ComfortMetrics`` over DDS from one
node to another, and prints what it ran with as JSON; exit status 0 if the message arrived.
"""

from __future__ import annotations

import json
import os
import sys
import time


def main() -> int:
    from ridecomfort_ros.transport import configure_transport
    configure_transport()
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from ride_comfort_interfaces.msg import ComfortMetrics

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    received = []
    try:
        sender = Node('check_env_sender', context=context)
        receiver = Node('check_env_receiver', context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(sender)
        executor.add_node(receiver)
        topic = f'check_env_{os.getpid()}'
        pub = sender.create_publisher(ComfortMetrics, topic, 10)
        receiver.create_subscription(ComfortMetrics, topic, lambda msg: received.append(msg.aw), 10)
        deadline = time.monotonic() + 30.0
        while not received and time.monotonic() < deadline:
            if pub.get_subscription_count():
                pub.publish(ComfortMetrics(aw=0.5))
            executor.spin_once(timeout_sec=0.05)
    finally:
        context.try_shutdown()
    print(json.dumps({
        'received': bool(received), 'python': sys.executable, 'rclpy': rclpy.__file__,
        'interfaces': sys.modules['ride_comfort_interfaces'].__file__,
        'ROS_DOMAIN_ID': os.environ.get('ROS_DOMAIN_ID'), 'VIRTUAL_ENV': os.environ.get('VIRTUAL_ENV'),
        'LD_LIBRARY_PATH': [p for p in os.environ.get('LD_LIBRARY_PATH', '').split(os.pathsep) if p]}))
    return 0 if received else 1


if __name__ == '__main__':
    sys.exit(main())
