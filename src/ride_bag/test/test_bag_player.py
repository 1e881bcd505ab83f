"""bag_player_node: a bag played into subscribers, in-process and as a process; every message
arrives, with the recorded timing (scaled by the rate) and the recorded QoS."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ride_bag import BagWriter, qos
from ride_bag.player_node import BagPlayer

from test_bag_format import VENV_BIN, process, ros_context, spin_until

T0 = 1_700_000_000_000_000_000
IMU_HZ, IMU_N = 400, 400          # 1 s of seat IMU


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String
    path = tmp_path_factory.mktemp('play') / 'drive'
    rng = np.random.default_rng(5)
    with BagWriter(path) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState',
                    offered_qos=[qos.default_offer('reliable', 'transient_local')])
        w.add_topic('/suspension_optimizer/progress', 'std_msgs/msg/String',
                    offered_qos=[qos.default_offer()])
        w.write_message('/vehicle/static_tire_load',
                        JointState(name=['front', 'rear'], effort=[1.0, 2.0]), T0)
        for i in range(IMU_N):
            m = Imu()
            m.linear_acceleration.x = float(i)
            # irregular spacing around 2.5 ms, as a real recording has
            t = T0 + 1_000_000 + i * 2_500_000 + int(rng.integers(-400_000, 400_000))
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
            w.write_message('/vehicle/seat/imu', m, t)
            if i % 40 == 0:
                w.write_message('/suspension_optimizer/progress', String(data=f'{i}'), t + 1)
    return path


class Listener:
    """Subscribes to the bag's topics and notes the rmw receive time of every message."""

    def __init__(self, node, imu_qos_depth=1000):
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import String
        self.imu, self.progress, self.load = [], [], []
        reliable = QoSProfile(depth=imu_qos_depth, reliability=ReliabilityPolicy.RELIABLE)
        self.subs = [
            node.create_subscription(Imu, '/vehicle/seat/imu', lambda m, info: self.imu.append(
                (info['received_timestamp'], int(m.linear_acceleration.x),
                 m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)), reliable),
            node.create_subscription(String, '/suspension_optimizer/progress',
                                     lambda m: self.progress.append(m.data), reliable),
            node.create_subscription(JointState, '/vehicle/static_tire_load',
                                     lambda m: self.load.append(list(m.effort)),
                                     QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                durability=DurabilityPolicy.TRANSIENT_LOCAL)),
        ]

    def matched(self):
        return all(s.get_publisher_count() >= 1 for s in self.subs)


def _check_timing(received, rate):
    """Receive times follow the recorded times / rate: constant latency aside, the median
    error stays within 2 ms, 95 % within 25 ms (a noisy 2-core machine), the span within 2 %."""
    rx = np.array([r[0] for r in received], dtype=np.int64)
    bag_t = np.array([r[2] for r in received], dtype=np.int64)
    expected = (bag_t - bag_t[0]) / rate
    actual = (rx - rx[0]).astype(float)
    offset = np.median(actual - expected)          # the first message's own latency
    err = np.abs(actual - expected - offset)
    slope = np.polyfit(expected, actual, 1)[0]
    print(f'rate {rate}: median |timing error| {np.median(err) / 1e6:.2f} ms, '
          f'p95 {np.percentile(err, 95) / 1e6:.2f} ms, offset {offset / 1e6:.2f} ms, '
          f'speed {slope:.4f} of requested')
    assert abs(offset) < 20e6
    assert np.median(err) < 2e6
    assert np.percentile(err, 95) < 25e6
    assert abs(slope - 1) < 0.02


@pytest.mark.parametrize('rate', [1.0, 4.0])
def test_player_in_process(bag, rate):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy
    from std_srvs.srv import Trigger
    with ros_context() as ctx:
        node = Node('test_listener', context=ctx)
        listener = Listener(node)
        player = BagPlayer(context=ctx, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('rate', value=rate),
            Parameter('start_paused', value=True)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(player)
        try:
            pubs = player._publishers_by_topic
            assert pubs['/vehicle/static_tire_load'].qos_profile.durability == \
                DurabilityPolicy.TRANSIENT_LOCAL
            assert spin_until(ex, lambda: listener.matched() and all(
                p.get_subscription_count() >= 1 for p in pubs.values()), 10.0)
            spin_until(ex, lambda: False, 0.2)
            assert listener.imu == []                        # start_paused
            client = node.create_client(Trigger, '/bag_player/resume')
            assert client.wait_for_service(timeout_sec=5.0)
            future = client.call_async(Trigger.Request())
            assert spin_until(ex, future.done, 5.0) and future.result().success
            t_play = time.monotonic()
            assert spin_until(ex, player.finished.is_set, 10.0 / rate + 5)
            wall = time.monotonic() - t_play
            spin_until(ex, lambda: len(listener.imu) >= IMU_N, 3.0)
        finally:
            player.destroy_node()
            node.destroy_node()
            ex.shutdown()
    assert player.error is None and player.played == IMU_N + 1 + IMU_N // 40
    assert [r[1] for r in listener.imu] == list(range(IMU_N))
    assert listener.progress == [str(i) for i in range(0, IMU_N, 40)]
    assert listener.load == [[1.0, 2.0]]
    _check_timing(listener.imu, rate)
    assert wall < IMU_N * 2.5e-3 / rate + 1.0


def test_player_process_exits_with_summary(bag):
    from rclpy.node import Node
    from std_srvs.srv import Trigger
    args = [VENV_BIN / 'bag_player_node', '--ros-args', '-p', f'bag:={bag}', '-p', 'rate:=2.0',
            '-p', 'start_paused:=true', '-p', 'topics:=[/vehicle/seat/imu]', '-p', 'clock:=50.0']
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    with process(args) as p, ros_context() as ctx:
        node = Node('test_listener', context=ctx)
        listener = Listener(node)
        clocks = []
        node.create_subscription(Clock, '/clock', lambda m: clocks.append(
            m.clock.sec * 10**9 + m.clock.nanosec), 10)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            assert spin_until(ex, lambda: listener.subs[0].get_publisher_count() >= 1, 10.0)
            client = node.create_client(Trigger, '/bag_player/resume')
            assert client.wait_for_service(timeout_sec=10.0)
            spin_until(ex, lambda: False, 0.3)
            future = client.call_async(Trigger.Request())
            assert spin_until(ex, future.done, 5.0)
            assert spin_until(ex, lambda: p.poll() is not None, 15.0)
            spin_until(ex, lambda: len(listener.imu) >= IMU_N, 2.0)
        finally:
            node.destroy_node()
            ex.shutdown()
        log, _ = p.communicate(timeout=10)
    assert p.returncode == 0, log
    assert f'Played {IMU_N} messages on 1 topics' in log and 'Traceback' not in log
    assert [r[1] for r in listener.imu] == list(range(IMU_N))
    assert listener.progress == [] and listener.load == []           # topic selection
    _check_timing(listener.imu, 2.0)
    assert len(clocks) > 5 and all(np.diff(clocks) >= 0) and clocks[-1] > T0


def test_player_bad_bag_is_one_line_error(tmp_path):
    (tmp_path / 'junk.mcap').write_text('junk')
    with process([VENV_BIN / 'bag_player_node', '--ros-args', '-p',
                  f'bag:={tmp_path / "junk.mcap"}']) as p:
        log, _ = p.communicate(timeout=20)
    assert p.returncode != 0 and 'not an MCAP file' in log and 'Traceback' not in log


def test_player_loops_and_pauses(bag):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from std_srvs.srv import Trigger
    with ros_context() as ctx:
        node = Node('test_listener', context=ctx)
        listener = Listener(node)
        player = BagPlayer(context=ctx, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('rate', value=10.0),
            Parameter('loop', value=True), Parameter('topics', value=['/vehicle/seat/imu']),
            Parameter('start_paused', value=True)])
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        ex.add_node(player)
        try:
            imu_pub = player._publishers_by_topic['/vehicle/seat/imu']
            assert spin_until(ex, lambda: listener.subs[0].get_publisher_count() >= 1
                              and imu_pub.get_subscription_count() >= 1, 10.0)
            resume = node.create_client(Trigger, '/bag_player/resume')
            assert resume.wait_for_service(timeout_sec=5.0)
            future = resume.call_async(Trigger.Request())
            assert spin_until(ex, future.done, 5.0)
            assert spin_until(ex, lambda: len(listener.imu) >= 2 * IMU_N + 10, 15.0)
            pause = node.create_client(Trigger, '/bag_player/pause')
            assert pause.wait_for_service(timeout_sec=5.0)
            future = pause.call_async(Trigger.Request())
            assert spin_until(ex, future.done, 5.0)
            # let what was in flight arrive (under load that can take a while), then nothing more
            n = -1
            for _ in range(50):
                if len(listener.imu) == n:
                    break
                n = len(listener.imu)
                spin_until(ex, lambda: False, 0.3)
            spin_until(ex, lambda: False, 0.5)
            assert len(listener.imu) == n                     # paused
            assert not player.finished.is_set()
        finally:
            player.destroy_node()
            node.destroy_node()
            ex.shutdown()
    idx = [r[1] for r in listener.imu]
    assert idx[:2 * IMU_N] == list(range(IMU_N)) * 2          # whole passes, in order
