"""Soak: the graph with the recorder for 30 minutes of ride in fast mode, bounded, on loopback.

One drive of ``--ride-min`` minutes (default 30: 15 km of ISO class C at 30 km/h, 360 000 seat
samples at 200 Hz) through the graph as processes (road, vehicle, comfort, optimiser, bag
recorder). Reports, per stream topic, the messages the road and vehicle published (known from
the road's length: one per sample, one road block per 50), recorded in the bag and evaluated by
the comfort node; per node its peak resident memory (VmHWM) and its resident memory sampled
every few seconds, with the growth over the second half of the drive (a leak grows linearly;
a bounded queue does not). Bounded: the drive must end within ``--timeout-s``.

    .venv/bin/python benchmarks/soak.py [--ride-min 30] [--timeout-s 3600]
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import tempfile
import threading
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

from comfort_eval.bag_analysis import analyze_bag  # noqa: E402
from halfcar_model.vehicle import load_vehicle  # noqa: E402
from ridecomfort.graph.drives import Drives, RoadSpec  # noqa: E402
from ridecomfort.graph.session import ride_samples, road_samples  # noqa: E402
from ridecomfort_ros.testing import configure_test_environment  # noqa: E402


def memory_kib(pid: int, field: str) -> int | None:
    try:
        for line in Path(f'/proc/{pid}/status').read_text().splitlines():
            if line.startswith(field + ':'):
                return int(line.split()[1])
    except OSError:
        return None
    return None


class MemorySampler(threading.Thread):
    """Resident memory of the graph's processes every ``period`` s (label -> [(t, KiB)])."""

    def __init__(self, graph, period: float = 2.0):
        super().__init__(daemon=True)
        self.graph, self.period = graph, period
        self.samples: dict[str, list[tuple[float, int]]] = {}
        self.peak: dict[str, int] = {}
        self.stop = threading.Event()

    def run(self):
        t0 = time.monotonic()
        while not self.stop.wait(self.period):
            for label, node in list(self.graph.nodes.items()):
                rss = memory_kib(node.process.pid, 'VmRSS')
                hwm = memory_kib(node.process.pid, 'VmHWM')
                if rss is not None:
                    self.samples.setdefault(label, []).append((time.monotonic() - t0, rss))
                if hwm is not None:
                    self.peak[label] = max(self.peak.get(label, 0), hwm)


def growth_mib_per_min(points: list[tuple[float, int]]) -> float:
    """Least-squares slope of the resident memory over the second half of the samples."""
    half = points[len(points) // 2:]
    if len(half) < 3:
        return math.nan
    t = [p[0] for p in half]
    m = [p[1] / 1024 for p in half]
    tm, mm = sum(t) / len(t), sum(m) / len(m)
    den = sum((x - tm) ** 2 for x in t)
    return 60 * sum((x - tm) * (y - mm) for x, y in zip(t, m)) / den if den else math.nan


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--ride-min', type=float, default=30.0)
    parser.add_argument('--timeout-s', type=float, default=3600.0)
    args = parser.parse_args()
    configure_test_environment()
    speed_kmh, fs = 30.0, 200.0
    length = args.ride_min * 60 * speed_kmh / 3.6
    road = RoadSpec(source='iso', road_class='C', seed=7, speed_kmh=speed_kmh, sample_rate_hz=fs, length_m=length)
    vehicle = load_vehicle()
    seat = ride_samples(length, speed_kmh / 3.6, fs, vehicle.wheelbase)
    road_n = road_samples(length, speed_kmh / 3.6, fs)
    with tempfile.TemporaryDirectory() as tmp:
        with Drives(Path(tmp), record=True, log=print) as drives:
            sampler = MemorySampler(drives.graph)
            sampler.start()
            summary = drives.drive('soak', road, vehicle, timeout=args.timeout_s)
            sampler.stop.set()
            sampler.join()
        counts = {t['name']: t['count'] for t in analyze_bag(summary['drive']['bag']).topics}
    published = {'/road/profile': math.ceil(road_n / 50), '/vehicle/seat/imu': seat, '/vehicle/axles': seat,
                 '/vehicle/body/front/imu': seat, '/vehicle/body/rear/imu': seat}
    print(f'soak: {args.ride_min:g} min of ride ({seat} seat samples) in {summary["drive"]["wall_s"]:.0f} s '
          f'({summary["drive"]["real_time_factor"]:.1f}x real time)')
    print(f'  {"topic":<26}{"published":>11}{"recorded":>11}{"evaluated":>11}')
    for topic, n in published.items():
        evaluated = summary['samples'] if topic == '/vehicle/seat/imu' else \
            summary['rdl']['front']['samples'] if topic == '/vehicle/axles' else ''
        print(f'  {topic:<26}{n:>11}{counts.get(topic, 0):>11}{evaluated:>11}')
    print(f'  {"node":<26}{"peak MiB":>11}{"growth MiB/min (2nd half)":>28}')
    for label, points in sampler.samples.items():
        print(f'  {label:<26}{sampler.peak.get(label, 0) / 1024:>11.0f}{growth_mib_per_min(points):>28.2f}')


if __name__ == '__main__':
    main()
