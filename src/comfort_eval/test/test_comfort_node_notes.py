"""The comfort node's notes name its parameters, not the CLI's flags (in-process, real DDS).

The seat notes come from the same library as ``ridecomfort evaluate``'s, which prints
``give --units g`` for the record below; the node, whose parameter is ``units``, says
``give units g``.
"""

import numpy as np
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from test_comfort_node import FS, TIMEOUT, evaluated, publish_all, summary, wait_subscribed

from comfort_eval.comfort_eval_node import ComfortEvalNode
from ridecomfort_ros.testing import ros_graph

RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def test_a_record_in_g_is_named_with_the_units_parameter():
    n = 1200
    t = np.arange(n) / FS
    in_g = np.column_stack([np.zeros(n), np.zeros(n), 1.0 + 0.05 * np.sin(2 * np.pi * 4.0 * t)])
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[
            Parameter('axles_topic', value=''), Parameter('sample_rate_hz', value=FS)]))
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        wait_subscribed(g, node, pub)
        publish_all(g, pub, t, in_g)
        assert g.spin_until(lambda: evaluated(node, n), TIMEOUT)
        warnings = summary(g)['warnings']
    assert warnings == [
        'the seat IMU: the specific force is 1 m/s^2 (median magnitude), about 1: the record looks like it is '
        'in g, not m/s^2 (evaluated as m/s^2: 9.807 times too low); give units g']
