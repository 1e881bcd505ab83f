"""bag_recorder_node: zero loss against a producer running flat out, paced on the recorder's
progress as the road node is; throughput, the recorder's CPU per message and peak memory; and
the same messages written to a bag without DDS by ride_bag's writer and by rosbags' (a
pure-Python peer), side by side.

Each run starts ``bag_recorder_node`` (``python -m ride_bag.bag_recorder_node``, recording
/vehicle/seat/imu and /vehicle/axles) and ``src/ride_bag/test/paced_producer.py`` (sensor_msgs/Imu and
sensor_msgs/JointState per ride sample, pre-serialised bytes, ``profiles.STREAM_QOS``, as fast
as it can while staying at most ``--lead-s`` of ride time and ``--lead-samples`` samples ahead
of ``/bag_recorder/progress``) as two processes:

* ``recorder first``: the recorder runs, the producer waits for its subscriptions and publishes
  ``--samples`` samples: every message must be recorded;
* ``recorder after``: the producer runs unpaced and flat out (no report yet), the recorder is
  started ~1 s later, and the producer publishes ``--samples`` more samples from the recorder's
  first report on: every message from the first recorded one of each topic on must be there.

Published and recorded counts per topic are compared message by message (the sample index
each message carries, read back from the closed bag). Throughput = messages recorded per second
of the paced phase (from the first report to the end of publishing): the recorder's if the
producer waited for it (``lead waits`` > 0), else the producer's. The recorder's CPU per message
(all its threads, from /proc, over the paced phase; the part in Fast DDS's receive threads
apart) says what it could take on one core of this machine whatever the producer does:
``capacity = 1 / CPU per message``. Peak memory = the recorder's VmHWM before it is stopped.
Then the writers alone: the same pre-serialised messages written by ``BagWriter.write_many``
(the recorder's path), ``BagWriter.write`` (one call per message) and rosbags' ``Writer``
(mcap storage), CPU time per message. Medians over ``--repeats`` runs.

    .venv/bin/python benchmarks/bench_recorder.py [--quick] [--samples 100000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

#: ride_bag's test helpers (the paced producer) are not installed: imported and run from here.
RIDE_BAG_TEST = Path(__file__).resolve().parents[1] / 'src' / 'ride_bag' / 'test'
sys.path.insert(0, str(RIDE_BAG_TEST))

TOPICS = ('/vehicle/seat/imu', '/vehicle/axles')


def _env():
    from ridecomfort_ros.transport import configure_transport
    env = dict(os.environ)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    configure_transport(env)
    return env


def _thread_cpu(pid: int) -> dict[str, float]:
    """CPU seconds per thread name of a process (from /proc)."""
    out: dict[str, float] = {}
    tick = os.sysconf('SC_CLK_TCK')
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat') as f:
                stat = f.read()
        except OSError:
            continue
        name = stat[stat.index('(') + 1:stat.rindex(')')]
        fields = stat[stat.rindex(')') + 2:].split()
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def _peak_rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024
    return float('nan')


def run_once(mode: str, samples: int, lead_s: float, lead_samples: int, tmp: Path, env) -> dict:
    from ride_bag import BagReader
    out = tmp / f'{mode}_{time.monotonic_ns()}'
    recorder_cmd = [sys.executable, '-m', 'ride_bag.bag_recorder_node', '--ros-args',
                    '-p', f'output:={out}', '-p', 'discovery_period:=0.1',
                    '-p', f'topics:=[{",".join(TOPICS)}]']
    producer_cmd = [sys.executable, str(RIDE_BAG_TEST / 'paced_producer.py'), '--lead-s', str(lead_s),
                    '--lead-samples', str(lead_samples), '--timeout', '600']
    if mode == 'recorder first':
        producer_cmd += ['--samples', str(samples), '--wait-for-subscribers']
    else:
        producer_cmd += ['--after-join', str(samples)]
    procs = []

    def start(cmd):
        procs.append(subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True))
        return procs[-1]
    try:
        if mode == 'recorder first':
            rec = start(recorder_cmd)
            prod = start(producer_cmd)
            assert 'publishing' in prod.stdout.readline()
        else:
            prod = start(producer_cmd)
            assert 'publishing' in prod.stdout.readline()
            time.sleep(1.0)             # the producer runs unpaced, flat out, meanwhile
            rec = start(recorder_cmd)
            deadline = time.monotonic() + 120
            while not os.path.exists(out) and rec.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
        cpu0 = _thread_cpu(rec.pid)
        log = prod.stdout.read()
        cpu1 = _thread_cpu(rec.pid)
        prod.wait(timeout=900)
        peak = _peak_rss_mb(rec.pid)
        rec.send_signal(signal.SIGINT)
        rec_log, _ = rec.communicate(timeout=120)
        assert rec.returncode == 0, rec_log
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    result = json.loads(log.strip().splitlines()[-1])
    published = result['samples']
    row = {'published': published, 'joined_at': result['joined_at'], 'peak_mb': peak,
           'lead_waits': result['lead_waits'], 'publisher': result.get('publisher', 'rclpy')}
    spent = {k: cpu1.get(k, 0.0) - cpu0.get(k, 0.0) for k in cpu1}
    with BagReader(out) as r:
        series = {TOPICS[0]: r.read_imu(TOPICS[0]).linear_acceleration[:, 0],
                  TOPICS[1]: r.read_joint_state(TOPICS[1]).position[:, 0]}
    lost = 0
    for topic, index in series.items():
        first = int(index[0]) if index.size else published
        expected = np.arange(first, published)
        ok = index.size == expected.size and np.array_equal(index, expected)
        lost += expected.size - np.intersect1d(index, expected).size
        row[topic] = (first, int(index.size), published - first, ok)
    row['lost'] = lost
    paced_samples = published - (result['joined_at'] or 0)
    paced_s = result['publish_wall_s'] - result.get('join_wall_s', 0.0)
    row['throughput'] = 2 * paced_samples / paced_s
    # CPU over the whole run from the measurement's start (recorder first: all of it; after:
    # from its start, so its own start-up is in it: an upper bound)
    taken = sum(len(v) for v in series.values())
    row['cpu_us'] = 1e6 * sum(spent.values()) / taken
    row['dds_us'] = 1e6 * sum(v for k, v in spent.items() if k.startswith('dds.')) / taken
    row['producer_us'] = 1e6 * result['publish_cpu_s'] / (2 * published)
    shutil.rmtree(out, ignore_errors=True)
    return row


def writers(n: int, repeats: int, tmp: Path) -> dict[str, float]:
    """CPU us per message writing ``n`` Imu + ``n`` JointState pre-serialised messages (in
    blocks of 50 samples per topic, as the recorder gets them), per writer; medians."""
    from paced_producer import DOUBLE, STAMP, templates
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from ride_bag import BagReader, BagWriter
    blocks = []
    for topic, (cls, template, offset) in templates().items():
        buf = bytearray(template)
        datas, times = [], []
        for k in range(n):
            STAMP.pack_into(buf, 4, 1 + k // 1000, (k % 1000) * 1_000_000)
            DOUBLE.pack_into(buf, offset, float(k))
            datas.append(bytes(buf))
            times.append(1_000_000_000 + k * 1_000_000)
        blocks.append((topic, f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}', datas, times))
    store = get_typestore(Stores.ROS2_JAZZY)

    def ours_many(path):
        with BagWriter(path) as w:
            for topic, type_name, _, _ in blocks:
                w.add_topic(topic, type_name)
            for start in range(0, n, 50):
                for topic, _, datas, times in blocks:
                    w.write_many(topic, datas[start:start + 50], times[start:start + 50],
                                 times[start:start + 50])

    def ours_one(path):
        with BagWriter(path) as w:
            for topic, type_name, _, _ in blocks:
                w.add_topic(topic, type_name)
            for k in range(n):
                for topic, _, datas, times in blocks:
                    w.write(topic, datas[k], times[k], times[k])

    def theirs(path):
        with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = [w.add_connection(topic, type_name, typestore=store)
                     for topic, type_name, _, _ in blocks]
            for k in range(n):
                for conn, (_, _, datas, times) in zip(conns, blocks):
                    w.write(conn, times[k], datas[k])

    result = {}
    for name, write in (('ride_bag BagWriter.write_many (the recorder\'s path)', ours_many),
                        ('ride_bag BagWriter.write (one call per message)', ours_one),
                        ('rosbags rosbag2.Writer (mcap storage)', theirs)):
        times = []
        for i in range(repeats):
            path = tmp / f'writer_{len(result)}_{i}'
            t0 = time.process_time()
            write(path)
            times.append(time.process_time() - t0)
            with BagReader(path) as r:
                assert r.message_count == 2 * n, (name, r.message_count)
            shutil.rmtree(path)
        result[name] = 1e6 * statistics.median(times) / (2 * n)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=100_000, help='ride samples per run')
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--lead-s', type=float, default=2.0)
    ap.add_argument('--lead-samples', type=int, default=1000)
    ap.add_argument('--quick', action='store_true', help='20000 samples, 1 run')
    a = ap.parse_args()
    if a.quick:
        a.samples, a.repeats = 20_000, 1
    env = _env()
    os.environ.update(env)
    tmp = Path(tempfile.mkdtemp(prefix='bench_recorder_'))
    print(f'bag_recorder_node vs a paced flat-out producer: Imu + JointState per ride sample at '
          f'1 kHz ride rate, lead {a.lead_s} s / {a.lead_samples} samples, {a.samples} samples '
          f'per run, {a.repeats} runs, medians')
    total_lost = 0
    try:
        for mode in ('recorder first', 'recorder after'):
            rows = [run_once(mode, a.samples, a.lead_s, a.lead_samples, tmp, env)
                    for _ in range(a.repeats)]
            total_lost += sum(r['lost'] for r in rows)
            print(f'  {mode}:')
            for topic in TOPICS:
                cells = ', '.join(f'{rec}/{exp} from #{first}{"" if ok else " LOSS"}'
                                  for first, rec, exp, ok in (r[topic] for r in rows))
                print(f'    {topic:<20} recorded/published-from-first-recorded: {cells}')
            cpu = statistics.median(r['cpu_us'] for r in rows)
            throughput = statistics.median(r['throughput'] for r in rows)
            print(f'    lost {sum(r["lost"] for r in rows)}; throughput median {throughput:,.0f} '
                  f'msg/s (lead waits median '
                  f'{statistics.median(r["lead_waits"] for r in rows):.0f}: '
                  f'{"the recorder" if min(r["lead_waits"] for r in rows) else "the producer"} '
                  f'set the pace); recorder CPU {cpu:.1f} us/msg, of it '
                  f'{statistics.median(r["dds_us"] for r in rows):.1f} in Fast DDS\'s receive '
                  f'threads: capacity {1e6 / cpu:,.0f} msg/s on one core; producer '
                  f'({rows[0]["publisher"]}) {statistics.median(r["producer_us"] for r in rows):.1f}'
                  f' us/msg; recorder peak RSS median '
                  f'{statistics.median(r["peak_mb"] for r in rows):.0f} MB'
                  + ('' if mode == 'recorder first' else
                     '; producer samples before the first report median '
                     f'{statistics.median(r["joined_at"] for r in rows):,.0f}'))
            if mode == 'recorder first':
                recorded = throughput
        print(f'the same {2 * a.samples:,} messages written to a bag without DDS (CPU per message, '
              f'median of {a.repeats}):')
        written = writers(a.samples, a.repeats, tmp)
        for name, us in written.items():
            print(f'  {name:<52} {us:5.2f} us/msg = {1e6 / us:>9,.0f} msg/s')
        rosbags_rate = 1e6 / written['rosbags rosbag2.Writer (mcap storage)']
        ours_rate = 1e6 / written['ride_bag BagWriter.write_many (the recorder\'s path)']
        print(f'  ratio: BagWriter.write_many / rosbags Writer {ours_rate / rosbags_rate:.2f}x; '
              f'the recorder end to end over DDS (recorder first) / rosbags Writer alone '
              f'{recorded / rosbags_rate:.2f}x')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'messages lost in all runs: {total_lost} ({"zero loss" if not total_lost else "LOSS"})')


if __name__ == '__main__':
    main()
