"""Vectorised evaluation of candidate suspension designs in the frequency domain.

One call evaluates any number of designs (arrays of k_f, c_f, k_r, c_r that broadcast, e.g.
front pairs (Nf, 1) against rear pairs (1, Nr) for a grid) on all frequency lines at once,
through the model's frequency response (:func:`halfcar_model.frequency.response_psd`) and the
comfort package's exact W_k weighting (:func:`comfort_eval.metrics.aw_from_psd`).

For a vehicle with scalar parameters (the optimiser's case) the half car and the quarter car
take the fused path (:mod:`._fused_metrics`): the same response, weighting and integration in
one compiled pass per design, an order of magnitude faster than the broadcast formulas and equal
to them to rounding error (``src/suspension_optimizer/test/test_fast_metrics.py``).
"""

from __future__ import annotations

import dataclasses
import functools
import warnings

import numpy as np

from comfort_eval.metrics import aw_from_psd, aw_psd_weights
from halfcar_model.frequency import (
    frequency_grid,
    integrate_psd,
    integration_weights,
    response_psd,
)
from halfcar_model.quarter_car import QuarterCar
from halfcar_model.vehicle import PARAMETER_NAMES
from ride_common.constants import AXLES

from .problem import Problem

#: Outputs the objective and constraints need.
OUTPUTS = ('seat_accel', 'front_deflection', 'rear_deflection', 'front_rdl', 'rear_rdl')
#: Complex elements processed per chunk (candidates x lines): keeps temporaries in cache.
CHUNK_ELEMENTS = 1 << 17

METRIC_NAMES = ('seat_aw', 'front_rdl_rms', 'rear_rdl_rms', 'front_deflection_rms', 'rear_deflection_rms')


def axle_properties(k, c, m):
    """Axle natural frequency (Hz) and damping ratio of stiffness k, damping c, sprung mass m."""
    k, c = np.asarray(k, dtype=float), np.asarray(c, dtype=float)
    return np.sqrt(k / m) / (2 * np.pi), c / (2 * np.sqrt(k * m))


def design_from_axle_properties(f_hz, zeta, m):
    """Inverse of :func:`axle_properties`: (k, c) for natural frequency f and damping ratio zeta."""
    k = m * (2 * np.pi * np.asarray(f_hz, dtype=float)) ** 2
    return k, 2 * np.asarray(zeta, dtype=float) * np.sqrt(k * m)


def _chunks(shape, lines):
    """Slices of the leading axis so that each chunk holds about CHUNK_ELEMENTS elements."""
    if not shape:
        yield ()
        return
    per_row = max(1, int(np.prod(shape[1:], dtype=np.int64)) * lines)
    rows = max(1, CHUNK_ELEMENTS // per_row)
    for lo in range(0, shape[0], rows):
        yield slice(lo, min(shape[0], lo + rows))


def _take(x, rows, shape):
    x = np.asarray(x, dtype=float)
    x = x.reshape((1,) * (len(shape) - x.ndim) + x.shape)
    return x[rows] if x.shape[0] > 1 else x


@functools.cache
def _fused_path():
    """Return the compiled fused path, loaded on first use, or None where it cannot load.

    The compiled fused path (:mod:`._fused_metrics`), loaded on first use (built ahead of
    time by the set-up; else numba, which takes a second to import); None, with a warning,
    where it cannot load, e.g. an install with no writable directory for numba's cache: the
    broadcast route then gives the same numbers, slower.
    """
    try:
        from . import _fused_metrics
        _fused_metrics.kernels()
    except (ImportError, RuntimeError) as error:
        warnings.warn(f'compiled design evaluation unavailable ({error}); '
                      'using numpy broadcasting', RuntimeWarning, stacklevel=3)
        return None
    return _fused_metrics


def half_car_metrics(problem: Problem, kf, cf, kr, cr) -> dict[str, np.ndarray]:
    """Return every design's seat a_w, RMS relative dynamic loads and RMS deflections.

    Seat a_w (m/s^2, W_k over 0.5-80 Hz), RMS relative dynamic load and RMS deflection (m)
    per axle for every design; arrays of the designs' broadcast shape.
    """
    v = problem.vehicle
    fused = _fused_path()
    if fused is None or any(np.ndim(getattr(v, name)) for name in PARAMETER_NAMES):
        return half_car_metrics_broadcast(problem, kf, cf, kr, cr)
    f = frequency_grid(problem.band_hz, problem.lines)
    Gq = problem.road.temporal(f, problem.speed)
    seat = aw_psd_weights(f, method=problem.weighting) * Gq
    line = integration_weights(f) * Gq
    weights = np.stack([seat if name == 'seat_accel' else line for name in fused.OUTPUTS])
    ms = fused.mean_squares(v, f, problem.speed, weights, kf, cf, kr, cr)
    ms = dict(zip(fused.OUTPUTS, np.moveaxis(ms, -1, 0)))
    ms['seat_aw'] = ms['seat_accel']
    return {name: np.sqrt(ms[name.removesuffix('_rms')]) for name in METRIC_NAMES}


def half_car_metrics_broadcast(problem: Problem, kf, cf, kr, cr) -> dict[str, np.ndarray]:
    """Return :func:`half_car_metrics` by numpy broadcasting.

    :func:`half_car_metrics` by numpy broadcasting of :func:`response_psd` over designs and
    lines, chunk by chunk: the route for vehicles with array-valued parameters.
    """
    shape = np.broadcast_shapes(*(np.shape(x) for x in (kf, cf, kr, cr)))
    f = frequency_grid(problem.band_hz, problem.lines)
    out = {name: np.empty(shape) for name in METRIC_NAMES}
    for rows in _chunks(shape, f.size):
        part = [(_take(x, rows, shape) if shape else np.asarray(x, dtype=float))[..., None]
                for x in (kf, cf, kr, cr)]
        v = problem.vehicle.replace(front_suspension_stiffness=part[0], front_suspension_damping=part[1],
                                    rear_suspension_stiffness=part[2], rear_suspension_damping=part[3])
        psd = response_psd(v, problem.speed, problem.road, f, OUTPUTS)
        sub = out['seat_aw'][rows].shape
        out['seat_aw'][rows] = aw_from_psd(f, psd['seat_accel'], method=problem.weighting).reshape(sub)
        for side in AXLES:
            out[f'{side}_rdl_rms'][rows] = np.sqrt(integrate_psd(f, psd[f'{side}_rdl'])).reshape(sub)
            out[f'{side}_deflection_rms'][rows] = np.sqrt(integrate_psd(f, psd[f'{side}_deflection'])).reshape(sub)
    return out


def quarter_car_metrics(problem: Problem, axle: str, k, c) -> dict[str, np.ndarray]:
    """Return the same metrics for one axle's quarter car: sprung-mass a_w, RMS RDL and deflection."""
    f = frequency_grid(problem.band_hz, problem.lines)
    base = QuarterCar.of_axle(problem.vehicle, axle)
    Gq = problem.road.temporal(f, problem.speed)
    fused = _fused_path()
    if fused is not None and not any(np.ndim(x) for x in dataclasses.astuple(base)):
        body = aw_psd_weights(f, method=problem.weighting) * Gq
        line = integration_weights(f) * Gq
        weights = [body if name == 'body_accel' else line for name in fused.QUARTER_OUTPUTS]
        ms = fused.quarter_mean_squares(base, f, weights, k, c)
        ms = dict(zip(fused.QUARTER_OUTPUTS, np.moveaxis(ms, -1, 0)))
        return {'seat_aw': np.sqrt(ms['body_accel']), 'rdl_rms': np.sqrt(ms['rdl']),
                'deflection_rms': np.sqrt(ms['deflection'])}
    qc = dataclasses.replace(base, stiffness=np.asarray(k, dtype=float)[..., None],
                             damping=np.asarray(c, dtype=float)[..., None])
    H = qc.frequency_response(f)
    power = {name: (h.real ** 2 + h.imag ** 2) * Gq for name, h in H.items()}
    return {
        'seat_aw': aw_from_psd(f, power['body_accel'], method=problem.weighting),
        'rdl_rms': np.sqrt(integrate_psd(f, power['rdl'])),
        'deflection_rms': np.sqrt(integrate_psd(f, power['deflection'])),
    }


@dataclasses.dataclass(frozen=True)
class Assessment:
    """Objective and constraint margins of designs (margins >= 0 mean satisfied)."""

    objective: np.ndarray
    margins: dict[str, np.ndarray]          # normalised, >= 0 satisfied

    @property
    def feasible(self) -> np.ndarray:
        """Whether each design meets every constraint (margins >= 0, to rounding)."""
        return np.logical_and.reduce([m >= -1e-9 for m in self.margins.values()])

    @property
    def violation(self) -> np.ndarray | float:
        """Sum of normalised constraint violations (0 when feasible; 0 without constraints)."""
        return sum(np.maximum(0.0, -m) for m in self.margins.values())


def assess_half_car(problem: Problem, metrics: dict, reference: dict, kf, cf, kr, cr) -> Assessment:
    """F = alpha aw/aw_0 + (1 - alpha)/2 (RDL_f/RDL_f0 + RDL_r/RDL_r0) and the constraints."""
    a = problem.alpha
    F = (a * metrics['seat_aw'] / reference['seat_aw']
         + (1 - a) / 2 * (metrics['front_rdl_rms'] / reference['front_rdl_rms']
                          + metrics['rear_rdl_rms'] / reference['rear_rdl_rms']))
    margins = {}
    for side, k, c in (('front', kf, cf), ('rear', kr, cr)):
        m = getattr(problem.vehicle, f'{side}_sprung_mass')
        margins.update(_margins(problem, side, k, c, m, metrics[f'{side}_deflection_rms'],
                                metrics[f'{side}_rdl_rms']))
    shape = np.shape(F)
    return Assessment(F, {name: np.broadcast_to(x, shape) for name, x in margins.items()})


def _margins(problem: Problem, side, k, c, m, deflection_rms, rdl_rms) -> dict:
    cons = problem.constraints
    f, zeta = axle_properties(k, c, m)
    (f_lo, f_hi), (z_lo, z_hi) = cons.natural_frequency_hz, cons.damping_ratio
    return {
        f'{side}_natural_frequency_min': f / f_lo - 1,
        f'{side}_natural_frequency_max': 1 - f / f_hi,
        f'{side}_damping_ratio_min': zeta / z_lo - 1 if z_lo > 0 else zeta * 0 + 1.0,
        f'{side}_damping_ratio_max': 1 - zeta / z_hi,
        f'{side}_deflection_3sigma': 1 - 3 * deflection_rms / cons.allowable_travel_m,
        f'{side}_rdl_3sigma': 1 - 3 * rdl_rms / cons.max_rdl_3sigma,
    }


def assess_quarter_car(problem: Problem, axle: str, metrics: dict, reference: dict, k, c) -> Assessment:
    """Return the quarter-car route's objective for one axle, same form: alpha aw/aw_0 + (1 - alpha) RDL/RDL_0."""
    a = problem.alpha
    F = a * metrics['seat_aw'] / reference['seat_aw'] + (1 - a) * metrics['rdl_rms'] / reference['rdl_rms']
    m = getattr(problem.vehicle, f'{axle}_sprung_mass')
    margins = _margins(problem, axle, k, c, m, metrics['deflection_rms'], metrics['rdl_rms'])
    shape = np.shape(F)
    return Assessment(F, {name: np.broadcast_to(x, shape) for name, x in margins.items()})
