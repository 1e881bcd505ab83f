"""The vectorised CDR encoders against rclpy: the same length as rclpy's serialisation of the
same message (cut to the exact CDR length, ride_bag.cdr), every field equal after rclpy's
deserialisation, and every byte equal but the alignment padding (which Fast CDR leaves
unwritten, so rclpy's bytes there are whatever the buffer held)."""

import numpy as np
import pytest

from ride_bag import cdr
from ride_bag.encode import header_messages, imu_messages, joint_state_messages


def _stamp(msg, ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns), 1_000_000_000)


def assert_same_message(ours: bytes, msg):
    from rclpy.serialization import deserialize_message
    theirs = cdr.serialize(msg)
    assert len(ours) == len(theirs)
    back = deserialize_message(ours, type(msg))
    assert back == msg
    # every byte but padding: rclpy's bytes agree wherever ours are not zero padding
    differ = [i for i, (a, b) in enumerate(zip(ours, theirs)) if a != b]
    assert all(ours[i] == 0 for i in differ), differ


@pytest.mark.parametrize('frame_id', ['', 'seat', 'a_frame_id_of_odd_length'])
def test_imu_equals_rclpy(frame_id):
    from sensor_msgs.msg import Imu
    rng = np.random.default_rng(1)
    n = 25
    stamps = 1_700_000_000_123_456_789 + np.arange(n) * 5_000_000
    acc, gyro = rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    quat = rng.normal(size=(n, 4))
    ours = imu_messages(stamps, acc, gyro, quat, frame_id=frame_id)
    for i in range(n):
        m = Imu()
        _stamp(m, stamps[i])
        m.header.frame_id = frame_id
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = quat[i]
        m.orientation_covariance[0] = -1.0
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = gyro[i]
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = acc[i]
        assert_same_message(ours[i], m)


@pytest.mark.parametrize('fields', [('position', 'velocity', 'effort'), ('position',), ('effort',), ()])
def test_joint_state_equals_rclpy(fields):
    from sensor_msgs.msg import JointState
    rng = np.random.default_rng(2)
    names = ['front_suspension', 'rear_suspension', 'front_tire', 'rear']
    n = 12
    stamps = np.arange(n) * 1_000_003
    values = {f: rng.normal(size=(n, len(names))) for f in fields}
    ours = joint_state_messages(stamps, names, frame_id='base_link', **values)
    for i in range(n):
        m = JointState(name=names)
        _stamp(m, stamps[i])
        m.header.frame_id = 'base_link'
        for f in fields:
            setattr(m, f, values[f][i].tolist())
        assert_same_message(ours[i], m)


def test_header_equals_rclpy_and_negative_stamps_are_refused():
    from std_msgs.msg import Header
    h = Header(frame_id='x')
    h.stamp.sec, h.stamp.nanosec = 3, 7
    assert_same_message(header_messages([3_000_000_007], 'x')[0], h)
    with pytest.raises(ValueError, match='negative'):
        header_messages([-1])
