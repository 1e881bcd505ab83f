"""Seat a_w against speed for several designs: the paper's Table 3 and Figure 15.

Three evaluations per design and speed:
- ``iso_frequency_domain``: the frequency-domain a_w on the problem's ISO 8608 road;
- ``measured_time_domain``: a time-domain ride over the shipped measured road (processed per
  ISO 8608: de-averaged, detrended), the seat acceleration weighted with the digital W_k;
- ``iso_time_domain``: the same time-domain ride over a synthetic road of the ISO spectrum
  (seeded), so the measured/synthetic difference is seen with one method.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from comfort_eval.evaluator import evaluate
from halfcar_model.ride import drive
from ride_common.units import from_kmh
from road_profile.measured import load_measured_road
from road_profile.roads import Road
from road_profile.synthesis import generate

from .evaluation import half_car_metrics
from .problem import SWEEP_SPEEDS_KMH as SPEEDS_KMH
from .problem import Problem

#: Time-domain sample rate, Hz: the digital W_k is within 0.01 % of the standard there.
TD_RATE = 500.0
SYNTHETIC_SEED = 8608
#: Spacing of the synthetic road, m: fine enough to carry the ISO spectrum to 35 Hz at 5 km/h
#: (the measured road's 0.25 m spacing carries only wavelengths > 0.5 m: 2.8 Hz at 5 km/h).
SYNTHETIC_DX = 0.02


def _ride_aw(vehicle, road: Road, speed, fs) -> float:
    """Seat a_w of a time-domain ride over the whole ``road`` at ``speed`` (m/s)."""
    return evaluate(drive(vehicle, road, speed, fs).ride.outputs['seat_accel'], fs).aw


def speed_sweep(problem: Problem, designs: dict[str, dict], speeds=SPEEDS_KMH, road_file=None,
                fs: float = TD_RATE) -> dict:
    """``designs``: name -> suspension parameters (as in the optimiser's result)."""
    names = list(designs)
    params = {key: np.array([designs[n][key] for n in names]) for key in designs[names[0]]}
    road = load_measured_road(road_file)
    length = float(road.distance[-1] - road.distance[0])
    synthetic = generate(problem.road, length, SYNTHETIC_DX, method='spectral', seed=SYNTHETIC_SEED)
    measured_road = Road(road.distance, road.elevation, {'source': road.source})
    synthetic_road = Road(synthetic.distance, synthetic.elevation, {'source': 'synthetic'})
    fd: dict[str, list] = {n: [] for n in names}
    td_measured: dict[str, list] = {n: [] for n in names}
    td_iso: dict[str, list] = {n: [] for n in names}
    for kmh in speeds:
        at_speed = dataclasses.replace(problem, speed_kmh=float(kmh))
        m = half_car_metrics(at_speed, params['front_suspension_stiffness'], params['front_suspension_damping'],
                             params['rear_suspension_stiffness'], params['rear_suspension_damping'])
        for i, name in enumerate(names):
            fd[name].append(float(m['seat_aw'][i]))
            vehicle = problem.vehicle.replace(**designs[name])
            td_measured[name].append(_ride_aw(vehicle, measured_road, from_kmh(kmh), fs))
            td_iso[name].append(_ride_aw(vehicle, synthetic_road, from_kmh(kmh), fs))
    return {
        'speeds_kmh': list(map(float, speeds)),
        'designs': names,
        'iso_frequency_domain': {'road': problem.describe_road(), 'seat_aw': fd},
        'measured_time_domain': {'road': {'file': road.source, 'length_m': length, 'spacing_m': road.dx},
                                 'fs_hz': fs, 'seat_aw': td_measured},
        'iso_time_domain': {'road': {**problem.describe_road(), 'seed': SYNTHETIC_SEED, 'method': 'spectral',
                                     'length_m': length, 'spacing_m': SYNTHETIC_DX}, 'fs_hz': fs, 'seat_aw': td_iso},
    }
