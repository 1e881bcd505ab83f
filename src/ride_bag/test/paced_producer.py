"""A producer of the suite's sample streams that paces itself on a consumer's ``~/progress``
exactly as the road node does (``ride_common.names``): for the recorder's zero-loss test
and benchmark, and the player's test bags (a test helper, not installed with ride_bag).

Per ride sample i (ride time i / fs) it publishes a ``sensor_msgs/Imu`` on /vehicle/seat/imu and
a ``sensor_msgs/JointState`` on /vehicle/axles (``profiles.STREAM_QOS``), each stamped with the
ride time and carrying i (``linear_acceleration.x``, ``position[0]``), as pre-serialised CDR
bytes (a template whose stamp and value bytes are patched), in blocks of ``block`` samples and
as fast as it can: each block of a topic in one compiled call (``ride_bag._rcltake``, when built;
``--publisher rclpy``: ``Publisher.publish(bytes)`` message by message). Before each block it checks the progress
topics: while any consumer has reported, the block's last sample must stay at most
``lead_s`` of ride time and ``lead_samples`` samples ahead of the slowest report (the latest
report of each consumer counts). Without reports it runs free (at most ``free_rate_hz`` samples
per second if given). ``--wait-for-subscribers`` starts only once every stream has a
subscriber; ``--after-join N`` publishes until a consumer reports, then N samples more
(``--samples`` is then ignored). At the end it waits until the consumers report the last
stamp (without reports: until everything is acknowledged), and prints one JSON line: samples
published, the sample index at which the first report arrived (and when), the lead waits and
the wall times.

    python src/ride_bag/test/paced_producer.py --samples 5000 --wait-for-subscribers
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time

from ride_common.timestamps import join_nanoseconds, split_nanoseconds

STAMP = struct.Struct('<iI')
DOUBLE = struct.Struct('<d')
IMU_TOPIC = '/vehicle/seat/imu'
AXLES_TOPIC = '/vehicle/axles'


def _value_offset(make, serialize) -> int:
    """Byte offset of the float64 that ``make(value)`` sets, found by comparing serialisations."""
    a, b = serialize(make(1.0)), serialize(make(-3.5))
    for k in range(4, len(a) - 7):
        if a[k:k + 8] == DOUBLE.pack(1.0) and b[k:k + 8] == DOUBLE.pack(-3.5):
            return k
    raise RuntimeError('value not found in the serialisation')


def templates():
    """{topic: (type, template bytes, offset of the index value)}: stamp at bytes 4..12."""
    from sensor_msgs.msg import Imu, JointState

    from ridecomfort_ros.messages import serialize

    def imu(v):
        m = Imu()
        m.header.frame_id = 'seat'
        m.linear_acceleration.x, m.linear_acceleration.z = v, 9.81
        return m

    def axles(v):
        m = JointState()
        m.header.frame_id = ''
        m.name = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']
        m.position = [v, 0.0, 0.0, 0.0]
        m.velocity = [0.0] * 4
        m.effort = [0.0] * 4
        return m

    return {IMU_TOPIC: (Imu, serialize(imu(0.0)), _value_offset(imu, serialize)),
            AXLES_TOPIC: (JointState, serialize(axles(0.0)), _value_offset(axles, serialize))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=5000)
    ap.add_argument('--after-join', type=int, default=0)
    ap.add_argument('--fs', type=float, default=1000.0, help='ride sample rate, Hz')
    ap.add_argument('--block', type=int, default=50)
    ap.add_argument('--lead-s', type=float, default=1.0)
    ap.add_argument('--lead-samples', type=int, default=1000)
    ap.add_argument('--progress', default='/bag_recorder/progress')
    ap.add_argument('--free-rate-hz', type=float, default=0.0)
    ap.add_argument('--wait-for-subscribers', action='store_true')
    ap.add_argument('--publisher', choices=('compiled', 'rclpy'), default=None,
                    help='publish each block with one compiled call (ride_bag._rcltake, the '
                         'default when built) or with rclpy, message by message')
    ap.add_argument('--timeout', type=float, default=120.0, help='give up after this long, s')
    a = ap.parse_args(argv)

    from ridecomfort_ros.transport import configure_transport
    configure_transport()
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Header

    from ride_common import names
    from ridecomfort_ros import profiles

    publish_block = None
    if a.publisher != 'rclpy':
        try:
            from ride_bag._rcltake import publish_serialized as publish_block
        except ImportError:
            if a.publisher == 'compiled':
                raise
    rclpy.init()
    node = Node('paced_producer')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    reports: dict[str, int] = {}

    def on_progress(msg, topic=a.progress):
        if not names.parse_progress_frame(msg.frame_id)[1]:           # a report (not ready, left)
            reports[topic] = join_nanoseconds(msg.stamp.sec, msg.stamp.nanosec)

    node.create_subscription(Header, a.progress, on_progress, profiles.PROGRESS_QOS)
    streams = []
    for topic, (cls, data, offset) in templates().items():
        streams.append((node.create_publisher(cls, topic, profiles.STREAM_QOS),
                        bytearray(data), offset))
    deadline = time.monotonic() + a.timeout
    result = {'samples': 0, 'joined_at': None, 'lead_waits': 0, 'topics': [IMU_TOPIC, AXLES_TOPIC],
              'publisher': 'compiled' if publish_block else 'rclpy'}
    try:
        if a.wait_for_subscribers:
            while not all(pub.get_subscription_count() for pub, _, _ in streams):
                executor.spin_once(timeout_sec=0.02)
                if time.monotonic() > deadline:
                    raise TimeoutError('no subscribers')
        print('publishing', flush=True)
        fs_ns = 1e9 / a.fs
        lead_ns = a.lead_s * 1e9
        n_total = a.samples
        i = 0
        t_start = time.monotonic()
        cpu_start = time.process_time()
        while a.after_join or i < n_total:
            executor.spin_once(timeout_sec=0)
            if reports and result['joined_at'] is None:
                result['joined_at'] = i
                result['join_wall_s'] = time.monotonic() - t_start
                if a.after_join:
                    n_total = i + a.after_join
                    a.after_join = 0
            end = min(i + a.block, n_total) if not a.after_join else i + a.block
            last = end - 1
            while reports:
                slowest = min(reports.values())
                if last * fs_ns <= slowest + lead_ns and last - slowest / fs_ns <= a.lead_samples:
                    break
                result['lead_waits'] += 1
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    raise TimeoutError(f'no progress past {slowest / 1e9:.3f} s')
            if not reports and a.free_rate_hz:
                delay = t_start + i / a.free_rate_hz - time.monotonic()
                if delay > 0:
                    executor.spin_once(timeout_sec=delay)
                    continue
            if publish_block is not None:
                for pub, buf, offset in streams:
                    block = []
                    for k in range(i, end):
                        ns = round(k * fs_ns)
                        STAMP.pack_into(buf, 4, *split_nanoseconds(ns))
                        DOUBLE.pack_into(buf, offset, float(k))
                        block.append(bytes(buf))
                    with pub.handle:
                        publish_block(pub.handle.pointer, block)
            else:
                for k in range(i, end):
                    ns = round(k * fs_ns)
                    for pub, buf, offset in streams:
                        STAMP.pack_into(buf, 4, *split_nanoseconds(ns))
                        DOUBLE.pack_into(buf, offset, float(k))
                        pub.publish(bytes(buf))
            i = end
        result['samples'] = i
        result['publish_wall_s'] = time.monotonic() - t_start
        result['publish_cpu_s'] = time.process_time() - cpu_start
        last_ns = round((i - 1) * fs_ns)
        # done when the consumers report the last stamp (or, without reports, all acknowledged:
        # that can take a writer heartbeat, 3 s)
        while (min(reports.values()) < last_ns) if reports else not all(
                pub.wait_for_all_acked(Duration(nanoseconds=0)) for pub, _, _ in streams):
            executor.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                result['incomplete'] = True
                break
        result['wall_s'] = time.monotonic() - t_start
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    print(json.dumps(result), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
