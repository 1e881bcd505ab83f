"""The vectorised CDR encoders against rclpy: the same length as rclpy's serialisation of the
same message (cut to the exact CDR length, ride_bag.cdr), every field equal after rclpy's
deserialisation, and every byte equal but the alignment padding (which Fast CDR leaves
unwritten, so rclpy's bytes there are whatever the buffer held)."""

import numpy as np
import pytest

from ride_bag.cdr.encode import header_messages, imu_messages, joint_state_messages
from ridecomfort_ros import messages


def _stamp(msg, ns):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(ns), 1_000_000_000)


def assert_same_message(ours: bytes, msg):
    from rclpy.serialization import deserialize_message
    theirs = messages.serialize(msg)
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


@pytest.mark.parametrize('frame_id', ['', 'road', 'car1/road_frame'])
@pytest.mark.parametrize('n', [0, 1, 2, 50])
def test_path_equals_rclpy_and_decodes(frame_id, n):
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path

    from ride_bag.cdr.encode import path_message
    from ride_bag.cdr.path import decode_path
    rng = np.random.default_rng(n)
    stamps = 12_345_678_901 + np.arange(n) * 5_000_000
    pos = rng.normal(size=(n, 3))
    ours = path_message(stamps, pos, frame_id)
    m = Path()
    m.header.frame_id = frame_id
    if n:
        _stamp(m, stamps[0])
    for i in range(n):
        pose = PoseStamped()
        _stamp(pose, stamps[i])
        pose.header.frame_id = frame_id
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in pos[i])
        pose.pose.orientation.w = 1.0
        m.poses.append(pose)
    assert_same_message(ours, m)
    # the decoder reads rclpy's own bytes (and ours), also with a different frame_id per pose
    got_t, got_p = decode_path(messages.serialize(m))
    np.testing.assert_array_equal(got_t, stamps)
    np.testing.assert_array_equal(got_p, pos.reshape(-1, 3))
    if n > 1:
        m.poses[0].header.frame_id = 'x' * 7
        got_t, got_p = decode_path(messages.serialize(m))
        np.testing.assert_array_equal(got_p, pos)


def test_path_decoder_refuses_garbage():
    from ride_bag.cdr.path import decode_path
    with pytest.raises(ValueError, match='nav_msgs/Path'):
        decode_path(b'\x00\x01\x00\x00' + b'\xff' * 40)
    with pytest.raises(ValueError):
        decode_path(b'\x00\x01')


def test_tf_equals_rclpy():
    from geometry_msgs.msg import TransformStamped
    from tf2_msgs.msg import TFMessage

    from ride_bag.cdr.encode import tf_messages
    rng = np.random.default_rng(4)
    frames = [('road', 'base_link'), ('base_link', 'seat'), ('car1/base_link', 'car1/front_wheel')]
    n = 6
    stamps = 3_000_000_007 + np.arange(n) * 20_000_000
    tr, rot = rng.normal(size=(n, 3, 3)), rng.normal(size=(n, 3, 4))
    ours = tf_messages(stamps, frames, tr, rot)
    for i in range(n):
        m = TFMessage()
        for j, (parent, child) in enumerate(frames):
            t = TransformStamped()
            _stamp(t, stamps[i])
            t.header.frame_id, t.child_frame_id = parent, child
            translation = t.transform.translation
            translation.x, translation.y, translation.z = (float(v) for v in tr[i, j])
            q = t.transform.rotation
            q.x, q.y, q.z, q.w = (float(v) for v in rot[i, j])
            m.transforms.append(t)
        assert_same_message(ours[i], m)
