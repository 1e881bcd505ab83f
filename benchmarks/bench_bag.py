"""ride_bag: recording throughput with zero loss, and reading a one-hour 1 kHz seat-IMU bag.

Recording: ``bag_recorder_node`` in one process, a publisher of sensor_msgs/Imu (reliable,
depth 1000) at a fixed rate in another, published against recorded counts (from the closed
bag). Each rate is run several times; medians are quoted.

Reading: a one-hour bag written with BagWriter - /vehicle/seat/imu at 1 kHz (3.6 M Imu
messages, varying values) plus /vehicle/state at 100 Hz - read with
``BagReader.read_imu`` (vectorised numpy path; ``read_joint_state`` for the JointState
topic) from the finished bag and from the same file
with its summary cut off (the streaming-scan path of an unfinished recording). The decoded
values are checked against what was written. The generic ``messages()`` path (rclpy
deserialize_message per message) is timed on one minute of the same bag for comparison.

    .venv/bin/python benchmarks/bench_bag.py [--quick] [--rates 5000,10000,20000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))   # 1-100: valid DDS ports

import numpy as np  # noqa: E402

VENV_BIN = Path(sys.executable).parent
IMU_TOPIC = '/vehicle/seat/imu'
T0 = 1_700_000_000_000_000_000


# -- recording --------------------------------------------------------------------------------

def publish(rate: float, n: int) -> None:
    """Child process: publish n Imu at ``rate`` Hz once the recorder is matched."""
    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import Imu
    rclpy.init()
    node = Node('bench_imu_publisher')
    pub = node.create_publisher(Imu, IMU_TOPIC,
                                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(0.5)
    m = Imu()
    m.header.frame_id = 'seat_imu_link'
    t0 = time.perf_counter()
    for i in range(n):
        target = t0 + i / rate
        while True:
            now = time.perf_counter()
            if now >= target:
                break
            if target - now > 0.002:
                time.sleep(target - now - 0.001)
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
        m.linear_acceleration.x = float(i)
        pub.publish(m)
    achieved = n / (time.perf_counter() - t0)
    time.sleep(1.0)
    print(f'{achieved:.0f}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def record_once(rate: float, seconds: float, tmp: Path) -> tuple[int, int, float]:
    from ride_bag import BagReader
    out = tmp / f'rec_{int(rate)}_{time.monotonic_ns()}'
    n = int(rate * seconds)
    rec = subprocess.Popen([str(VENV_BIN / 'bag_recorder_node'), '--ros-args',
                            '-p', f'output:={out}', '-p', 'discovery_period:=0.1'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pub = None
    try:
        pub = subprocess.Popen([sys.executable, __file__, '--publish', str(rate), str(n)],
                               stdout=subprocess.PIPE, text=True)
        achieved = float(pub.communicate(timeout=seconds + 60)[0].strip().splitlines()[-1])
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=30)
    finally:
        for p in (pub, rec):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
    with BagReader(out) as r:
        recorded = r.topics[IMU_TOPIC].message_count if IMU_TOPIC in r.topics else 0
    shutil.rmtree(out, ignore_errors=True)
    return n, recorded, achieved


def bench_recording(rates, repeats, seconds, tmp):
    print(f'recording: recorder process + publisher process, Imu reliable depth 1000, '
          f'{seconds:.0f} s per run, {repeats} runs per rate')
    for rate in rates:
        runs = [record_once(rate, seconds, tmp) for _ in range(repeats)]
        lost = [n - rec for n, rec, _ in runs]
        print(f'  {rate:>7.0f} Hz requested, {statistics.median(r[2] for r in runs):>7.0f} Hz '
              f'achieved: published {runs[0][0]}, recorded median {statistics.median(r[1] for r in runs):.0f}, '
              f'lost per run {lost} -> {"zero loss" if not any(lost) else "LOSS"}')


# -- reading ----------------------------------------------------------------------------------

def write_hour_bag(path: Path, seconds: int, imu_hz: int = 1000) -> np.ndarray:
    """The seat-IMU bag; returns the written linear_acceleration.z values."""
    from sensor_msgs.msg import Imu, JointState

    from ride_bag import BagWriter
    from ridecomfort_ros.messages import serialize
    m = Imu()
    m.header.frame_id = 'seat_imu_link'
    template = np.frombuffer(serialize(m), dtype=np.uint8)
    size = template.size
    body = 4                         # after the CDR encapsulation header
    acc_z = body + 32 + 8 * 27       # frame_id of 14 bytes: doubles at align8(12 + 14) = 32
    js = serialize(JointState(name=['z_body', 'pitch', 'z_seat'], position=[0.0, 0.0, 0.0]))
    n = seconds * imu_hz
    rng = np.random.default_rng(0)
    values = np.empty(n)
    block = 100_000
    with BagWriter(path) as w:
        w.add_topic(IMU_TOPIC, 'sensor_msgs/msg/Imu')
        w.add_topic('/vehicle/state', 'sensor_msgs/msg/JointState')
        for b0 in range(0, n, block):
            k = min(block, n - b0)
            idx = np.arange(b0, b0 + k)
            t = T0 + idx * (1_000_000_000 // imu_hz)
            rows = np.repeat(template[None, :], k, axis=0)
            rows[:, body:body + 4] = (t // 10**9).astype('<i4').view(np.uint8).reshape(k, 4)
            rows[:, body + 4:body + 8] = (t % 10**9).astype('<u4').view(np.uint8).reshape(k, 4)
            z = 9.81 + 0.5 * np.sin(2 * np.pi * 1.5 * idx / imu_hz) + 0.05 * rng.normal(size=k)
            values[b0:b0 + k] = z
            rows[:, acc_z:acc_z + 8] = z.astype('<f8').view(np.uint8).reshape(k, 8)
            raw = rows.tobytes()
            for j in range(k):
                w.write(IMU_TOPIC, raw[j * size:(j + 1) * size], int(t[j]))
                if (b0 + j) % (imu_hz // 100) == 0:
                    w.write('/vehicle/state', js, int(t[j]) + 1)
    return values


def median_time(fn, repeats):
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def bench_reading(seconds, repeats, tmp):
    from ride_bag import BagReader
    from ridecomfort_ros.messages import decoder
    path = tmp / 'hour'
    t0 = time.perf_counter()
    values = write_hour_bag(path, seconds)
    t_write = time.perf_counter() - t0
    f = path / 'hour_0.mcap'
    size = f.stat().st_size
    print(f'reading: {seconds} s of 1 kHz Imu ({values.size} messages) + 100 Hz JointState, '
          f'{size / 1e9:.2f} GB, written in {t_write:.1f} s '
          f'({values.size / t_write:.0f} msg/s through BagWriter.write)')

    def read(p):
        with BagReader(p) as r:
            return r.read_imu(IMU_TOPIC)

    t, s = median_time(lambda: read(path), repeats)
    assert len(s) == values.size and s.slow_path_count == 0
    np.testing.assert_array_equal(s.linear_acceleration[:, 2], values)
    assert np.all(np.diff(s.stamp_ns) == 1_000_000)
    print(f'  finished bag, read_imu: median {t:.2f} s over {repeats} runs '
          f'({values.size / t / 1e6:.2f} M msg/s), values verified')
    def read_state():
        with BagReader(path) as r:
            return r.read_joint_state('/vehicle/state')

    t, js = median_time(read_state, repeats)
    assert len(js) == seconds * 100 and js.slow_path_count == 0
    print(f'  finished bag, read_joint_state (/vehicle/state, {len(js)} messages): '
          f'median {t:.2f} s ({len(js) / t / 1e6:.2f} M msg/s)')
    with BagReader(path) as r:
        t_open, _ = median_time(lambda: BagReader(path).close(), repeats)
        print(f'  open (summary + per-topic spans): median {t_open * 1e3:.0f} ms')
        minute = r.start_ns + 60 * 10**9
        tg, n = median_time(lambda: sum(1 for m in r.messages(IMU_TOPIC, end_ns=minute, decode=decoder)
                                        if m.msg is not None), 1)
        print(f'  generic messages() + deserialize_message: {n / tg:.0f} msg/s '
              f'(-> {values.size / (n / tg):.0f} s for the hour)')
    # the whole analysis a user runs: ridecomfort bag analyze (read + stamps + ISO 2631-1)
    from comfort_eval.bag_analysis import analyze_bag
    t_an, res = median_time(lambda: analyze_bag(path), 1)
    print(f'  ridecomfort bag analyze (read_imu + stamp checks + ISO 2631-1 evaluation): {t_an:.2f} s, '
          f'a_w {res.seat["aw"]:.4f} m/s^2 over {res.seat["duration_s"]:.0f} s')
    # the same data as an unfinished recording: no summary, no footer, no metadata.yaml
    cut = tmp / 'unfinished.mcap'
    with open(f, 'rb') as src, open(cut, 'wb') as dst:
        remaining = size - 4096
        while remaining > 0:
            chunk = src.read(min(remaining, 64 << 20))
            dst.write(chunk)
            remaining -= len(chunk)
    shutil.rmtree(path)
    t, s = median_time(lambda: read(cut), repeats)
    print(f'  unfinished file (streaming scan), read_imu: median {t:.2f} s, '
          f'{len(s)} of {values.size} messages recovered')
    cut.unlink()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='6 min bag, 1 run per rate')
    ap.add_argument('--rates', default='5000,10000,20000')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--seconds', type=float, default=5.0, help='seconds per recording run')
    ap.add_argument('--publish', nargs=2, metavar=('RATE', 'N'), help=argparse.SUPPRESS)
    ap.add_argument('--skip-record', action='store_true')
    ap.add_argument('--skip-read', action='store_true')
    args = ap.parse_args()
    if args.publish:
        publish(float(args.publish[0]), int(args.publish[1]))
        return
    repeats = 1 if args.quick else args.repeats
    with tempfile.TemporaryDirectory(prefix='bench_bag_') as d:
        tmp = Path(d)
        if not args.skip_record:
            bench_recording([float(r) for r in args.rates.split(',')], repeats, args.seconds, tmp)
        if not args.skip_read:
            bench_reading(360 if args.quick else 3600, repeats, tmp)


if __name__ == '__main__':
    main()
