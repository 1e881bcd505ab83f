"""Road-free identification over many seeded trials: accuracy and the coverage of the 95 %
intervals (the study docs/validate.md quotes; the test suite runs a few of these trials).

Each trial: the default vehicle with its four suspension values off by up to +-20 % (from the
seed), three drives of 30 s over synthetic roads of classes B, C and D at 20, 30 and 40 km/h
(never given to the identification), every channel through the same anti-alias filter, sensor
noise on every channel (body and seat IMUs 0.05 m/s^2, hub IMUs 0.2 m/s^2, travel 0.1 mm RMS)
and, where the scenario says so, gain errors (+-1 % on every accelerometer, +-0.2 % on the travel
sensors). Prints per scenario and parameter the RMS and largest error, the mean interval
half-width and the share of trials whose interval covers the truth.

    python benchmarks/roadfree_coverage.py [--seeds 20] [--scenario imu-200-gains ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'src' / 'ridecomfort' / 'test'))

#: name -> (wheel sensors, sample rate Hz, gain errors)
SCENARIOS = {
    'imu-200': ('imu', 200.0, False),
    'imu-200-gains': ('imu', 200.0, True),
    'imu-500-gains': ('imu', 500.0, True),
    'travel-200': ('travel', 200.0, False),
    'travel-200-gains': ('travel', 200.0, True),
}


def run(scenario: str, seeds: int, first: int = 100) -> dict:
    from test_roadfree import DRIVES, gain_errors, perturbed

    from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle
    from ride_analysis.drive_bags import as_wheel_drive, simulated_drive
    from ride_analysis.roadfree import identify_road_free

    sensors, fs, with_gains = SCENARIOS[scenario]
    errors, halves, hits, times = [], [], [], []
    for seed in range(first, first + seeds):
        truth = perturbed(seed)
        gains = gain_errors(seed) if with_gains else {}
        drives = [
            as_wheel_drive(simulated_drive(truth, road, kmh, fs, 30.0, seed=10 * seed + i,
                                           gains=gains), sensors)
            for i, (road, kmh) in enumerate(DRIVES)
        ]
        t0 = time.perf_counter()
        r = identify_road_free(default_vehicle(), drives)
        times.append((time.perf_counter() - t0) / len(drives))
        true = np.array([getattr(truth, n) for n in SUSPENSION_NAMES])
        found = np.array([r.identified[n] for n in SUSPENSION_NAMES])
        lo, hi = np.array([r.interval_95[n] for n in SUSPENSION_NAMES]).T
        errors.append(found / true - 1)
        halves.append((hi - lo) / 2 / found)
        hits.append((lo <= true) & (true <= hi))
    e, h, c = np.array(errors), np.array(halves), np.array(hits)
    return {'scenario': scenario, 'trials': seeds, 'rms': np.sqrt(np.mean(e**2, axis=0)),
            'max': np.max(np.abs(e), axis=0), 'half_width': np.mean(h, axis=0),
            'coverage': np.mean(c, axis=0), 's_per_drive': float(np.median(times))}


def main() -> int:
    from halfcar_model.vehicle import SUSPENSION_NAMES

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--seeds', type=int, default=20)
    p.add_argument('--scenario', nargs='*', default=list(SCENARIOS), choices=list(SCENARIOS))
    args = p.parse_args()
    short = ['k_f', 'k_r', 'c_f', 'c_r']
    assert len(short) == len(SUSPENSION_NAMES)
    for name in args.scenario:
        r = run(name, args.seeds)
        print(f'{name}: {r["trials"]} trials, fit {r["s_per_drive"]:.2f} s per drive (median)')
        for i, s in enumerate(short):
            print(f'  {s}: error RMS {100 * r["rms"][i]:.2f} %, max {100 * r["max"][i]:.2f} %, '
                  f'interval +-{100 * r["half_width"][i]:.2f} %, coverage '
                  f'{100 * r["coverage"][i]:.0f} %', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
