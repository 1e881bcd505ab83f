"""bag_recorder_node: in-process (private Context, the test spins the executor) and as a
process stopped with SIGINT and SIGTERM (SIGKILL: test_bag_crash.py); published messages counted
against the recorded ones, read back by rosbags.
Zero loss against a producer running as fast as it can, paced on the recorder's progress as
the road node is, with the recorder started before it and joining mid-stream; progress
reports, sim time and log time modes, parameter checks."""

from __future__ import annotations

import json
import os
from pathlib import Path
import signal
import struct
import sys
import time

import numpy as np
import pytest
from test_bag_format import VENV_BIN, assert_same, process, rosbags_store, spin_until, stop
import yaml

from ride_bag import BagReader, qos
from ride_bag.bag_recorder_node import BagRecorderNode
from ride_bag.bag_recording import cdr_stamp_ns
from ride_common.names import matches
from ridecomfort_ros import profiles
from ridecomfort_ros.messages import starts_with_stamp
from ridecomfort_ros.testing import ros_context


def _imu(i):
    from sensor_msgs.msg import Imu
    m = Imu()
    m.header.frame_id = 'seat_imu_link'
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(1_000_000_000 + i * 1_000_000, 10**9)
    m.linear_acceleration.x = float(i)
    m.linear_acceleration.z = 9.81
    return m


def test_topic_matching():
    prefixes = ['/road/', '/vehicle/', '/clock']
    assert matches('/vehicle/seat/imu', prefixes) and matches('/clock', prefixes)
    assert matches('/road/profile', prefixes) and not matches('/roadside', prefixes)
    assert not matches('/clockwork', prefixes) and not matches('/rosout', prefixes)


def test_recorder_in_process_zero_loss(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Path as PathMsg
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String
    out = tmp_path / 'inproc'
    n_imu = 6000
    with ros_context() as ctx:
        pub_node = Node('test_publisher', context=ctx)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        load_pub = pub_node.create_publisher(JointState, '/vehicle/static_tire_load', latched)
        load = JointState(name=['front', 'rear'], effort=[4200.0, 3900.0])
        load_pub.publish(load)                       # before the recorder exists
        imu_pub = pub_node.create_publisher(
            Imu, '/vehicle/seat/imu',
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        diag_pub = pub_node.create_publisher(DiagnosticArray, '/comfort/metrics',
                                             qos_profile_sensor_data)
        other_pub = pub_node.create_publisher(String, '/other/chatter', 10)
        rec = BagRecorderNode(context=ctx, parameter_overrides=[
            Parameter('output', value=str(out)), Parameter('discovery_period', value=0.1),
            Parameter('flush_period', value=0.2),
            Parameter('custom_data', value=['vehicle_id=car7', 'site = proving ground'])])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(pub_node)
        ex.add_node(rec)
        try:
            wanted = {'/vehicle/static_tire_load', '/vehicle/seat/imu', '/comfort/metrics'}
            assert spin_until(ex, lambda: wanted <= set(rec._subscriptions_by_topic)
                              and imu_pub.get_subscription_count() >= 1
                              and diag_pub.get_subscription_count() >= 1, 60.0)
            assert spin_until(ex, lambda: rec.received >= 1, 60.0)   # the latched message
            t0 = time.monotonic()
            for burst in range(n_imu // 500):        # bursts of 500 at full speed
                for i in range(burst * 500, (burst + 1) * 500):
                    imu_pub.publish(_imu(i))
                assert spin_until(ex, lambda: rec.received >= 1 + (burst + 1) * 500, 60.0)
            rate = n_imu / (time.monotonic() - t0)
            for _ in range(5):
                diag_pub.publish(DiagnosticArray())
                other_pub.publish(String(data='not recorded'))
            # best effort: at least one arrives (all five, as a rule)
            assert spin_until(ex, lambda: rec._state['/comfort/metrics'].count >= 1, 60.0)
            # a topic that appears while recording is picked up
            road_pub = pub_node.create_publisher(PathMsg, '/road/profile', 10)
            assert spin_until(ex, lambda: '/road/profile' in rec._subscriptions_by_topic
                              and road_pub.get_subscription_count() >= 1, 60.0)
            road_pub.publish(PathMsg())
            assert spin_until(ex, lambda: rec.writer.metadata.topics and any(
                t.name == '/road/profile' and t.message_count == 1
                for t in rec.writer.metadata.topics), 60.0)
            subs = rec._subscriptions_by_topic
            assert subs['/vehicle/static_tire_load'].qos_profile.durability == \
                DurabilityPolicy.TRANSIENT_LOCAL
            assert subs['/vehicle/seat/imu'].qos_profile.reliability == ReliabilityPolicy.RELIABLE
            assert subs['/vehicle/seat/imu'].qos_profile.depth == 10000   # default
            assert subs['/comfort/metrics'].qos_profile.reliability == \
                ReliabilityPolicy.BEST_EFFORT
        finally:
            rec.destroy_node()
            pub_node.destroy_node()
            ex.shutdown()
    print(f'in-process burst rate {rate:.0f} msg/s')
    from rosbags.rosbag2 import Reader
    store = rosbags_store()
    with Reader(out) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts['/vehicle/seat/imu'] == n_imu                 # zero loss
        assert counts['/vehicle/static_tire_load'] == 1
        assert 1 <= counts['/comfort/metrics'] <= 5                 # best effort
        assert '/other/chatter' not in counts
        qos_by_topic = {c.topic: c.ext.offered_qos_profiles for c in r.connections}
        seen = []
        for c, t, raw in r.messages():
            if c.topic == '/vehicle/seat/imu':
                seen.append(store.deserialize_cdr(raw, c.msgtype))
            elif c.topic == '/vehicle/static_tire_load':
                assert_same(load, store.deserialize_cdr(raw, c.msgtype))
    assert [int(m.linear_acceleration.x) for m in seen] == list(range(n_imu))
    # the recorder's custom_data in metadata.yaml, as rosbag2 writes it
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    # (beside the recorder's loss counters, ride_bag.loss)
    from ride_bag.loss import strip
    assert strip(info['custom_data']) == {'vehicle_id': 'car7', 'site': 'proving ground'}
    assert info['custom_data']['ride_bag.statistics'] == 'final'
    for i in (0, 1234, n_imu - 1):
        assert_same(_imu(i), seen[i])
    assert qos_by_topic['/vehicle/static_tire_load'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos_by_topic['/comfort/metrics'][0].reliability.name == 'BEST_EFFORT'
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    imu_entry = next(e for e in meta['topics_with_message_count']
                     if e['topic_metadata']['name'] == '/vehicle/seat/imu')
    assert imu_entry['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert imu_entry['topic_metadata']['type_description_hash'].startswith('RIHS01_7d9a00ff')


def _recorder(tmp_path, *params, cwd=None, env=None):
    args = [VENV_BIN / 'bag_recorder_node', '--ros-args', '-p', 'discovery_period:=0.1']
    for p in params:
        args += ['-p', p]
    return process(args, cwd=cwd or tmp_path, **({'env': {**os.environ, **env}} if env else {}))


def _wait(predicate, timeout: float, step: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True


def _publish_imu(n, rate, until_subscribed=60.0):
    """Publish n Imu messages at ``rate`` Hz (reliable) once a subscriber is matched; return
    once every subscriber has acknowledged them (destroying the publisher earlier could drop
    what is still in flight)."""
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    with ros_context() as ctx:
        node = Node('test_imu_publisher', context=ctx)
        try:
            pub = node.create_publisher(
                Imu, '/vehicle/seat/imu',
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            assert _wait(lambda: pub.get_subscription_count() > 0, until_subscribed), \
                'the recorder did not subscribe'
            t0 = time.perf_counter()
            for i in range(n):
                delay = t0 + i / rate - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)                # the publishing rate
                pub.publish(_imu(i))
            # acknowledgements come with the writer's heartbeats (up to 3 s)
            assert _wait(lambda: pub.wait_for_all_acked(Duration(nanoseconds=0)), 60.0)
        finally:
            node.destroy_node()
    return n


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recorder_process_stopped_by_signal(tmp_path, sig):
    """SIGINT with the compiled take loop (when built), SIGTERM with rclpy's take (the
    fallback, RIDE_BAG_TAKE_LOOP=rclpy): every message, the bag closed."""
    from rosbags.rosbag2 import Reader

    from ride_bag.bag_recorder_node import TAKE_LOOP_ENV, Taker
    if sig == signal.SIGINT:
        out = tmp_path / 'sigint'
        ctx = _recorder(tmp_path, f'output:={out}')
        loop = 'compiled' if Taker is not None else 'rclpy'
    else:   # default output: bags/<UTC timestamp> under the working directory
        out = None
        ctx = _recorder(tmp_path, env={TAKE_LOOP_ENV: 'rclpy'})
        loop = 'rclpy'
    with ctx as p:
        published = _publish_imu(2000, 2000.0)
        code, log = stop(p, sig)
    assert code == 0, log
    assert 'Traceback' not in log and 'Recording to' in log and 'Bag closed' in log
    assert f'take loop: {loop}' in log and (', own thread)' in log) == (loop == 'compiled')
    if out is None:
        (out,) = list((tmp_path / 'bags').iterdir())
        assert str(out) in log
    assert (out / 'metadata.yaml').is_file()
    with Reader(out) as r:
        assert r.message_count == published                           # zero loss
        assert {c.topic for c in r.connections} == {'/vehicle/seat/imu'}
    with BagReader(out) as ours:
        assert ours.complete
        x = ours.read_imu('/vehicle/seat/imu').linear_acceleration[:, 0]
        np.testing.assert_array_equal(x, np.arange(published))
        counted = ours.loss()['topics']['/vehicle/seat/imu']
    assert counted == {'received': published, 'written': published, 'lost': 0, 'dropped': 0,
                       **({'gaps': 0} if loop == 'compiled' else {})}


def test_recorder_refuses_existing_output(tmp_path):
    out = tmp_path / 'exists'
    out.mkdir()
    (out / 'precious.txt').write_text('keep me')
    with _recorder(tmp_path, f'output:={out}') as p:
        log, _ = p.communicate(timeout=60)   # exits by itself
        code = p.returncode
    assert code == 2
    assert 'already exists' in log and 'Traceback' not in log
    assert [f.name for f in out.iterdir()] == ['precious.txt']


def test_default_qos_offer_shape():
    """What Fast DDS reports for a default publisher, as the recorder stores it."""
    from rclpy.node import Node
    from std_msgs.msg import String
    with ros_context() as ctx:
        node = Node('qos_probe', context=ctx)
        try:
            node.create_publisher(String, '/probe', 10)
            infos = node.get_publishers_info_by_topic('/probe')
            offer = profiles.offer_from_profile(infos[0].qos_profile)
            assert str(infos[0].topic_type_hash).startswith('RIHS01_')
        finally:
            node.destroy_node()
    assert offer['reliability'] == 'reliable' and offer['durability'] == 'volatile'
    assert offer['deadline'] == qos.INFINITE and offer['liveliness'] == 'automatic'


# -- time stamps from CDR bytes -----------------------------------------------------------------

def test_stream_types_and_cdr_stamps():
    """Types whose CDR starts with a time stamp, and the stamp read from rclpy's own
    serialisation (the reference) of messages stamped with known times."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64MultiArray, String
    from tf2_msgs.msg import TFMessage
    for cls in (Imu, JointState, PathMsg, DiagnosticArray, PoseStamped):
        assert starts_with_stamp(cls), cls
        m = cls()
        m.header.stamp.sec, m.header.stamp.nanosec = 1234, 567_890_123
        m.header.frame_id = 'some_frame'
        assert cdr_stamp_ns(serialize_message(m)) == 1234 * 10**9 + 567_890_123
    assert starts_with_stamp(Clock)
    c = Clock()
    c.clock.sec, c.clock.nanosec = 7, 999_999_999
    assert cdr_stamp_ns(serialize_message(c)) == 7 * 10**9 + 999_999_999
    for cls in (String, TFMessage, Float64MultiArray):
        assert not starts_with_stamp(cls), cls
    big_endian = b'\x00\x00\x00\x00' + struct.pack('>iI', 5, 7)
    assert cdr_stamp_ns(big_endian) == 5 * 10**9 + 7
    assert cdr_stamp_ns(b'\x00\x07\x00\x00' + struct.pack('<iI', 5, 7)) is None   # XCDR2
    assert cdr_stamp_ns(b'\x00\x01\x00\x00' + struct.pack('<iI', -1, 7)) is None
    assert cdr_stamp_ns(b'\x00\x01\x00\x00') is None


# -- progress -----------------------------------------------------------------------------------

def _stamped(cls, t_ns, **fields):
    m = cls(**fields)
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 10**9)
    return m


def test_recorder_progress_is_slowest_stream_stamp(tmp_path):
    """~/progress = the minimum over the stream topics of the last stamp written; latched and
    unstamped topics do not count, a stream silent for progress_stale_s stops counting."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Header, String

    from ridecomfort_ros import profiles
    topics = ['/vehicle/seat/imu', '/vehicle/axles', '/vehicle/static_tire_load',
              '/suspension_optimizer/progress']
    with ros_context() as ctx:
        node = Node('test_publisher', context=ctx)
        reports = []
        node.create_subscription(Header, '/bag_recorder/progress', lambda m: reports.append(
            m.stamp.sec * 10**9 + m.stamp.nanosec), profiles.PROGRESS_QOS)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        load_pub = node.create_publisher(JointState, topics[2], latched)
        load_pub.publish(_stamped(JointState, 0, name=['front_tire'], effort=[4000.0]))
        imu_pub = node.create_publisher(Imu, topics[0], profiles.STREAM_QOS)
        axles_pub = node.create_publisher(JointState, topics[1], profiles.STREAM_QOS)
        text_pub = node.create_publisher(String, topics[3], 10)
        rec = BagRecorderNode(context=ctx, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'progress')),
            Parameter('discovery_period', value=0.1), Parameter('topics', value=topics),
            Parameter('progress_stale_s', value=0.0)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(rec)
        try:
            assert spin_until(ex, lambda: set(topics) <= set(rec._state) and all(
                p.get_subscription_count() for p in (imu_pub, axles_pub, text_pub)), 60.0)
            assert spin_until(ex, lambda: rec.received >= 1, 60.0)    # the latched load
            assert [s.stream for s in map(rec._state.get, topics)] == [True, True, False, False]
            text_pub.publish(String(data='not a stream'))
            for i in range(1, 201):                  # IMU to 2.00 s, axles to 1.50 s
                imu_pub.publish(_stamped(Imu, i * 10_000_000))
                if i <= 150:
                    axles_pub.publish(_stamped(JointState, i * 10_000_000))
            assert spin_until(ex, lambda: rec.received == 1 + 1 + 200 + 150
                              and reports and reports[-1] == 1_500_000_000, 60.0), reports
            for i in range(151, 301):                # axles to 3.00 s: IMU is now the slowest
                axles_pub.publish(_stamped(JointState, i * 10_000_000))
            assert spin_until(ex, lambda: reports[-1] == 2_000_000_000, 60.0), reports[-5:]
            assert rec.progress_ns == 2_000_000_000
            # IMU silent, axles going on: once stale the IMU no longer holds progress back
            assert rec.set_parameters([Parameter('progress_stale_s', value=0.2)])[0].successful
            axles = iter(range(301, 100_000))

            def axles_ahead():
                i = next(axles)
                axles_pub.publish(_stamped(JointState, i * 10_000_000))
                return reports[-1] > 3_000_000_000 and reports[-1] % 10_000_000 == 0

            assert spin_until(ex, axles_ahead, 60.0), reports[-5:]
            assert all(np.diff(reports[:reports.index(2_000_000_000)]) >= 0)
            refused = rec.set_parameters([Parameter('progress_period', value=0.0)])[0]
            assert not refused.successful
        finally:
            rec.destroy_node()
            node.destroy_node()
            ex.shutdown()


# -- sim time, log time -------------------------------------------------------------------------

@pytest.mark.parametrize('log_time', ['receive', 'clock', 'header'])
def test_recorder_sim_time_and_log_time(tmp_path, log_time):
    """use_sim_time: a topic appearing before any /clock is discovered (steady timers, no
    deadlock); log times are the sim clock (receive), the latest /clock (clock) or the header
    stamps (header); without a /clock yet nothing is written unless the stamp gives the time."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu

    from ridecomfort_ros import profiles
    out = tmp_path / f'sim_{log_time}'
    with ros_context() as ctx:
        rec = BagRecorderNode(context=ctx, parameter_overrides=[
            Parameter('output', value=str(out)), Parameter('use_sim_time', value=True),
            Parameter('log_time', value=log_time), Parameter('discovery_period', value=0.1),
            Parameter('topics', value=['/vehicle/seat/imu'])])
        node = Node('test_publisher', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(rec)
        try:
            imu_pub = node.create_publisher(Imu, '/vehicle/seat/imu', profiles.STREAM_QOS)
            clock_pub = node.create_publisher(
                Clock, '/clock', QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            assert spin_until(ex, lambda: imu_pub.get_subscription_count() >= 1, 60.0)
            stamps = [k * 1_000_000 for k in range(1, 24)]
            for t in stamps[:3]:
                imu_pub.publish(_stamped(Imu, t))
            assert spin_until(ex, lambda: rec.taken == 3, 60.0)
            assert rec.received == (3 if log_time == 'header' else 0)

            def tick(t_s):
                msg = Clock()
                msg.clock.sec = t_s
                clock_pub.publish(msg)
                assert spin_until(ex, lambda: rec.get_clock().now().nanoseconds == t_s * 10**9
                                  and (log_time == 'receive' or rec.latest_clock == t_s * 10**9),
                                  20.0)
            tick(5)
            for t in stamps[3:13]:
                imu_pub.publish(_stamped(Imu, t))
            assert spin_until(ex, lambda: rec.taken == 13, 60.0)
            tick(6)
            for t in stamps[13:]:
                imu_pub.publish(_stamped(Imu, t))
            assert spin_until(ex, lambda: rec.taken == 23, 60.0)
        finally:
            rec.destroy_node()
            node.destroy_node()
            ex.shutdown()
    with BagReader(out) as r:
        s = r.read_imu('/vehicle/seat/imu')
    if log_time == 'header':
        assert s.log_time_ns.tolist() == stamps
    else:
        assert s.log_time_ns.tolist() == [5 * 10**9] * 10 + [6 * 10**9] * 10
        assert s.stamp_ns.tolist() == stamps[3:]


def test_recorder_header_time_dates_tf_and_latched_messages_and_leaves_hidden_topics_out(tmp_path):
    """log_time header: an unstamped message that arrives before anything dated (a latched
    String) waits for the first date and takes it; a TFMessage (/tf_static, /tf) is dated by its
    first transform's stamp; nothing in the bag is wall time. A hidden topic (an action's
    _action/status) under the prefixes is left out, as ros2 bag record does."""
    from geometry_msgs.msg import TransformStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from ridecomfort_ros import profiles
    out = tmp_path / 'header'
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)

    def tf(t_ns):
        x = TransformStamped()
        x.header.stamp.sec, x.header.stamp.nanosec = divmod(t_ns, 10**9)
        return TFMessage(transforms=[x])
    dated = [2_000_000_000 + k * 10_000_000 for k in range(1, 11)]
    with ros_context() as ctx:
        node = Node('test_publisher', context=ctx)
        note_pub = node.create_publisher(String, '/vehicle/note', latched)
        note_pub.publish(String(data='latched before anything dated'))
        hidden_pub = node.create_publisher(String, '/vehicle/_action/status', latched)
        hidden_pub.publish(String(data='hidden'))
        tf_pub = node.create_publisher(TFMessage, '/tf', 100)
        imu_pub = node.create_publisher(Imu, '/vehicle/seat/imu', profiles.STREAM_QOS)
        rec = BagRecorderNode(context=ctx, parameter_overrides=[
            Parameter('output', value=str(out)), Parameter('log_time', value='header'),
            Parameter('discovery_period', value=0.1)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(rec)
        try:
            assert spin_until(ex, lambda: {'/vehicle/note', '/tf', '/vehicle/seat/imu'} <= set(rec._state)
                              and imu_pub.get_subscription_count() and tf_pub.get_subscription_count()
                              and rec.taken == 1, 60.0)
            assert rec.received == 0                                  # the String waits for a date
            static_pub = node.create_publisher(TFMessage, '/tf_static', latched)
            static_pub.publish(tf(1_500_000_000))                     # a static transform, stamped
            assert spin_until(ex, lambda: rec.received == 2, 60.0), rec.received
            for t in dated:
                tf_pub.publish(tf(t))
                imu_pub.publish(_stamped(Imu, t))
            assert spin_until(ex, lambda: rec.received == 22, 60.0), rec.received
            assert '/vehicle/_action/status' not in rec._state
        finally:
            rec.destroy_node()
            node.destroy_node()
            ex.shutdown()
    with BagReader(out) as r:
        info = r.info()
        times = {t: [m.log_time_ns for m in r.messages(decode=False) if m.topic == t]
                 for t in ('/tf_static', '/vehicle/note', '/tf', '/vehicle/seat/imu')}
    assert {t['name'] for t in info['topics']} == {'/tf_static', '/vehicle/note', '/tf', '/vehicle/seat/imu'}
    assert times['/tf'] == dated and times['/vehicle/seat/imu'] == dated
    assert times['/tf_static'] == [1_500_000_000] and times['/vehicle/note'] == [1_500_000_000]
    assert info['start_ns'] == 1_500_000_000 and info['end_ns'] == max(dated)


# -- zero loss against a paced producer running flat out ----------------------------------------

#: The producer, a test helper beside this file, run by path.
PACED_PRODUCER = Path(__file__).with_name('paced_producer.py')


def _producer(*args):
    return process([sys.executable, str(PACED_PRODUCER), '--lead-s', '0.5',
                    '--lead-samples', '500', '--timeout', '240', *args])


def _wait_line(p, text, timeout=60.0):
    """Read ``p``'s output until a line contains ``text`` (the lines read are returned)."""
    lines = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if not line:
            break
        lines.append(line)
        if text in line:
            return lines
    raise AssertionError(f'no line with {text!r} in {lines}')


@pytest.mark.parametrize('start', ['recorder_first', 'joins_mid_stream'])
def test_recorder_zero_loss_paced_producer(tmp_path, start):
    """A producer publishing Imu and JointState flat out, paced on /bag_recorder/progress:
    recorder first (and the producer waiting for it): every message; recorder joining while
    the producer runs: every message from the first recorded one of each topic on."""
    out = tmp_path / 'paced'
    topics = 'topics:=[/vehicle/seat/imu,/vehicle/axles]'
    n = 4000
    if start == 'recorder_first':
        with _recorder(tmp_path, f'output:={out}', topics, 'log_time:=header') as rec:
            with _producer('--samples', str(n), '--wait-for-subscribers') as prod:
                log, _ = prod.communicate(timeout=300)
            code, rec_log = stop(rec, signal.SIGINT, timeout=60)
    else:
        with _producer('--after-join', str(n), '--free-rate-hz', '500') as prod:
            head = _wait_line(prod, 'publishing')
            with _recorder(tmp_path, f'output:={out}', topics) as rec:
                log, _ = prod.communicate(timeout=300)
                log = ''.join(head) + log
                code, rec_log = stop(rec, signal.SIGINT, timeout=60)
    assert prod.returncode == 0, log
    result = json.loads(log.strip().splitlines()[-1])
    assert 'incomplete' not in result, result
    assert code == 0 and 'Traceback' not in rec_log, rec_log
    samples = result['samples']
    with BagReader(out) as r:
        assert r.complete
        imu = r.read_imu('/vehicle/seat/imu')
        axles = r.read_joint_state('/vehicle/axles')
    firsts = []
    for series, index in ((imu, imu.linear_acceleration[:, 0]), (axles, axles.position[:, 0])):
        first = int(index[0])
        firsts.append(first)
        np.testing.assert_array_equal(index, np.arange(first, samples))   # none lost, in order
        np.testing.assert_array_equal(series.stamp_ns, np.round(np.arange(first, samples) * 1e6))
        if start == 'recorder_first':
            assert first == 0 and samples == n
            np.testing.assert_array_equal(series.log_time_ns, series.stamp_ns)   # log_time header
        else:
            assert 0 < first
    if start != 'recorder_first':
        # the producer counts n from the recorder's first report, which follows the first
        # message of the stream whose subscription matched first (the other may match later)
        assert samples - min(firsts) >= n
    print(f'{start}: {samples} samples published, first recorded '
          f'{int(imu.linear_acceleration[0, 0])}/{int(axles.position[0, 0])}, '
          f'lead waits {result["lead_waits"]}, '
          f'{2 * samples / result["publish_wall_s"]:.0f} msg/s')


# -- parameters ---------------------------------------------------------------------------------

@pytest.mark.parametrize('param, reason', [
    ('log_time:=bogus', 'log_time must be one of receive, clock, header'),
    ('max_bag_size:=10', 'max_bag_size: must be 0 (off) or >= 1024'),
    ('compression:=gzip', 'compression must be one of'),
    ('queue_depth:=0', 'queue_depth'),
    ('flush_period:=1', 'flush_period: 1 is an integer'),
    ('custom_data:=[vehicle_id]', 'entries are KEY=VALUE')])
def test_recorder_bad_parameter_is_one_line_error(tmp_path, param, reason):
    out = tmp_path / 'never'
    with _recorder(tmp_path, f'output:={out}', param) as p:
        log, _ = p.communicate(timeout=60)
    assert p.returncode == 2, log
    assert reason in log and 'Traceback' not in log and len(log.strip().splitlines()) == 1, log
    assert not out.exists()


# -- loss you can see ---------------------------------------------------------------------------

@pytest.mark.parametrize('case', ['refused_best_effort', 'overwritten_keep_last'])
def test_recorder_counts_a_real_loss(tmp_path, case):
    """A publisher floods the recorder while its executor takes nothing (take_thread false: it
    takes when spun; publisher and recorder share a participant, so Fast DDS delivers
    synchronously and the counts are exact):

    * best effort into the default queue (Fast DDS holds 5000 samples and refuses the rest):
      once a later sample arrives, DDS reports the refused ones lost (the message-lost event),
      and the publisher's sequence numbers show the same gaps: received + lost == published;
    * reliable into a KEEP_LAST 100 queue: the oldest are overwritten, which DDS does not
      report (lost stays 0); the sequence numbers show it: received + gaps == published.

    The counters go out on ~/statistics (WARN), into metadata.yaml custom_data and bag info."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu

    from ride_bag.bag_recorder_node import Taker
    from ridecomfort_ros import profiles
    if Taker is None:
        pytest.skip('the compiled take loop is not built: gaps are not counted')
    topic = '/vehicle/flood'
    out = tmp_path / case
    n = 8000
    best_effort = case == 'refused_best_effort'
    params = [Parameter('output', value=str(out)), Parameter('discovery_period', value=0.1),
              Parameter('topics', value=[topic]), Parameter('take_thread', value=False)]
    if not best_effort:
        params.append(Parameter('queue_depth', value=100))
    statuses = {}
    with ros_context() as ctx:
        node = Node('flood_publisher', context=ctx)
        node.create_subscription(
            DiagnosticArray, '/bag_recorder/statistics',
            lambda m: statuses.update({s.name: s for s in m.status}), profiles.STATUS_QOS)
        pub = node.create_publisher(Imu, topic, QoSProfile(
            depth=n, reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else
            ReliabilityPolicy.RELIABLE))
        rec = BagRecorderNode(context=ctx, parameter_overrides=params)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(rec)
        try:
            assert spin_until(ex, lambda: topic in rec._state
                              and pub.get_subscription_count() >= 1, 60.0)
            pub.publish(_imu(0))                  # the first: every later one is counted
            state = rec._state[topic]
            assert spin_until(ex, lambda: state.received == 1, 60.0)
            for i in range(1, n):                 # the recorder takes nothing meanwhile
                pub.publish(_imu(i))
            if best_effort:
                # the refused samples are reported lost once a later one arrives
                assert spin_until(ex, lambda: state.received == 1 + 5000, 60.0), state.received
                pub.publish(_imu(n))
                n += 1
                assert spin_until(ex, lambda: state.received + state.lost == n, 60.0), \
                    (state.received, state.lost, state.gaps)
                assert state.received == 1 + 5000 + 1 and state.gaps == state.lost
            else:
                assert spin_until(ex, lambda: state.received + (state.gaps or 0) == n, 60.0), \
                    (state.received, state.lost, state.gaps)
                assert state.received == 1 + 100 and state.lost == 0
            expected = {'received': state.received, 'written': state.received,
                        'lost': state.lost, 'gaps': state.gaps, 'dropped': 0}
            key = f'bag_recorder: {topic}'
            assert spin_until(ex, lambda: key in statuses and {
                kv.key: kv.value for kv in statuses[key].values} == {
                    k: str(v) for k, v in expected.items()}, 60.0), statuses.get(key)
            assert statuses[key].level == DiagnosticStatus.WARN
            assert statuses['bag_recorder: bag'].level == DiagnosticStatus.WARN
        finally:
            rec.destroy_node()
            node.destroy_node()
            ex.shutdown()
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    custom = meta['custom_data']
    assert custom['ride_bag.statistics'] == 'final'
    for counter, value in expected.items():
        assert custom[f'ride_bag.{counter}:{topic}'] == str(value)
        assert custom[f'ride_bag.{counter}'] == str(value)
    with BagReader(out) as r:
        info = r.info()
        assert r.topics[topic].message_count == expected['written']
    assert info['loss']['topics'][topic] == expected and info['loss']['source'] == 'final'
    from ridecomfort.commands.bag import render_bag_info
    text = render_bag_info(info)
    assert (f"Loss:       lost {expected['lost']}, missing {expected['gaps']}, dropped 0 of "
            f"{expected['received']} received") in text
