"""The ROS graph end to end: real-time factor with zero loss, start-up, the levers side by side.

The issue's case: ``ridecomfort graph --road iso:C --length-m 2000 --speed-kmh 30 --record``
(240 s of ride, 47 965 seat samples at 200 Hz). Per configuration, run round-robin so the
machine's load hits all alike:

- ``processes + recorder``: the contract case (every node its own process, the bag recorded);
- ``processes``: without the recorder;
- ``single process``: road, vehicle and comfort nodes in one process on one executor
  (``--single-process``);

the real-time factor (``drives.<label>.drive.real_time_factor``: ride seconds over the wall
seconds from the road's first published sample to the comfort node's last evaluated one, taken
from the messages' source stamps), the start-up before that (``startup_s``: processes,
discovery, the handshake), and the loss: seat samples short of the road's in the comfort node
and in the bag (both must be 0). The recorder's cost: the real-time factor with ``--record``
over the one without, per round (targets: >= 40x real time recorded, >= 0.8 of the drive
without the recorder). Real time: the seat IMU rate heard over 20 s at rate 1.

    .venv/bin/python benchmarks/bench_graph.py [--repeats 3] [--length-m 2000]
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import resource
import statistics
import subprocess
import sys
import tempfile

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

from comfort_eval.bag_analysis import analyze_bag  # noqa: E402
from halfcar_model.vehicle import load_vehicle  # noqa: E402
from ridecomfort.graph.session import ride_samples  # noqa: E402
from ridecomfort_ros.testing import configure_test_environment  # noqa: E402

TARGET = 100.0
#: the recorder's targets (issue 26): the recorded drive at >= 40x real time, and >= 0.8 of the
#: real-time factor of the same drive without the recorder
RECORD_TARGET, RECORD_RATIO = 40.0, 0.8
CONFIGS = {
    'processes + recorder': ['--record'],
    'processes': [],
    'single process': ['--single-process'],
    'single process + recorder': ['--single-process', '--record'],
}


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_graph(extra, length_m: float, out: Path) -> tuple[dict, float]:
    """The drive's JSON and the CPU time the whole graph used (the command and every node
    process it waited for), s: on a loaded machine the recorder's CPU, not its pacing, is what
    the recorded drive pays."""
    cmd = [sys.executable, '-m', 'ridecomfort.cli', 'graph', '--road', 'iso:C', '--length-m', str(length_m),
           '--speed-kmh', '30', '--out', str(out), '--json', *extra]
    cpu0 = children_cpu()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=1800)
    cpu = children_cpu() - cpu0
    if proc.returncode:
        raise SystemExit(f'graph failed: {proc.stderr.strip()[-400:]}')
    return json.loads(proc.stdout)['drives']['drive'], cpu


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--length-m', type=float, default=2000.0)
    parser.add_argument('--only', help='comma-separated configurations (default: all): '
                        + ', '.join(CONFIGS))
    args = parser.parse_args()
    configure_test_environment()
    expected = ride_samples(args.length_m, 30 / 3.6, 200.0, load_vehicle().wheelbase)
    configs = {name: extra for name, extra in CONFIGS.items()
               if not args.only or name in {n.strip() for n in args.only.split(',')}}
    with tempfile.TemporaryDirectory() as tmp:
        runs = {name: [] for name in configs}
        for i in range(args.repeats):
            for name, extra in (configs.items() if i % 2 == 0 else reversed(configs.items())):
                out = Path(tmp) / f'{i}-{name.replace(" ", "_").replace("+", "rec")}'
                d, cpu = run_graph(extra, args.length_m, out)
                lost_bag = None
                if d['drive']['bag']:
                    counts = {t['name']: t['count'] for t in analyze_bag(d['drive']['bag']).topics}
                    lost_bag = expected - counts.get('/vehicle/seat/imu', 0)
                runs[name].append((d['drive']['real_time_factor'], d['drive']['startup_s'], expected - d['samples'],
                                   lost_bag, cpu))
    print(f'graph, {args.length_m:g} m of ISO class C at 30 km/h, 200 Hz ({expected} seat samples), '
          f'{args.repeats} runs each; target {TARGET:g}x real time')
    for name, rows in runs.items():
        # a drive whose end the runner could not time (it discovered the comfort node after the
        # drive's last report: ridecomfort.graph.session.drive_end) has no real-time factor
        timed = [r for r in rows if r[0] is not None]
        rtf = statistics.median(r[0] for r in timed) if timed else math.nan
        startup = statistics.median(r[1] for r in timed) if timed else math.nan
        cpu = statistics.median(r[4] for r in rows)
        lost = [r[2] for r in rows]
        bag = [r[3] for r in rows if r[3] is not None]
        print(f'  {name:<26} median {rtf:6.1f}x real time ({rtf / TARGET:.2f} of the target; runs '
              f'{", ".join(f"{r[0]:.1f}" if r[0] is not None else "not timed" for r in rows)}), '
              f'start-up {startup:5.1f} s, CPU {cpu:6.1f} s, lost in comfort {lost}'
              + (f', lost in the bag {bag}' if bag else ''))
    for recorded, plain in (('processes + recorder', 'processes'),
                            ('single process + recorder', 'single process')):
        if recorded not in runs or plain not in runs:
            continue
        ratios = [a[0] / b[0] for a, b in zip(runs[recorded], runs[plain]) if a[0] and b[0]]
        if not ratios:
            continue
        print(f'  {recorded} / {plain}: real-time factor ratio median '
              f'{statistics.median(ratios):.2f} (rounds {", ".join(f"{r:.2f}" for r in ratios)}; '
              f'target >= {RECORD_RATIO:g}, and >= {RECORD_TARGET:g}x real time recorded)')
    if not args.only:
        print(realtime())


def realtime(seconds: float = 20.0) -> str:
    """The seat IMU rate of a real-time drive, heard by a subscriber (source stamps)."""
    script = f'''
import time, rclpy
from rclpy.node import Node
from sensor_msgs.msg import Imu
rclpy.init()
n = Node('bench_rate')
got = []
n.create_subscription(Imu, '/vehicle/seat/imu', lambda m, info: got.append(info['source_timestamp']), 5000)
end = time.monotonic() + {seconds + 30}
while time.monotonic() < end and (len(got) < 2 or (got[-1] - got[0]) * 1e-9 < {seconds}):
    rclpy.spin_once(n, timeout_sec=0.1)
print(len(got), (got[-1] - got[0]) * 1e-9 if len(got) > 1 else 0)
'''
    with tempfile.TemporaryDirectory() as tmp:
        graph = subprocess.Popen([sys.executable, '-m', 'ridecomfort.cli', 'graph', '--road', 'iso:C', '--length-m',
                                  '0', '--mode', 'realtime', '--out', tmp], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
        try:
            out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                                 timeout=seconds + 120).stdout.split()
        finally:
            graph.send_signal(2)
            graph.wait(60)
    n, span = int(out[0]), float(out[1])
    rate = (n - 1) / span if span else float('nan')
    return f'  real-time mode: {rate:.1f} Hz heard for 200 Hz ({100 * (rate / 200 - 1):+.2f} %) over {span:.0f} s'


if __name__ == '__main__':
    main()
