"""Ride safety: relative dynamic tyre load and suspension travel statistics.

RDL is the dynamic tyre load divided by the static load (dimensionless), so the tyre load is
(1 + RDL) times the static load and falls to zero at RDL = -1. The linear model lets a tyre
pull on the road, so RDL <= -1 is a sample where the real wheel would be off the ground
(``lift_off_fraction``); ``abs_ge_1_fraction`` is the often quoted |RDL| >= 1.

Suspension deflection is measured from static equilibrium, m. The usual design rule is
3 sigma <= the allowable (one-sided) travel; sigma is the RMS about the equilibrium (not about
the record's mean, which would hide an offset), so the check is conservative.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np

#: Default allowable suspension travel (one way from static equilibrium), m.
ALLOWABLE_TRAVEL = 0.03


def rdl_from_load(total_load, static_load) -> np.ndarray:
    """Relative dynamic load of a total vertical tyre load (N) over the static load (N).

    RDL = total / static - 1 (0 at rest, -1 with the wheel off the ground).
    """
    static = float(static_load)
    if not (math.isfinite(static) and static > 0):
        raise ValueError(f'the static tyre load must be > 0 N, got {static_load!r}')
    return np.asarray(total_load, dtype=float) / static - 1.0


@dataclasses.dataclass(frozen=True)
class RdlSummary:
    """Relative dynamic load statistics of one axle (see :func:`rdl_statistics`)."""

    rms: float
    max: float
    min: float
    max_abs: float
    lift_off_fraction: float
    abs_ge_1_fraction: float
    lift_off: bool
    samples: int

    def as_dict(self) -> dict:
        """Return the summary as JSON keys."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class DeflectionSummary:
    """Suspension deflection statistics of one axle, m (see :func:`deflection_statistics`)."""

    rms: float
    max_abs: float
    three_sigma: float
    allowable_travel: float
    utilization: float                  # 3 sigma / allowable travel
    within_travel: bool
    max_within_travel: bool
    exceedance_fraction: float
    samples: int

    def as_dict(self) -> dict:
        """Return the JSON keys (``utilisation``, as the published JSON has always spelt it)."""
        d = dataclasses.asdict(self)
        d = {('utilisation' if k == 'utilization' else k): v for k, v in d.items()}
        return d


def _series(values, what: str) -> np.ndarray:
    x = np.asarray(values, dtype=float).reshape(-1)
    if x.size == 0:
        raise ValueError(f'no {what} samples')
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f'{what} sample {bad[0]} is not a finite number ({x[bad[0]]})')
    return x


def _per_axle(fn, values, **kwargs):
    if isinstance(values, Mapping):
        return {axle: fn(v, **kwargs) for axle, v in values.items()}
    return fn(values, **kwargs)


class RdlStatistics:
    """Relative dynamic load statistics of one axle, fed in blocks of any size (bounded state).

    :func:`rdl_statistics` is this fed in one call.
    """

    def __init__(self):
        self.samples, self._sum2 = 0, 0.0
        self._max, self._min = -math.inf, math.inf
        self._lift_off = self._abs_ge_1 = 0

    def update(self, rdl) -> 'RdlStatistics':
        """Feed the next block of RDL samples."""
        r = _series(rdl, 'RDL') if np.size(rdl) else np.empty(0)
        if r.size:
            self.samples += r.size
            self._sum2 += float(r @ r)
            self._max, self._min = max(self._max, float(r.max())), min(self._min, float(r.min()))
            self._lift_off += int(np.count_nonzero(r <= -1.0))
            self._abs_ge_1 += int(np.count_nonzero(np.abs(r) >= 1.0))
        return self

    def result(self) -> RdlSummary:
        """Return the summary of the RDL samples fed so far."""
        if not self.samples:
            raise ValueError('no RDL samples')
        n = self.samples
        return RdlSummary(rms=math.sqrt(self._sum2 / n), max=self._max, min=self._min,
                          max_abs=max(self._max, -self._min), lift_off_fraction=self._lift_off / n,
                          abs_ge_1_fraction=self._abs_ge_1 / n, lift_off=self._lift_off > 0, samples=n)


def rdl_statistics(rdl):
    """Return the statistics of a relative dynamic load series.

    Statistics of a relative dynamic load series (or a mapping axle -> series, giving a dict
    per axle) as :class:`RdlSummary`: ``rms``, ``max``, ``min``, ``max_abs``, ``lift_off_fraction`` (fraction of
    samples with RDL <= -1: the real wheel leaves the ground there; the linear model does not),
    ``abs_ge_1_fraction`` (|RDL| >= 1), ``lift_off`` (any sample at or below -1), ``samples``.
    """
    return _per_axle(lambda r: RdlStatistics().update(_series(r, 'RDL')).result(), rdl)


class DeflectionStatistics:
    """Suspension deflection statistics of one axle, fed in blocks (bounded state).

    :func:`deflection_statistics` is this fed in one call.
    """

    def __init__(self, allowable_travel: float = ALLOWABLE_TRAVEL):
        travel = float(allowable_travel)
        if not (math.isfinite(travel) and travel > 0):
            raise ValueError(f'the allowable travel must be > 0 m, got {allowable_travel!r}')
        self.travel = travel
        self.samples, self._sum2, self._max_abs, self._exceed = 0, 0.0, 0.0, 0

    def update(self, deflection) -> 'DeflectionStatistics':
        """Feed the next block of deflection samples, m."""
        d = _series(deflection, 'deflection') if np.size(deflection) else np.empty(0)
        if d.size:
            self.samples += d.size
            self._sum2 += float(d @ d)
            self._max_abs = max(self._max_abs, float(np.max(np.abs(d))))
            self._exceed += int(np.count_nonzero(np.abs(d) > self.travel))
        return self

    def result(self) -> DeflectionSummary:
        """Return the summary of the deflection samples fed so far."""
        if not self.samples:
            raise ValueError('no deflection samples')
        rms = math.sqrt(self._sum2 / self.samples)
        return DeflectionSummary(rms=rms, max_abs=self._max_abs, three_sigma=3.0 * rms,
                                 allowable_travel=self.travel, utilization=3.0 * rms / self.travel,
                                 within_travel=bool(3.0 * rms <= self.travel),
                                 max_within_travel=bool(self._max_abs <= self.travel),
                                 exceedance_fraction=self._exceed / self.samples, samples=self.samples)


def deflection_statistics(deflection, allowable_travel: float = ALLOWABLE_TRAVEL):
    """Return the statistics of a suspension deflection series.

    Statistics of a suspension deflection series, m, from static equilibrium (or a mapping
    axle -> series) as :class:`DeflectionSummary`: ``rms`` (sigma), ``max_abs``, ``three_sigma``,
    ``allowable_travel``, ``utilization`` (3 sigma / travel), ``within_travel`` (the pass/fail flag, 3 sigma <=
    travel), ``max_within_travel``, ``exceedance_fraction`` (|deflection| > travel), ``samples``.
    """
    return _per_axle(lambda d: DeflectionStatistics(allowable_travel).update(_series(d, 'deflection')).result(),
                     deflection)


def gaussian_lift_off_fraction(rdl_rms) -> np.ndarray:
    """Return the lift-off fraction of a Gaussian RDL of a given RMS.

    P(RDL <= -1) = Phi(-1 / sigma) for a zero-mean Gaussian RDL of RMS sigma (the frequency
    domain's counterpart of ``lift_off_fraction``; broadcasts).
    """
    import scipy.special
    sigma = np.asarray(rdl_rms, dtype=float)
    with np.errstate(divide='ignore'):
        return scipy.special.ndtr(-1.0 / sigma)
