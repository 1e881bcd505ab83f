"""bag_player_node: a bag played into reliable subscribers, in-process and as a process; every
message arrives exactly once per pass, in order, with the recorded QoS, also into a subscriber
slower than the playback (backpressure), across loops and pauses. Nothing here depends on how
fast the machine is: counts are exact and every wait is for a condition (timing accuracy is
a benchmark figure, benchmarks/bench_player.py)."""

from __future__ import annotations

import collections
import contextlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
from test_bag_format import VENV_BIN, process, spin_until

from ride_bag import BagWriter, qos
from ride_bag.bag_player_node import BagPlayerNode
from ridecomfort_ros.messages import write_message
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.testing import ros_context

T0 = 1_700_000_000_000_000_000
IMU_HZ, IMU_N = 400, 400          # 1 s of seat IMU
IMU_TOPIC = '/vehicle/seat/imu'


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String
    path = tmp_path_factory.mktemp('play') / 'drive'
    rng = np.random.default_rng(5)
    with BagWriter(path) as w:
        w.add_topic(IMU_TOPIC, 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState',
                    offered_qos=[qos.default_offer('reliable', 'transient_local')])
        w.add_topic('/suspension_optimizer/progress', 'std_msgs/msg/String',
                    offered_qos=[qos.default_offer()])
        write_message(w, '/vehicle/static_tire_load',
                        JointState(name=['front', 'rear'], effort=[1.0, 2.0]), T0)
        for i in range(IMU_N):
            m = Imu()
            m.linear_acceleration.x = float(i)
            # irregular spacing around 2.5 ms, as a real recording has
            t = T0 + 1_000_000 + i * 2_500_000 + int(rng.integers(-400_000, 400_000))
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
            write_message(w, IMU_TOPIC, m, t)
            if i % 40 == 0:
                write_message(w, '/suspension_optimizer/progress', String(data=f'{i}'), t + 1)
    return path


def imu_bag(path, n: int, hz: float = 1000.0):
    """A bag of ``n`` seat IMU messages at ``hz`` (index i in linear_acceleration.x)."""
    from paced_producer import templates
    _, template, offset = templates()[IMU_TOPIC]
    buf = bytearray(template)
    with BagWriter(path) as w:
        w.add_topic(IMU_TOPIC, 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        for i in range(n):
            t = T0 + round(i * 1e9 / hz)
            buf[4:12] = np.array([t // 10**9, t % 10**9], dtype='<u4').tobytes()
            buf[offset:offset + 8] = np.float64(i).tobytes()
            w.write(IMU_TOPIC, bytes(buf), t)
    return path


@pytest.fixture(scope='module')
def imu_1s(tmp_path_factory):
    return imu_bag(tmp_path_factory.mktemp('play1k') / 'imu_1s', 1000)


class Listener:
    """KEEP_ALL reliable subscriptions to the bag's topics; notes every message's index."""

    def __init__(self, node, delay_s: float = 0.0, drain: int = 0):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu, JointState
        from std_msgs.msg import String
        self.imu, self.progress, self.load = [], [], []
        keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                              reliability=ReliabilityPolicy.RELIABLE)

        def on_imu(m):
            if delay_s:
                time.sleep(delay_s)          # a slow subscriber, on purpose
            self.imu.append(int(m.linear_acceleration.x))
            for m, _ in take_queued(self.subs[0], drain) if drain else ():
                self.imu.append(int(m.linear_acceleration.x))
        self.subs = [
            node.create_subscription(Imu, IMU_TOPIC, on_imu, keep_all),
            node.create_subscription(String, '/suspension_optimizer/progress',
                                     lambda m: self.progress.append(m.data), keep_all),
            node.create_subscription(JointState, '/vehicle/static_tire_load',
                                     lambda m: self.load.append(list(m.effort)),
                                     QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                                durability=DurabilityPolicy.TRANSIENT_LOCAL)),
        ]

    def matched(self, n=3):
        return all(s.get_publisher_count() >= 1 for s in self.subs[:n])

    def poll(self, limit: int) -> int:
        """Take up to ``limit`` queued IMU messages directly (not only when the executor wakes
        for them, so that a count short of the total is a loss, not a wake-up); returns how many
        messages it holds."""
        for m, _ in take_queued(self.subs[0], limit):
            self.imu.append(int(m.linear_acceleration.x))
        return len(self.imu)


def _call(ex, node, service, timeout=60.0):
    from std_srvs.srv import Trigger
    client = node.create_client(Trigger, service)
    assert spin_until(ex, client.service_is_ready, timeout), f'{service} not available'
    future = client.call_async(Trigger.Request())
    assert spin_until(ex, future.done, timeout), f'no answer from {service}'
    return future.result()


@contextlib.contextmanager
def in_process_player(*params):
    """A BagPlayerNode and a test node in one private context, spun by one executor."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    with ros_context() as ctx:
        node = Node('test_listener', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        player = None
        try:
            player = BagPlayerNode(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in params])
            ex.add_node(player)
            yield ex, node, player
        finally:
            if player is not None:
                player.destroy_node()
            node.destroy_node()
            ex.shutdown()


@pytest.mark.parametrize('rate', [1.0, 4.0])
def test_player_in_process(bag, rate):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy
    with in_process_player(('bag', str(bag)), ('rate', rate), ('start_paused', True)) as \
            (ex, node, player):
        listener = Listener(node)
        pubs = player._publishers_by_topic
        assert pubs['/vehicle/static_tire_load'].qos_profile.durability == \
            DurabilityPolicy.TRANSIENT_LOCAL
        assert pubs['/vehicle/static_tire_load'].qos_profile.history == HistoryPolicy.KEEP_LAST
        assert pubs[IMU_TOPIC].qos_profile.history == HistoryPolicy.KEEP_ALL
        assert spin_until(ex, lambda: listener.matched() and all(
            p.get_subscription_count() >= 1 for p in pubs.values()), 60.0)
        # start_paused: the worker has looked at the pause flag and published nothing
        checks = player.paused_checks
        assert spin_until(ex, lambda: player.paused_checks >= checks + 3, 60.0)
        assert player.played == 0 and listener.imu == [] and listener.progress == []
        assert _call(ex, node, '/bag_player/resume').message == 'playing after 0 messages'
        assert spin_until(ex, lambda: player.finished.is_set() and len(listener.imu) == IMU_N
                          and len(listener.progress) == IMU_N // 40 and listener.load,
                          60.0 / rate + 30)
    assert player.error is None and player.played == IMU_N + 1 + IMU_N // 40
    assert player.passes == 1 and 'Played 411 messages on 3 topics' in player.summary
    assert listener.imu == list(range(IMU_N))
    assert listener.progress == [str(i) for i in range(0, IMU_N, 40)]
    assert listener.load == [[1.0, 2.0]]


def test_player_process_exits_with_summary(bag):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    # no start_paused: the player waits for its writer to match the subscription (discovery is
    # not symmetric: the listener can see the publisher before the player's writer sees it)
    args = [VENV_BIN / 'bag_player_node', '--ros-args', '-p', f'bag:={bag}', '-p', 'rate:=2.0',
            '-p', 'wait_for_subscribers:=1', '-p', f'topics:=[{IMU_TOPIC}]', '-p', 'clock:=50.0']
    with process(args) as p, ros_context() as ctx:
        node = Node('test_listener', context=ctx)
        listener = Listener(node)
        clocks = []
        node.create_subscription(Clock, '/clock', lambda m: clocks.append(
            m.clock.sec * 10**9 + m.clock.nanosec),
            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            assert spin_until(ex, lambda: p.poll() is not None, 120.0)
            assert spin_until(ex, lambda: len(listener.imu) >= IMU_N, 60.0)
        finally:
            node.destroy_node()
            ex.shutdown()
        log, _ = p.communicate(timeout=60)
    assert p.returncode == 0, log
    assert f'Played {IMU_N} messages on 1 topics' in log and 'Traceback' not in log
    assert listener.imu == list(range(IMU_N))
    assert listener.progress == [] and listener.load == []           # topic selection
    assert len(clocks) > 5 and all(np.diff(clocks) >= 0) and T0 < clocks[-1] <= T0 + 10**9 + 10**7


def test_player_bad_bag_is_one_line_error(tmp_path):
    (tmp_path / 'junk.mcap').write_text('junk')
    with process([VENV_BIN / 'bag_player_node', '--ros-args', '-p',
                  f'bag:={tmp_path / "junk.mcap"}']) as p:
        log, _ = p.communicate(timeout=60)
    assert p.returncode == 2 and 'not an MCAP file' in log and 'Traceback' not in log
    assert len(log.strip().splitlines()) == 1


@pytest.mark.parametrize('param, reason', [
    ('rate:=0.0', 'rate'), ('rate:=.nan', 'rate out of range'), ('passes:=-1', 'passes'),
    ('rate:=2', 'rate: 2 is an integer'), ('finish_timeout:=-1.0', 'finish_timeout')])
def test_player_bad_parameter_is_one_line_error(bag, param, reason):
    with process([VENV_BIN / 'bag_player_node', '--ros-args', '-p', f'bag:={bag}',
                  '-p', param]) as p:
        log, _ = p.communicate(timeout=60)
    assert p.returncode == 2, log
    assert reason in log and 'Traceback' not in log and len(log.strip().splitlines()) == 1, log


def test_player_parameter_changes_are_checked(bag):
    from rclpy.parameter import Parameter
    with in_process_player(('bag', str(bag)), ('start_paused', True)) as (ex, node, player):
        refused = player.set_parameters([Parameter('rate', value=float('nan'))])[0]
        assert not refused.successful and 'rate out of range' in refused.reason
        refused = player.set_parameters([Parameter('rate', value=0.0)])[0]
        assert not refused.successful
        assert player.set_parameters([Parameter('rate', value=3.0)])[0].successful
        assert player._rate == 3.0 and player.get_parameter('rate').value == 3.0
        assert not player.set_parameters([Parameter('loop', value=True)])[0].successful


class FakeClock:
    """A playback clock the test moves (ns); the player reads it instead of the monotonic one."""

    def __init__(self, start_ns: int = 10**12):
        self.ns = start_ns
        self._lock = threading.Lock()

    def __call__(self) -> int:
        with self._lock:
            return self.ns

    def advance(self, seconds: float) -> None:
        with self._lock:
            self.ns += round(seconds * 1e9)


def test_player_loops_and_pauses_mid_pass(imu_1s):
    """Rate 10, 1 kHz IMU, three passes, on a playback clock the test drives: 50 ms of it play
    exactly the 501 messages of the first 500 ms of a pass; paused in the second pass, nothing
    more is published however far the clock moves (the worker sees the flag, the count stays)
    and everything published arrives; resumed, the three passes complete, in order, once."""
    n = 1000
    with in_process_player(('bag', str(imu_1s)), ('rate', 10.0), ('loop', True),
                           ('passes', 3), ('start_paused', True)) as (ex, node, player):
        clock = FakeClock()
        player.now_ns = clock
        listener = Listener(node)
        assert spin_until(ex, lambda: listener.matched(1) and
                          player._publishers_by_topic[IMU_TOPIC].get_subscription_count(), 60.0)
        assert _call(ex, node, '/bag_player/resume').success
        assert spin_until(ex, lambda: player.played == 1, 60.0)   # a pass starts at once
        clock.advance(0.1)                  # 1 s of bag: pass 1 ends, pass 2 starts
        assert spin_until(ex, lambda: player.played == n + 1, 60.0)
        clock.advance(0.05)                 # 0.5 s of bag: messages 1..500 of pass 2
        assert spin_until(ex, lambda: player.played == n + 501, 60.0)
        answer = _call(ex, node, '/bag_player/pause').message
        assert answer == f'paused after {n + 501} messages'
        clock.advance(10.0)                 # paused: the bag clock stands still
        checks = player.paused_checks
        assert spin_until(ex, lambda: len(listener.imu) >= n + 501
                          and player.paused_checks >= checks + 3, 60.0)
        assert player.played == n + 501 and len(listener.imu) == n + 501
        assert not player.finished.is_set()
        assert _call(ex, node, '/bag_player/resume').message == f'playing after {n + 501} messages'
        assert player.played == n + 501    # resuming does not skip ahead by the paused time
        assert spin_until(ex, lambda: clock.advance(0.01) or (
            player.finished.is_set() and len(listener.imu) >= 3 * n), 60.0)
    assert player.error is None and player.passes == 3 and player.played == 3 * n
    assert listener.imu == list(range(n)) * 3                 # whole passes, in order, once


class _Lines:
    """Reads a process's output in a thread, so a test can wait for a line."""

    def __init__(self, p: subprocess.Popen):
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, args=(p,), daemon=True)
        self._thread.start()

    def _read(self, p):
        for line in p.stdout:
            self.lines.append(line)

    def has(self, text: str) -> bool:
        return any(text in line for line in self.lines)

    def text(self) -> str:
        self._thread.join(timeout=10)
        return ''.join(self.lines)


def _missing(got: list, n: int, passes: int) -> str:
    """Which indices arrived fewer than ``passes`` times (for the failure message)."""
    count = collections.Counter(got)
    short = [i for i in range(n) if count[i] < passes]
    return f'{len(short)} indices short' + (f', {short[0]}..{short[-1]}' if short else '')


def test_player_backpressure_into_slow_subscriber(tmp_path):
    """A subscriber that does not take at all, then slowly (a callback that sleeps 1 ms and
    takes at most 50 messages): the player (another process, rate 10, 1 kHz IMU, 3 passes =
    12000 messages) is held back once the subscriber's history (5000) and its own (5000 more)
    are full, and the subscriber gets every message once, in order. (A subscriber taking one
    message at a time from a full history is lossless too but slow: see the player's notes.)
    The listener sees the player before it resumes it, and the player waits for its writer to
    match the listener (``wait_for_subscribers``): without that wait, 1 run in 3 on a saturated
    CPU lost the first ~170 messages, published before the writer had matched."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    n, passes = 4000, 3
    path = imu_bag(tmp_path / 'imu_4s', n)
    args = [sys.executable, '-m', 'ride_bag.bag_player_node', '--ros-args', '-p', f'bag:={path}',
            '-p', 'rate:=10.0', '-p', 'loop:=true', '-p', f'passes:={passes}',
            '-p', 'start_paused:=true', '-p', 'wait_for_subscribers:=1']
    with process(args) as p, ros_context() as ctx, ros_context() as ctx_control:
        lines = _Lines(p)
        slow = Node('slow_listener', context=ctx)
        listener = Listener(slow, delay_s=0.001, drain=49)
        control = Node('test_control', context=ctx_control)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(slow)
        ex_control = SingleThreadedExecutor(context=ctx_control)
        ex_control.add_node(control)
        try:
            assert spin_until(ex, lambda: listener.matched(1), 60.0)
            assert _call(ex_control, control, '/bag_player/resume').success
            # the listener is not spun: its history fills, then the player's
            assert spin_until(ex_control, lambda: lines.has('held back by a slow subscriber')
                              or p.poll() is not None, 120.0)
            assert p.poll() is None, lines.text()
            assert listener.imu == []
            assert spin_until(ex, lambda: listener.poll(49) >= passes * n, 300.0), \
                (len(listener.imu), _missing(listener.imu, n, passes))
            assert spin_until(ex, lambda: p.poll() is not None, 60.0)
        finally:
            slow.destroy_node()
            control.destroy_node()
            ex.shutdown()
            ex_control.shutdown()
        p.wait(timeout=10)
    log = lines.text()
    assert p.returncode == 0, log
    assert f'Played {passes * n} messages on 1 topics' in log and 'Traceback' not in log, log
    held = int(log.split('held back ')[-1].split()[0])
    assert held >= 1, log
    assert listener.imu == list(range(n)) * passes


def test_player_plays_a_ros1_bag_as_ros2(tmp_path):
    """A ROS 1 bag (written by rosbags) played as CDR under the ROS 2 type names: every Imu
    message once, in order, the latched topic transient local; and a rosbag2 sqlite3 bag the
    same way."""
    from bag_formats import drive, write_ros1, write_sqlite
    from rclpy.qos import DurabilityPolicy
    d = drive(n_imu=200)
    d.acc[:, 0] = np.arange(200)                     # the Listener notes linear_acceleration.x
    bags = [write_ros1(tmp_path / 'drive.bag', d, 'lz4', chunk_bytes=4096, latched_static=True),
            write_sqlite(tmp_path / 'drive_db3', d, 'message')]
    for path in bags:
        with in_process_player(('bag', str(path)), ('rate', 8.0), ('start_paused', True)) as \
                (ex, node, player):
            listener = Listener(node)
            pubs = player._publishers_by_topic
            assert set(pubs) >= {IMU_TOPIC, '/vehicle/axles', '/odom'}
            static = pubs.get('/vehicle/static_tire_load')
            if path.suffix == '.bag':
                assert static.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
            assert spin_until(ex, lambda: listener.subs[0].get_publisher_count() >= 1 and all(
                p.get_subscription_count() >= 1 for t, p in pubs.items()
                if t in (IMU_TOPIC, '/vehicle/static_tire_load')), 60.0)
            assert _call(ex, node, '/bag_player/resume').success
            assert spin_until(ex, lambda: player.finished.is_set() and len(listener.imu) == 200 and
                              (static is None or listener.load), 60.0)
        assert player.error is None and player.played == d.message_count + (static is not None)
        assert listener.imu == list(range(200))
        if static is not None:
            assert listener.load == [[2500.0, 2600.0]]
