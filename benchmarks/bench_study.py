"""Design studies and fleet bag analysis on Dask: throughput on 1 and 2 workers, side by side.

- study: 3 vehicles (the shipped one and two payload variants) x 4 roads (iso:B, iso:C, iso:D,
  the shipped measured road) x 8 speeds (5-40 km/h) x 4 designs (reference, quarter car,
  optimum, re-optimised per road) at the optimiser's default grid (12^4): 384 cells in 24 tasks
  (3 design points, 9 re-optimisations, 12 evaluation tasks), ``ridecomfort study`` as a
  library call on a running LocalCluster of 1 and of 2 single-threaded worker processes;
- fleet: 200 synthetic 60 s drives (seat Imu and axle JointState at 200 Hz, 24,000 messages,
  7 MB per bag, written by the 2-worker cluster), ``bag analyze-many`` on the same clusters.

Both clusters stay up for the whole run and the timed runs alternate (1 worker, 2 workers, 1,
2, ...), so a change in the machine's load hits both; medians are quoted (and the ratio of the
best runs). A control first measures what the machine gives two processes at the moment: 8
pure-Python busy-loop tasks on each cluster (on a shared machine whose other core is busy, no
program can scale, and the study's speed-up should be read against that ceiling). The workers
import and load the compiled code once before the first timed run (their start-up is not
timed; it is printed). The speed-up is the 1-worker median over the 2-worker median. The anchor
of the study is the same study run serially in this process (``--scheduler none``).

The last lines are a sizing estimate for a 100-worker cluster on a 10,000-bag fleet and a
larger study, from the measured per-task times and the scheduler's per-task overhead.

    .venv/bin/python benchmarks/bench_study.py [--repeats 3] [--bags 200] [--bag-seconds 60]
                                               [--quick]
"""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path
import shutil
import statistics
import sys
import tempfile
import time

from ride_analysis.fleet import analyze_many, synthetic_drive_bag
from ride_analysis.study.run import run_study
from ride_analysis.study.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]
#: The scheduler's time per task, s: "about 1 ms" (dask.distributed documentation).
SCHEDULER_S_PER_TASK = 1e-3
EMORV = str(ROOT / 'config' / 'emorv.yaml')
MEASURED = str(ROOT / 'src' / 'road_profile' / 'road_profile' / 'data'
               / 'measured_road_profile_1.txt')
SPEC = {'vehicles': [EMORV, {'base': EMORV, 'vary': {'body_mass': [380.0, 500.0]}}],
        'roads': ['iso:B', 'iso:C', 'iso:D', MEASURED],
        'speeds_kmh': [5, 10, 15, 20, 25, 30, 35, 40],
        'designs': ['reference', 'quarter_car', 'optimum', 'reoptimize']}


def warm_up():
    """On a worker: import the suite and load the compiled evaluation (numba's cache)."""
    from halfcar_model.vehicle import default_vehicle
    from ride_analysis.fleet import analyze_one  # noqa: F401
    from suspension_optimizer.optimize import optimize
    from suspension_optimizer.problem import problem_from_settings
    optimize(problem_from_settings(default_vehicle(), {'grid': 2}))
    return os.getpid()


def spin(_) -> float:
    """A pure-Python busy loop (no memory traffic, no I/O): the machine's parallelism ceiling."""
    t0, x = time.perf_counter(), 0
    for i in range(3_000_000):
        x += i
    return time.perf_counter() - t0


def process_cpu_s(pid: int) -> float:
    """User + system CPU time of a process so far, s (Linux /proc)."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class Clock:
    """Wall time of a run and the CPU time its workers spent (the load-independent view: on a
    shared machine a worker waits for a core, and wall time says little about the program)."""

    def __init__(self, client):
        self.pids = list(client.run(os.getpid).values())

    def run(self, fn, *args, **kwargs):
        cpu0, here0 = sum(process_cpu_s(p) for p in self.pids), time.process_time()
        wall, result = timed(fn, *args, **kwargs)
        self.here = time.process_time() - here0          # this process: client and scheduler
        return wall, sum(process_cpu_s(p) for p in self.pids) - cpu0, result


def start_cluster(n: int):
    from distributed import Client, LocalCluster
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host='127.0.0.1',
                           dashboard_address=None,
                           scheduler_kwargs={'dashboard_address': '127.0.0.1:0'},
                           silence_logs=logging.CRITICAL)
    client = Client(cluster)
    client.run(warm_up)
    return cluster, client, Clock(client), time.perf_counter() - t0


def timed(fn, *args, **kwargs) -> tuple[float, object]:
    """(wall time in s, result) of ``fn(*args, **kwargs)``."""
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    return time.perf_counter() - t0, result


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--repeats', type=int, default=3)
    ap.add_argument('--bags', type=int, default=200)
    ap.add_argument('--bag-seconds', type=float, default=60.0)
    ap.add_argument('--quick', action='store_true', help='1 repeat, 40 bags of 20 s, grid 8')
    args = ap.parse_args()
    import distributed  # noqa: F401  (it sets its loggers up on import)
    logging.getLogger('distributed').setLevel(logging.ERROR)
    spec_dict = dict(SPEC)
    if args.quick:
        args.repeats, args.bags, args.bag_seconds = 1, 40, 20.0
        spec_dict['optimizer'] = {'grid': 8}
    tmp = Path(tempfile.mkdtemp(prefix='bench_study_'))
    clusters = {}
    try:
        spec = parse_spec(spec_dict, ROOT / 'config', 'bench')
        cells = len(spec.vehicles) * len(spec.roads) * len(spec.speeds_kmh) * len(spec.designs)
        for n in (1, 2):
            cluster, client, clock, started = start_cluster(n)
            clusters[n] = (cluster, client, clock)
            print(f'LocalCluster of {n} worker(s) up and warm in {started:.1f} s')
        ceiling = {1: [], 2: []}
        for _ in range(args.repeats):
            for n in (1, 2):
                client = clusters[n][1]
                ceiling[n].append(timed(lambda: client.gather(client.map(spin, range(8),
                                                                         pure=False)))[0])
        machine = statistics.median(ceiling[1]) / statistics.median(ceiling[2])
        print(f'control: 8 busy-loop tasks, runs (s): 1 worker {fmt(ceiling[1])}, 2 workers '
              f'{fmt(ceiling[2])}: the machine gives {machine:.2f}x for 2 processes now')
        warm_up()                                           # as the workers were
        serial, _ = timed(run_study, spec, tmp / 'serial', scheduler='none', figures=False)
        print(f'study serially in this process (anchor): {serial:.2f} s, '
              f'{cells / serial:.1f} cells/s')

        # -- the study, alternating 1 and 2 workers -----------------------------------------
        times, cpus = {1: [], 2: []}, {1: [], 2: []}
        for r in range(args.repeats):
            for n in (1, 2):
                out = tmp / f'study_{n}_{r}'
                address = clusters[n][0].scheduler_address
                elapsed, cpu, summary = clusters[n][2].run(run_study, spec, out, figures=False,
                                                           scheduler=address)
                times[n].append(elapsed)
                cpus[n].append(cpu)
                shutil.rmtree(out)
        tasks = summary.tasks['total']
        med = {n: statistics.median(t) for n, t in times.items()}
        print(f'study: {cells} cells, {tasks} tasks; runs (s): 1 worker {fmt(times[1])}, '
              f'2 workers {fmt(times[2])}')
        for n in (1, 2):
            cpu = statistics.median(cpus[n])
            print(f'  {n} worker(s): median {med[n]:.2f} s, {cells / med[n]:.1f} cells/s, '
                  f'{tasks / med[n]:.2f} tasks/s; workers\' CPU {cpu:.2f} s '
                  f'({cells / cpu:.1f} cells per CPU-s), CPU/wall {cpu / med[n]:.2f}')
        print(f'  this process (client, scheduler, tables) in the last run: '
              f'{clusters[2][2].here:.2f} s of CPU')
        cpu_efficiency = statistics.median(cpus[1]) / statistics.median(cpus[2])
        print(f'  CPU per cell, 2 workers against 1: efficiency {cpu_efficiency:.2f} (1.00: no '
              f'work added by the split; the speed-up on two free cores is about '
              f'{2 * cpu_efficiency:.2f}x less the wait for the last task)')
        study_speedup = med[1] / med[2]
        print(f'  1 -> 2 workers speed-up: {study_speedup:.2f}x (target 1.8x; best runs '
              f'{min(times[1]) / min(times[2]):.2f}x; the control {machine:.2f}x); 1 worker / '
              f'serial {med[1] / serial:.2f}')

        # -- the fleet ---------------------------------------------------------------------------
        fleet = tmp / 'fleet'
        client2 = clusters[2][1]
        t_write, _ = timed(lambda: client2.gather(client2.map(
            lambda i: str(synthetic_drive_bag(fleet / f'drive{i:04d}', args.bag_seconds, 200.0,
                                              i, 0.3 + 0.4 * (i % 7) / 6)), range(args.bags))))
        size = sum(f.stat().st_size for f in fleet.rglob('*.mcap')) / 1e6
        print(f'fleet: {args.bags} synthetic {args.bag_seconds:g} s bags ({size:.0f} MB) written '
              f'in {t_write:.1f} s on 2 workers')
        pattern = str(fleet / '**' / 'metadata.yaml')
        ftimes, fcpus = {1: [], 2: []}, {1: [], 2: []}
        for r in range(args.repeats):
            for n in (1, 2):
                elapsed, cpu, result = clusters[n][2].run(
                    analyze_many, (), pattern, tmp / f'fleet_{n}_{r}',
                    scheduler=clusters[n][0].scheduler_address)
                ftimes[n].append(elapsed)
                fcpus[n].append(cpu)
                assert result['ok'] == args.bags, result['failures'][:3]
        fmed = {n: statistics.median(t) for n, t in ftimes.items()}
        hours = args.bags * args.bag_seconds / 3600
        print(f'fleet analysis: runs (s): 1 worker {fmt(ftimes[1])}, 2 workers '
              f'{fmt(ftimes[2])}')
        for n in (1, 2):
            cpu = statistics.median(fcpus[n])
            print(f'  {n} worker(s): median {fmed[n]:.2f} s, {args.bags / fmed[n]:.1f} bags/s, '
                  f'{hours / fmed[n] * 3600:.0f} drive-hours per hour; workers\' CPU {cpu:.2f} s '
                  f'({1e3 * cpu / args.bags:.0f} ms per bag), CPU/wall {cpu / fmed[n]:.2f}')
        fleet_cpu_efficiency = statistics.median(fcpus[1]) / statistics.median(fcpus[2])
        print(f'  CPU per bag, 2 workers against 1: efficiency {fleet_cpu_efficiency:.2f}')
        print(f'  1 -> 2 workers speed-up: {fmed[1] / fmed[2]:.2f}x (best runs '
              f'{min(ftimes[1]) / min(ftimes[2]):.2f}x; the control {machine:.2f}x)')

        # -- sizing ------------------------------------------------------------------------------
        print(sizing(args, statistics.median(cpus[1]) / tasks,
                     statistics.median(fcpus[1]) / args.bags, size))
    finally:
        for cluster, client, _ in clusters.values():
            client.close()
            cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


def sizing(args, cpu_per_task: float, cpu_per_bag: float, size_mb: float) -> str:
    """The 100-worker estimates from one worker's CPU time per bag and per study task (what a
    worker with a core of its own spends), against the scheduler's per-task cost (about 1 ms,
    dask's documented figure, overlapped with the work) and the file system's bandwidth."""
    n_bags, workers = 10_000, 100
    compute = n_bags * cpu_per_bag / workers
    scheduler = n_bags * SCHEDULER_S_PER_TASK
    data_gb = n_bags * size_mb / args.bags / 1e3
    vehicles, roads = 100, 4
    study_tasks = vehicles + vehicles * (roads - 1) + vehicles * roads
    return '\n'.join([
        f'sizing, fleet: {n_bags:,} bags of {args.bag_seconds:g} s on {workers} workers at '
        f'{cpu_per_bag * 1e3:.0f} ms of CPU per bag: {compute:.0f} s of analysis per worker; the '
        f'scheduler\'s ~1 ms per task is {scheduler:.0f} s in all (overlapped with the work; '
        'the bound when it is the larger: then give a task several bags);',
        f'  the workers read {data_gb:.0f} GB, {data_gb * 1e3 / max(compute, scheduler):.0f} MB/s '
        'from the shared file system at that pace: below that bandwidth the file system sets the '
        f'time (at 500 MB/s: {data_gb * 2:.0f} s); estimate max(analysis, scheduler, data / '
        f'bandwidth) = {max(compute, scheduler):.0f} s on a file system that keeps up',
        f'sizing, study: {cpu_per_task:.2f} s of CPU per task; a study uses at most one worker '
        f'per task: {vehicles} vehicles x {roads} roads x 8 speeds x 4 designs = {study_tasks} '
        f'tasks -> about {study_tasks * cpu_per_task / workers:.0f} s on {workers} workers'])


def fmt(values) -> str:
    return ', '.join(f'{v:.2f}' for v in values)


if __name__ == '__main__':
    sys.exit(main())
