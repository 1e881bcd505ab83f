"""bag_recorder_node: zero loss against a producer running flat out, paced on the recorder's
progress as the road node is; throughput and the recorder's peak memory.

Each run starts ``bag_recorder_node`` (``python -m ride_bag.recorder_node``, recording
/vehicle/seat/imu and /vehicle/axles) and ``ride_bag.paced_producer`` (sensor_msgs/Imu and
sensor_msgs/JointState per ride sample, pre-serialised bytes, ``contract.STREAM_QOS``, as fast
as it can while staying at most ``--lead-s`` of ride time and ``--lead-samples`` samples ahead
of ``/bag_recorder/progress``) as two processes:

* ``recorder first``: the recorder runs, the producer waits for its subscriptions and publishes
  ``--samples`` samples: every message must be recorded;
* ``recorder after``: the producer runs unpaced and flat out (no report yet), the recorder is
  started ~1 s later, and the producer publishes ``--samples`` more samples from the recorder's
  first report on: every message from the first recorded one of each topic on must be there.

Published and recorded counts per topic are compared message by message (the sample index
each message carries, read back from the closed bag). Throughput = messages recorded per second
of the paced phase (from the first report to the end of publishing); peak memory = the
recorder's VmHWM before it is stopped. Medians over ``--repeats`` runs.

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

TOPICS = ('/vehicle/seat/imu', '/vehicle/axles')


def _env():
    from ridecomfort_ros.transport import configure_transport
    env = dict(os.environ)
    env.pop('ROS_LOCALHOST_ONLY', None)
    env.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))
    configure_transport(env)
    return env


def _peak_rss_mb(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        for line in f:
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1024
    return float('nan')


def run_once(mode: str, samples: int, lead_s: float, lead_samples: int, tmp: Path, env) -> dict:
    from ride_bag import BagReader
    out = tmp / f'{mode}_{time.monotonic_ns()}'
    recorder_cmd = [sys.executable, '-m', 'ride_bag.recorder_node', '--ros-args',
                    '-p', f'output:={out}', '-p', 'discovery_period:=0.1',
                    '-p', f'topics:=[{",".join(TOPICS)}]']
    producer_cmd = [sys.executable, '-m', 'ride_bag.paced_producer', '--lead-s', str(lead_s),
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
        else:
            prod = start(producer_cmd)
            assert 'publishing' in prod.stdout.readline()
            time.sleep(1.0)             # the producer runs unpaced, flat out, meanwhile
            rec = start(recorder_cmd)
        log, _ = prod.communicate(timeout=900)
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
           'lead_waits': result['lead_waits']}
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
    shutil.rmtree(out, ignore_errors=True)
    return row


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
            print(f'    lost {sum(r["lost"] for r in rows)}; throughput median '
                  f'{statistics.median(r["throughput"] for r in rows):,.0f} msg/s; recorder peak '
                  f'RSS median {statistics.median(r["peak_mb"] for r in rows):.0f} MB; '
                  f'lead waits median {statistics.median(r["lead_waits"] for r in rows):.0f}'
                  + ('' if mode == 'recorder first' else
                     '; producer samples before the first report median '
                     f'{statistics.median(r["joined_at"] for r in rows):,.0f}'))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f'messages lost in all runs: {total_lost} ({"zero loss" if not total_lost else "LOSS"})')


if __name__ == '__main__':
    main()
