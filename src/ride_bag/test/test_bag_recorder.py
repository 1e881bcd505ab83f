"""bag_recorder_node: in-process (private Context, the test spins the executor) and as a
process stopped with SIGINT, SIGTERM and SIGKILL; published messages counted against the
recorded ones, read back by rosbags (finished bags) and by our reader (killed recorder)."""

from __future__ import annotations

import signal
import time

import numpy as np
import pytest
import yaml

from ride_bag import BagReader, qos
from ride_bag.recorder_node import BagRecorder, matches

from test_bag_format import (VENV_BIN, assert_same, process, ros_context, rosbags_store,
                             spin_until, stop)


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
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import (DurabilityPolicy, QoSProfile, ReliabilityPolicy,
                           qos_profile_sensor_data)
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Path as PathMsg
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
            Imu, '/vehicle/seat/imu', QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        diag_pub = pub_node.create_publisher(DiagnosticArray, '/comfort/metrics',
                                             qos_profile_sensor_data)
        other_pub = pub_node.create_publisher(String, '/other/chatter', 10)
        rec = BagRecorder(context=ctx, parameter_overrides=[
            Parameter('output', value=str(out)), Parameter('discovery_period', value=0.1),
            Parameter('flush_period', value=0.2)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(pub_node)
        ex.add_node(rec)
        try:
            wanted = {'/vehicle/static_tire_load', '/vehicle/seat/imu', '/comfort/metrics'}
            assert spin_until(ex, lambda: wanted <= set(rec._subscriptions_by_topic)
                              and imu_pub.get_subscription_count() >= 1
                              and diag_pub.get_subscription_count() >= 1, 10.0)
            assert spin_until(ex, lambda: rec.received >= 1, 5.0)   # the latched message
            spin_until(ex, lambda: False, 0.3)
            t0 = time.monotonic()
            for burst in range(n_imu // 500):        # bursts of 500 at full speed
                for i in range(burst * 500, (burst + 1) * 500):
                    imu_pub.publish(_imu(i))
                assert spin_until(ex, lambda: rec.received >= 1 + (burst + 1) * 500, 10.0)
            rate = n_imu / (time.monotonic() - t0)
            for _ in range(5):
                diag_pub.publish(DiagnosticArray())
                other_pub.publish(String(data='not recorded'))
            spin_until(ex, lambda: rec.received >= 1 + n_imu + 5, 3.0)
            # a topic that appears while recording is picked up
            road_pub = pub_node.create_publisher(PathMsg, '/road/profile', 10)
            assert spin_until(ex, lambda: '/road/profile' in rec._subscriptions_by_topic
                              and road_pub.get_subscription_count() >= 1, 5.0)
            road_pub.publish(PathMsg())
            assert spin_until(ex, lambda: rec.writer.metadata.topics and any(
                t.name == '/road/profile' and t.message_count == 1
                for t in rec.writer.metadata.topics), 5.0)
            subs = rec._subscriptions_by_topic
            assert subs['/vehicle/static_tire_load'].qos_profile.durability == \
                DurabilityPolicy.TRANSIENT_LOCAL
            assert subs['/vehicle/seat/imu'].qos_profile.reliability == ReliabilityPolicy.RELIABLE
            assert subs['/vehicle/seat/imu'].qos_profile.depth == 1000
            assert subs['/comfort/metrics'].qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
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
    for i in (0, 1234, n_imu - 1):
        assert_same(_imu(i), seen[i])
    assert qos_by_topic['/vehicle/static_tire_load'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos_by_topic['/comfort/metrics'][0].reliability.name == 'BEST_EFFORT'
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    imu_entry = next(e for e in meta['topics_with_message_count']
                     if e['topic_metadata']['name'] == '/vehicle/seat/imu')
    assert imu_entry['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'reliable'
    assert imu_entry['topic_metadata']['type_description_hash'].startswith('RIHS01_7d9a00ff')


def _recorder(tmp_path, *params, cwd=None):
    args = [VENV_BIN / 'bag_recorder_node', '--ros-args', '-p', 'discovery_period:=0.1']
    for p in params:
        args += ['-p', p]
    return process(args, cwd=cwd or tmp_path)


def _publish_imu(n, rate, until_subscribed=10.0):
    """Publish n Imu messages at ``rate`` Hz (reliable) once a subscriber is matched."""
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    with ros_context() as ctx:
        node = Node('test_imu_publisher', context=ctx)
        try:
            pub = node.create_publisher(Imu, '/vehicle/seat/imu',
                                        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
            deadline = time.monotonic() + until_subscribed
            while pub.get_subscription_count() == 0:
                assert time.monotonic() < deadline, 'the recorder did not subscribe'
                time.sleep(0.02)
            time.sleep(0.3)
            t0 = time.perf_counter()
            for i in range(n):
                delay = t0 + i / rate - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                pub.publish(_imu(i))
            time.sleep(0.3)
        finally:
            node.destroy_node()
    return n


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recorder_process_stopped_by_signal(tmp_path, sig):
    from rosbags.rosbag2 import Reader
    if sig == signal.SIGINT:
        out = tmp_path / 'sigint'
        ctx = _recorder(tmp_path, f'output:={out}')
    else:   # default output: bags/<UTC timestamp> under the working directory
        out = None
        ctx = _recorder(tmp_path)
    with ctx as p:
        published = _publish_imu(2000, 2000.0)
        code, log = stop(p, sig)
    assert code == 0, log
    assert 'Traceback' not in log and 'Recording to' in log and 'Bag closed' in log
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


def test_recorder_process_killed_keeps_complete_chunks(tmp_path):
    out = tmp_path / 'killed'
    with _recorder(tmp_path, f'output:={out}', 'flush_period:=0.2') as p:
        published = _publish_imu(2000, 2000.0)
        time.sleep(0.5)
        p.kill()
        p.wait(timeout=10)
    assert not (out / 'metadata.yaml').exists()
    with BagReader(out) as r:
        assert not r.complete and r.problems
        s = r.read_imu('/vehicle/seat/imu')
        print(f'SIGKILL: recovered {len(s)} of {published}; {r.problems}')
        assert 0 < len(s) <= published
        np.testing.assert_array_equal(s.linear_acceleration[:, 0], np.arange(len(s)))
        assert r.topics['/vehicle/seat/imu'].offered_qos_profiles[0]['reliability'] == 'reliable'


def test_recorder_refuses_existing_output(tmp_path):
    out = tmp_path / 'exists'
    out.mkdir()
    (out / 'precious.txt').write_text('keep me')
    with _recorder(tmp_path, f'output:={out}') as p:
        log, _ = p.communicate(timeout=20)   # exits by itself
        code = p.returncode
    assert code != 0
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
            offer = qos.offer_from_profile(infos[0].qos_profile)
            assert str(infos[0].topic_type_hash).startswith('RIHS01_')
        finally:
            node.destroy_node()
    assert offer['reliability'] == 'reliable' and offer['durability'] == 'volatile'
    assert offer['deadline'] == qos.INFINITE and offer['liveliness'] == 'automatic'
