"""What the road-free fit reports: its fit statistic, the sensor gains it fitted and each drive.

Beside :mod:`ride_analysis.roadfree` (the fit), which builds its result from these.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .least_squares import Z_95
from .model_response import aw_wk

if TYPE_CHECKING:
    from .roadfree import _Problem

#: Above this fit statistic (1 expected) the result warns that the model does not explain the drives.
FIT_STATISTIC_WARN = 2.0


def fit_statistic(r, unknowns: int, warnings: list) -> float:
    """Return the weighted residual sum of squares per degree of freedom.

    A warning above :data:`FIT_STATISTIC_WARN`.
    """
    statistic = float(r @ r) / max(r.size - unknowns, 1)
    if statistic > FIT_STATISTIC_WARN:
        warnings.append(
            f'the fit statistic is {statistic:.3g} (1 when the model explains the drives to '
            'within the sensor noise): what the linear model leaves out (a nonlinear suspension, '
            'a tyre off the road, wrong masses or sensor positions, body modes of the frame) '
            'biases the estimate beyond its interval'
        )
    return statistic


def sensor_gains(problem: _Problem, x, statistical, warnings: list) -> tuple[dict, dict]:
    """Return the fitted sensor gains with their 95 % intervals, and the gains alone.

    A warning for each sensor more than 5 % off the body IMUs.
    """
    p = problem.p
    sensor_gain, gains = {}, {}
    for k, name in enumerate(problem.gain_names):
        g, sd = math.exp(x[p + k]), math.sqrt(max(statistical[p + k, p + k], 0.0))
        gains[name] = g
        sensor_gain[name] = {
            'value': g,
            'interval_95': [g * math.exp(-Z_95 * sd), g * math.exp(Z_95 * sd)],
        }
        if abs(g - 1.0) > 0.05:
            what = 'seat IMU' if name == 'seat' else f'{name.split("_")[0]} hub accelerometer'
            warnings.append(
                f'the {what} reads {100 * (g - 1):+.1f} % against the body IMUs: check its '
                'calibration and mounting'
            )
    return sensor_gain, gains


def drive_reports(fits, r, vehicle, v_id, gains) -> tuple[dict, list[dict]]:
    """Return the relative residual per channel over all drives, and the per-drive reports.

    Per drive its lines, bands, fit statistic, residual and the seat a_w of test, identified
    (``v_id``) and initial vehicle.
    """
    channels = tuple(dict.fromkeys(c for fit in fits for c in fit.channels))
    num = dict.fromkeys(channels, 0.0)
    den = dict.fromkeys(channels, 0.0)
    per_drive = []
    offset = 0
    for fit in fits:
        E = fit.errors(v_id, gains)[0]
        residual = {}
        for i, c in enumerate(fit.channels):
            e, m = float(np.sum(np.abs(E[i]) ** 2)), float(np.sum(np.abs(fit.Y[i]) ** 2))
            num[c] += e
            den[c] += m
            residual[c] = math.sqrt(e / m) if m > 0 else math.nan
        size = fit.bands * 2 * len(fit.pairs)
        share = r[offset : offset + size]
        offset += size
        per_drive.append(
            {
                **fit.wd.describe(),
                'fit_lines': int(fit.lines.size),
                'bands': fit.bands,
                'fit_statistic': float(share @ share) / max(size, 1),
                'residual': residual,
                'seat_aw': {
                    'test': aw_wk(fit.wd.drive.accel['seat'], fit.fs),
                    'identified': aw_wk(fit.predicted_seat(v_id, gains), fit.fs),
                    'initial': aw_wk(fit.predicted_seat(vehicle, {}), fit.fs),
                },
            }
        )
    return {c: math.sqrt(num[c] / den[c]) if den[c] > 0 else math.nan for c in channels}, per_drive
