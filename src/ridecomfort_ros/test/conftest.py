"""Set the DDS environment before anything imports rclpy: the suite's transport (loopback-only
sockets unless the caller chose otherwise) and a domain of this run's own."""

import os

from ridecomfort_ros.transport import configure_transport

configure_transport()
if 'ROS_DOMAIN_ID' not in os.environ:
    # 1..100: inside the range where every Fast DDS port of the domain is valid on Linux
    os.environ['ROS_DOMAIN_ID'] = str(1 + os.getpid() % 100)
