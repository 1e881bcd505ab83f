"""Sensitivity maps like the paper's Figures 6-7.

Seat a_w and RMS relative dynamic load over (k_f, k_r) at the optimum's damping, and over (c_f, c_r) at
the optimum's stiffness.
"""

from __future__ import annotations

import numpy as np

from ride_common.constants import AXLES

from .design_space import search_box
from .evaluation import design_from_axle_properties, half_car_metrics
from .problem import Problem

MAP_POINTS = 25


def _map(problem: Problem, kf, cf, kr, cr, x_name, y_name, x, y) -> dict:
    metrics = half_car_metrics(problem, kf, cf, kr, cr)
    cons = problem.constraints
    feasible = np.ones(np.shape(metrics['seat_aw']), dtype=bool)
    for side in AXLES:
        feasible &= 3 * metrics[f'{side}_deflection_rms'] <= cons.allowable_travel_m
        feasible &= 3 * metrics[f'{side}_rdl_rms'] <= cons.max_rdl_3sigma
    # rows follow the front value (x), columns the rear value (y)
    return {
        'x': x_name, 'y': y_name, x_name: x.tolist(), y_name: y.tolist(),
        **{name: value.tolist() for name, value in metrics.items()},
        'response_feasible': feasible.tolist(),
    }


def sensitivity_maps(problem: Problem, kf, cf, kr, cr, points: int = MAP_POINTS) -> dict:
    """Return the sensitivity maps over the constraint-implied ranges.

    Stiffness for 1.5-2.0 Hz (default), damping for damping ratio 0.2-0.4 at the optimum's stiffness.
    Each map holds seat_aw, RMS RDL and RMS deflection per axle on a points x points grid (rows: front,
    columns: rear) and whether the deflection and dynamic-load constraints hold there.
    """
    v = problem.vehicle
    ranges = {}
    for side, k in (('front', kf), ('rear', kr)):
        m = getattr(v, f'{side}_sprung_mass')
        f_range, z_range = search_box(problem, side)
        k_range = design_from_axle_properties(np.array(f_range), 0.0, m)[0]
        c_range = design_from_axle_properties(np.sqrt(k / m) / (2 * np.pi), np.array(z_range), m)[1]
        ranges[side] = (np.linspace(k_range[0], k_range[1], points), np.linspace(c_range[0], c_range[1], points))
    (kf_axis, cf_axis), (kr_axis, cr_axis) = ranges['front'], ranges['rear']
    return {
        'stiffness': _map(problem, kf_axis[:, None], cf, kr_axis[None, :], cr,
                          'front_suspension_stiffness', 'rear_suspension_stiffness', kf_axis, kr_axis),
        'damping': _map(problem, kf, cf_axis[:, None], kr, cr_axis[None, :],
                        'front_suspension_damping', 'rear_suspension_damping', cf_axis, cr_axis),
        'optimum': {'front_suspension_stiffness': float(kf), 'rear_suspension_stiffness': float(kr),
                    'front_suspension_damping': float(cf), 'rear_suspension_damping': float(cr)},
    }
