"""bag_player_node: timing accuracy and achieved speed at rates 1, 4 and 10 with a 1 kHz seat
IMU bag, and messages lost (must be 0).

Each run plays a bag of ``--seconds`` of sensor_msgs/Imu at 1 kHz (regular stamps; sample index
in ``linear_acceleration.x``) with ``python -m ride_bag.bag_player_node`` (its own process, started
paused, resumed by service once the listener is matched) into a KEEP_ALL reliable raw
subscription of this process. Timing uses the rmw receive time of every message (taken by the
middleware on arrival, not by the Python callback): expected offsets are (log time - first log
time) / rate; the constant latency (median of actual - expected) is removed and the absolute
residual is the timing error (median and 95th percentile, also as a fraction of the played
message period 1 ms / rate); achieved speed = requested rate / slope of actual against
expected offsets (1.000 = exact). Lost = messages played minus received, checked index by
index (in order, each once). Medians over ``--repeats`` runs.

    .venv/bin/python benchmarks/bench_player.py [--quick] [--seconds 5] [--repeats 3]
                                                [--rates 1,4,10] [--qos-facts]

``--qos-facts`` also re-measures what the player's docstring states about Fast DDS here: a
KEEP_ALL writer (this process) into a reader of another process that does not take for a while
(KEEP_ALL, KEEP_LAST 10000, KEEP_LAST 3000): how many samples the writer accepts before
``publish`` blocks, how long it blocks and what it raises, how many samples the reader holds,
whether every sample arrives once the reader takes; the same with the reader in this process;
and how long ``wait_for_all_acked`` takes to turn true after a small burst.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time

import numpy as np

#: ride_bag's test helpers (the paced producer) are not installed: imported and run from here.
RIDE_BAG_TEST = Path(__file__).resolve().parents[1] / 'src' / 'ride_bag' / 'test'
sys.path.insert(0, str(RIDE_BAG_TEST))

IMU_TOPIC = '/vehicle/seat/imu'
T0 = 1_700_000_000_000_000_000


def write_bag(path: Path, n: int, hz: float = 1000.0) -> None:
    from paced_producer import templates

    from ride_bag import BagWriter, qos
    _, template, offset = templates()[IMU_TOPIC]
    buf = bytearray(template)
    with BagWriter(path) as w:
        w.add_topic(IMU_TOPIC, 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        for i in range(n):
            t = T0 + round(i * 1e9 / hz)
            struct.pack_into('<iI', buf, 4, t // 10**9, t % 10**9)
            struct.pack_into('<d', buf, offset, float(i))
            w.write(IMU_TOPIC, bytes(buf), t)


def play_once(bag: Path, n: int, rate: float, offset: int, env) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    from std_srvs.srv import Trigger

    from ridecomfort_ros.queued import take_queued
    rx, index = [], []
    p = subprocess.Popen([sys.executable, '-m', 'ride_bag.bag_player_node', '--ros-args',
                          '-p', f'bag:={bag}', '-p', f'rate:={rate}', '-p', 'start_paused:=true',
                          '-p', 'wait_for_subscribers:=1'],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('bench_listener', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        sub = None

        def on_imu(data, info):
            for data, info in [(data, info), *take_queued(sub)]:
                rx.append(info['received_timestamp'])
                index.append(struct.unpack_from('<d', data, offset)[0])
        sub = node.create_subscription(
            Imu, IMU_TOPIC, on_imu, QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                                               reliability=ReliabilityPolicy.RELIABLE), raw=True)
        client = node.create_client(Trigger, '/bag_player/resume')

        def spin_until(pred, timeout):
            deadline = time.monotonic() + timeout
            while not pred() and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            return pred()
        assert spin_until(lambda: sub.get_publisher_count() >= 1 and client.service_is_ready(),
                          60), 'player not found'
        future = client.call_async(Trigger.Request())
        assert spin_until(future.done, 60), 'no answer from the player'
        assert spin_until(lambda: p.poll() is not None, n / 1000 / rate + 120), 'player hangs'
        spin_until(lambda: len(rx) >= n, 10)
        node.destroy_node()
        ex.shutdown()
    finally:
        ctx.try_shutdown()
        if p.poll() is None:
            p.kill()
        log, _ = p.communicate(timeout=30)
    assert p.returncode == 0, log
    rx_ns = np.array(rx, dtype=np.int64)
    got = np.array(index).astype(np.int64)
    in_order = got.size == n and np.array_equal(got, np.arange(n))
    lost = n - np.unique(got).size
    expected = got * (1e6 / rate)                      # ns: 1 ms per sample, scaled by rate
    actual = (rx_ns - rx_ns[0]).astype(float)
    latency = np.median(actual - expected)
    err = np.abs(actual - expected - latency)
    slope = np.polyfit(expected, actual, 1)[0]
    return {'median_ms': np.median(err) / 1e6, 'p95_ms': np.percentile(err, 95) / 1e6,
            'speed': 1.0 / slope, 'lost': int(lost), 'in_order': bool(in_order),
            'received': int(got.size)}


def qos_reader(kind: str, depth: int, n: int) -> None:
    """Child process of --qos-facts: subscribe, take nothing until told, then report what the
    history held and how many samples arrived in all."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    rclpy.init()
    node = Node('qos_facts_reader')
    sub = node.create_subscription(Imu, '/qos_facts', lambda m: None, QoSProfile(
        history=HistoryPolicy.KEEP_ALL if kind == 'all' else HistoryPolicy.KEEP_LAST,
        depth=depth, reliability=ReliabilityPolicy.RELIABLE), raw=True)

    def take_all():
        k = 0
        while True:
            with sub.handle:
                if sub.handle.take_message(sub.msg_type, True) is None:
                    return k
            k += 1
    print('ready', flush=True)
    sys.stdin.readline()                           # 'take'
    held = take_all()
    total, idle_since = held, time.monotonic()
    while total < n and time.monotonic() - idle_since < 10:
        k = take_all()
        if k:
            total, idle_since = total + k, time.monotonic()
        time.sleep(0.001)
    print(f'{held} {total}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def qos_facts(env) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.duration import Duration
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                          reliability=ReliabilityPolicy.RELIABLE)
    data = serialize_message(Imu())
    n = 15000
    print('Fast DDS facts (KEEP_ALL reliable writer, sensor_msgs/Imu):')

    def fill(pub):
        """Publish until one fails: (accepted, seconds the failing publish blocked, error)."""
        for i in range(n):
            t0 = time.monotonic()
            try:
                pub.publish(data)
            except Exception as e:              # noqa: BLE001 - reported
                return i, time.monotonic() - t0, str(e).split(',')[0]
        return n, 0.0, ''

    def finish(pub, start):
        for _ in range(start, n):
            while True:
                try:
                    pub.publish(data)
                    break
                except Exception:               # noqa: BLE001 - writer history full: retry
                    time.sleep(0.001)

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('qos_facts_writer', context=ctx)
        for kind, depth in (('all', 1), ('last', 10000), ('last', 3000)):
            reader = subprocess.Popen([sys.executable, __file__, '--qos-reader', kind, str(depth),
                                       str(n)], env=env, stdin=subprocess.PIPE,
                                      stdout=subprocess.PIPE, text=True)
            assert reader.stdout.readline().strip() == 'ready'
            pub = node.create_publisher(Imu, '/qos_facts', keep_all)
            deadline = time.monotonic() + 60
            while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
                time.sleep(0.01)
            accepted, blocked, error = fill(pub)
            if not error:                       # let the last samples arrive before taking
                t0 = time.monotonic()
                while not pub.wait_for_all_acked(Duration(nanoseconds=0)) and \
                        time.monotonic() - t0 < 10:
                    time.sleep(0.01)
            reader.stdin.write('take\n')
            reader.stdin.flush()
            finish(pub, accepted)
            held, total = map(int, reader.communicate(timeout=120)[0].split())
            name = 'KEEP_ALL' if kind == 'all' else f'KEEP_LAST {depth}'
            print(f'  reader {name:<15} (other process, not taking): writer accepted '
                  f'{accepted} before a publish failed'
                  + (f' after blocking {blocked * 1e3:.0f} ms ({error})' if error else
                     ' (never blocked)')
                  + f'; the reader held {held}; it received {total} of {n} in all')
            node.destroy_publisher(pub)
        # the same within one process
        reader_node = Node('qos_facts_local_reader', context=ctx)
        sub = reader_node.create_subscription(Imu, '/qos_facts_local', lambda m: None,
                                              keep_all, raw=True)
        pub = node.create_publisher(Imu, '/qos_facts_local', keep_all)
        while pub.get_subscription_count() == 0:
            time.sleep(0.01)
        accepted, _, _ = fill(pub)

        def take_all():
            k = 0
            while True:
                with sub.handle:
                    if sub.handle.take_message(sub.msg_type, True) is None:
                        return k
                k += 1
        got = take_all()
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            got += take_all()
            time.sleep(0.01)
        print(f'  reader KEEP_ALL in this process: writer accepted {accepted}; the reader got '
              f'{got} of them within 5 s of being drained (refused samples resent: '
              f'{"yes" if got >= accepted else "no"})')
        # acknowledgement latency after a small burst (reader of another process, taking)
        reader = subprocess.Popen([sys.executable, __file__, '--qos-reader', 'all', '1', '4040'],
                                  env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                  text=True)
        assert reader.stdout.readline().strip() == 'ready'
        reader.stdin.write('take\n')
        reader.stdin.flush()
        pub = node.create_publisher(Imu, '/qos_facts', keep_all)
        while pub.get_subscription_count() == 0:
            time.sleep(0.01)
        time.sleep(0.5)
        for burst in (10, 1000):
            latency = []
            for _ in range(4):
                for _ in range(burst):
                    pub.publish(data)
                t0 = time.monotonic()
                while not pub.wait_for_all_acked(Duration(nanoseconds=0)) and \
                        time.monotonic() - t0 < 10:
                    time.sleep(0.001)
                latency.append(time.monotonic() - t0)
                time.sleep(0.05)
            print(f'  wait_for_all_acked(0) after bursts of {burst}, 4 times: true after '
                  + ', '.join(f'{x * 1e3:.0f}' for x in latency) + ' ms')
        reader.stdin.close()
        reader.kill()
        reader.wait()
    finally:
        ctx.try_shutdown()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--seconds', type=float, default=5.0, help='bag length at 1 kHz')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--rates', default='1,4,10')
    ap.add_argument('--quick', action='store_true', help='2 s bag, 1 run per rate')
    ap.add_argument('--qos-facts', action='store_true', help='also measure the Fast DDS facts')
    ap.add_argument('--qos-reader', nargs=3, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.qos_reader:
        qos_reader(a.qos_reader[0], int(a.qos_reader[1]), int(a.qos_reader[2]))
        return
    if a.quick:
        a.seconds, a.repeats = 2.0, 1
    from ridecomfort_ros.transport import configure_transport
    env = dict(os.environ)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    configure_transport(env)
    os.environ.update(env)
    from paced_producer import templates
    offset = templates()[IMU_TOPIC][2]
    n = int(a.seconds * 1000)
    tmp = Path(tempfile.mkdtemp(prefix='bench_player_'))
    bag = tmp / 'imu_1khz'
    total_lost = 0
    try:
        write_bag(bag, n)
        print(f'bag_player_node (own process) -> KEEP_ALL reliable subscriber: {a.seconds:g} s of '
              f'1 kHz Imu ({n} messages), {a.repeats} runs per rate, medians; timing error = '
              f'|receive - scheduled| after removing the constant latency')
        for rate in (float(r) for r in a.rates.split(',')):
            runs = [play_once(bag, n, rate, offset, env) for _ in range(a.repeats)]
            med = {k: statistics.median(r[k] for r in runs)
                   for k in ('median_ms', 'p95_ms', 'speed')}
            period_ms = 1.0 / rate
            lost = sum(r['lost'] for r in runs)
            total_lost += lost
            print(f'  rate {rate:>4g}: timing error median {med["median_ms"]:.3f} ms '
                  f'({med["median_ms"] / period_ms:.2f} of the {period_ms:.2f} ms period), p95 '
                  f'{med["p95_ms"]:.3f} ms ({med["p95_ms"] / period_ms:.2f}); achieved speed '
                  f'{med["speed"]:.4f} x requested; lost {lost} of {n * a.repeats}'
                  f'{"" if all(r["in_order"] for r in runs) else " (NOT in order)"}')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'messages lost in all runs: {total_lost} ({"zero loss" if not total_lost else "LOSS"})')
    if a.qos_facts:
        qos_facts(env)


if __name__ == '__main__':
    main()
