"""Streaming ISO 2631-1 evaluation: feed blocks of any size, read the running values, and get
the same result as the batch evaluation (which is this evaluator fed in one call).

State is bounded for any ride length: the weighting filter's state, the last second of squared
weighted samples (the linear running-RMS window), the exponential running mean square and a
handful of sums and extremes. Each block costs O(block). The unweighted statistics remove the
mean through sums of (x - x_0), x_0 the first sample, which keeps the variance exact when the
signal sits on gravity.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from . import metrics
from .comfort import comfort_reactions
from .weighting import WeightingFilter, weighting_parameters


def _low_rate_warning(design) -> list[str]:
    lo, hi = weighting_parameters(design.name).band
    if design.full_band:
        return []
    return [f'sample rate {design.fs:g} Hz is too low for the {lo:g}-{hi:g} Hz band: the {design.name} '
            f'filter matches Annex A to 1 % over {lo:g}-{design.band_hz[1]:.3g} Hz only, and the results '
            f'cover that band']


class StreamingEvaluator:
    """ISO 2631-1 evaluation of one acceleration signal (m/s^2) arriving in blocks.

    ``update(block)`` returns the running values (a :class:`~comfort_eval.metrics.RunningEvaluation`
    of the signal so far, with ``running_rms`` and ``running_rms_exponential`` at the last
    sample); ``result()`` the evaluation of everything fed so far, identical in every value to
    ``metrics.evaluate`` on the concatenated signal.
    """

    #: samples per internal chunk: bounds the temporaries whatever the block size
    CHUNK = 1 << 16

    def __init__(self, fs: float, weighting: str = 'Wk', tau: float = metrics.TAU):
        fs = float(fs)
        if not (math.isfinite(fs) and fs > 0):
            raise ValueError(f'sample rate must be a positive number of Hz, got {fs!r}')
        self.filter = WeightingFilter(weighting, fs)
        self.weighting, self.fs, self.tau = self.filter.name, fs, float(tau)
        self.window = metrics.window_samples(fs, tau)
        self._ms = metrics.MovingMeanSquare(self.window)
        self._ems = metrics.ExponentialMeanSquare(fs, tau)
        self._warnings = _low_rate_warning(self.filter.design)
        self.samples = 0
        self._sum_a2 = self._sum_a4 = 0.0
        self._peak = 0.0
        self._max_ms = -math.inf
        self._max_ems = 0.0
        self._last_ms = self._last_ems = math.nan
        self._x0 = None
        self._s1 = self._s2 = 0.0
        self._xmax, self._xmin = -math.inf, math.inf

    @property
    def duration(self) -> float:
        return self.samples / self.fs

    def _check(self, block) -> np.ndarray:
        x = np.asarray(block, dtype=float)
        if x.ndim > 1:
            raise ValueError(f'a block is a 1-D array of samples, got shape {x.shape}')
        x = x.reshape(-1)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise ValueError(f'sample {self.samples + bad[0]} of the {self.weighting} signal is not a finite '
                             f'number ({x[bad[0]]})')
        bad = np.flatnonzero(np.abs(x) > metrics.MAX_ABS_ACCELERATION)
        if bad.size:
            raise ValueError(f'sample {self.samples + bad[0]} of the {self.weighting} signal is {x[bad[0]]:.6g}, '
                             f'beyond the {metrics.MAX_ABS_ACCELERATION:g} m/s^2 any accelerometer on a vehicle '
                             'reads (a unit or scaling error?)')
        return x

    def _advance(self, x: np.ndarray, keep_ms: bool = False):
        """Process checked samples; with ``keep_ms`` return their linear running mean squares."""
        out = [] if keep_ms else None
        if x.size and self._x0 is None:
            self._x0 = float(x[0])
        for lo in range(0, x.size, self.CHUNK):
            chunk = x[lo:lo + self.CHUNK]
            aw = self.filter.process(chunk)
            a2 = aw * aw
            self._sum_a2 += float(np.sum(a2))
            self._sum_a4 += float(np.dot(a2, a2))
            self._peak = max(self._peak, float(np.max(np.abs(aw))))
            ms = self._ms.process(a2)
            if not math.isnan(ms[-1]):
                self._max_ms = max(self._max_ms, float(np.nanmax(ms)))
            ems = self._ems.process(a2)
            self._max_ems = max(self._max_ems, float(np.max(ems)))
            self._last_ms, self._last_ems = float(ms[-1]), float(ems[-1])
            d = chunk - self._x0
            self._s1 += float(np.sum(d))
            self._s2 += float(np.dot(d, d))
            self._xmax = max(self._xmax, float(np.max(chunk)))
            self._xmin = min(self._xmin, float(np.min(chunk)))
            self.samples += chunk.size
            if keep_ms:
                out.append(ms)
        if keep_ms:
            return np.concatenate(out) if out else np.empty(0)
        return None

    def update(self, block) -> metrics.RunningEvaluation:
        """Feed the next block of samples (m/s^2); returns the running values."""
        self._advance(self._check(block))
        return self.values()

    def _summary(self, running: bool = False) -> metrics.SeatEvaluation:
        n = self.samples
        mean_d = self._s1 / n if n else math.nan
        mean = self._x0 + mean_d if n else math.nan
        values = None
        if running:
            values = (math.sqrt(self._last_ms) if self._last_ms >= 0 else math.nan,
                      math.sqrt(self._last_ems) if self._last_ems >= 0 else math.nan)
        return metrics.summary(
            weighting=self.weighting, fs=self.fs, samples=n, design=self.filter.design, sum_a2=self._sum_a2,
            sum_a4=self._sum_a4, peak=self._peak if n else math.nan,
            max_ms=self._max_ms if self._max_ms >= 0 else math.nan, max_ems=self._max_ems, mean=mean,
            var=self._s2 / n - mean_d ** 2 if n else math.nan,
            unweighted_peak=max(self._xmax - mean, mean - self._xmin) if n else math.nan,
            warnings=self._warnings, running=values)

    def values(self) -> metrics.RunningEvaluation:
        """The running values now: the evaluation so far (MTVV NaN until the first full
        second) with ``running_rms`` (linear, NaN until then) and ``running_rms_exponential``."""
        return self._summary(running=True)

    def result(self) -> metrics.SeatEvaluation:
        """The evaluation of everything fed so far (as :func:`comfort_eval.metrics.evaluate`)."""
        if self.samples < self.window:
            if self.samples == 0:
                raise ValueError('no samples to evaluate')
            raise ValueError(f'the record is {self.duration:.3g} s long, shorter than the {self.tau:g} s '
                             f'running-RMS window: MTVV is undefined')
        return self._summary()


def _nanmax(values) -> float:
    finite = [v for v in values if not math.isnan(v)]
    return max(finite) if finite else math.nan


class StreamingAxesEvaluator:
    """Several translational axes of a seated person evaluated together, block by block.

    Each axis has its :class:`StreamingEvaluator` (x, y: Wd; z: Wk); the combination uses the
    multiplying factors k (default seated 1.4, 1.4, 1): ``aw`` = sqrt(sum k^2 a_w^2) (the
    vibration total value), ``mtvv`` = the largest 1 s running total value
    sqrt(sum k^2 a_w,i(t0)^2), ``vdv`` = (sum (k VDV)^4)^(1/4).
    """

    def __init__(self, fs: float, axes=('x', 'y', 'z'), factors: Mapping[str, float] | None = None):
        axes = tuple(axes)
        if not axes or len(set(axes)) != len(axes) or not set(axes) <= set(metrics.AXIS_WEIGHTINGS):
            raise ValueError(f'axes must be distinct names among x, y, z, got {axes!r}')
        k = dict(metrics.SEATED_FACTORS if factors is None else factors)
        missing = [a for a in axes if a not in k]
        if missing:
            raise ValueError(f'no multiplying factor for axis {", ".join(missing)}')
        self.axes = axes
        self.factors = {a: float(k[a]) for a in axes}
        self.evaluators = {a: StreamingEvaluator(fs, metrics.AXIS_WEIGHTINGS[a]) for a in axes}
        self.fs = self.evaluators[axes[0]].fs
        self.window = self.evaluators[axes[0]].window
        self._max_total_ms = -math.inf
        self._last_total_ms = math.nan

    def update(self, blocks: Mapping[str, np.ndarray]) -> metrics.AxesEvaluation:
        """Feed one block per axis (equal lengths); returns the running values."""
        if set(blocks) != set(self.axes):
            raise ValueError(f'expected a block for each of the axes {", ".join(self.axes)}, got '
                             f'{", ".join(blocks) or "none"}')
        checked = {a: self.evaluators[a]._check(blocks[a]) for a in self.axes}
        sizes = {x.size for x in checked.values()}
        if len(sizes) != 1:
            raise ValueError(f'the axes\' blocks differ in length: {sorted(sizes)}')
        total = None
        for a in self.axes:
            ms = self.evaluators[a]._advance(checked[a], keep_ms=True)
            total = self.factors[a] ** 2 * ms if total is None else total + self.factors[a] ** 2 * ms
        if total.size:
            self._last_total_ms = float(total[-1])
            if not math.isnan(total[-1]):
                self._max_total_ms = max(self._max_total_ms, float(np.nanmax(total)))
        return self.values()

    def _summary(self, per_axis: dict, running: float | None = None) -> metrics.AxesEvaluation:
        aw = metrics.vibration_total_value({a: r.aw for a, r in per_axis.items()}, self.factors)
        warnings = []
        for a, r in per_axis.items():
            warnings += [f'{a}: {w}' for w in r.warnings]
        bands = [r.band_hz for r in per_axis.values()]
        first = per_axis[self.axes[0]]
        return metrics.AxesEvaluation(
            weighting={a: r.weighting for a, r in per_axis.items()},
            axis_factors=dict(self.factors),
            fs_hz=self.fs,
            duration_s=first.duration_s,
            samples=first.samples,
            band_hz=(max(b[0] for b in bands), min(b[1] for b in bands)),
            aw=aw,
            mtvv=math.sqrt(self._max_total_ms) if self._max_total_ms >= 0 else math.nan,
            vdv=metrics.combined_vdv({a: r.vdv for a, r in per_axis.items()}, self.factors),
            crest_factor=_nanmax(r.crest_factor for r in per_axis.values()),
            comfort=tuple(comfort_reactions(aw)) if math.isfinite(aw) else (),
            axes=per_axis,
            warnings=tuple(warnings),
            running_total_value=running)

    def values(self) -> metrics.AxesEvaluation:
        running = math.sqrt(self._last_total_ms) if self._last_total_ms >= 0 else math.nan
        return self._summary({a: ev.values() for a, ev in self.evaluators.items()}, running)

    def result(self) -> metrics.AxesEvaluation:
        return self._summary({a: ev.result() for a, ev in self.evaluators.items()})
