"""ISO 2631-1 evaluation, streaming and batch.

Feed blocks of any size, read the running values, and get the same result as the batch evaluation
(:func:`evaluate`: this evaluator fed in one call).

State is bounded for any ride length: the weighting filter's state, the last second of squared
weighted samples (the linear running-RMS window), the exponential running mean square and a
handful of sums and extremes. Each block costs O(block). The unweighted statistics remove the
mean through sums of (x - x_0), x_0 the first sample, which keeps the variance exact when the
signal sits on gravity.
"""

from __future__ import annotations

import copy
import functools
import math
import operator
from typing import Mapping, cast

import numpy as np

from . import metrics
from .comfort import comfort_reactions
from .iir import fir_filter
from .weighting import WeightingFilter, weighting_parameters

#: Factor of the band-limited interpolation of the weighted signal (MTVV, VDV, the peak) at
#: rates where the weighting does not cover its whole band.
INTERPOLATION_FACTOR = 4
#: Input samples each side of the interpolation kernel (its delay).
INTERPOLATION_HALF_LENGTH = 16
#: Kaiser window of the interpolation kernel: flat within 0.03 % to 0.4 fs, images below 0.03 %.
INTERPOLATION_BETA = 8.0


def _low_rate_warning(design, factor: int) -> list[str]:
    lo, hi = weighting_parameters(design.name).band
    if design.full_band:
        return []
    nyquist = design.fs / 2
    return [f'sample rate {design.fs:g} Hz is too low for the {lo:g}-{hi:g} Hz band: the record holds vibration up '
            f'to {nyquist:.3g} Hz (fs/2) only; the {design.name} filter matches Annex A to 1 % over '
            f'{lo:g}-{design.band_hz[1]:.3g} Hz and to {100 * design.error_to_nyquist:.2g} % up to {nyquist:.3g} Hz. '
            f'The results cover {lo:g}-{nyquist:.3g} Hz (nothing above it is in the record)'
            + ('; MTVV, VDV and the peak are taken on a {factor}x band-limited interpolation of the weighted '
               'signal (a shift of the sampling instants does not move them)'.format(factor=factor)
               if factor > 1 else '')]


def _sum_of_squares(x: np.ndarray) -> float:
    """Return sum(x^2) without BLAS.

    On a long block ``np.dot`` wakes BLAS's threads, which on a loaded machine cost a hundred
    times the sum itself.
    """
    return float(np.einsum('i,i->', x, x))


class BandLimitedInterpolator:
    """``factor`` x band-limited interpolation of a sampled signal, block by block.

    A windowed sinc (Kaiser, :data:`INTERPOLATION_HALF_LENGTH` input samples each side, every
    phase of unit gain at DC) as an FIR with its state (:func:`comfort_eval.iir.fir_filter`), so that any
    split into blocks gives the same output. The output lags by the half length; the first
    outputs (before the signal started) are dropped; :meth:`tail` gives the outputs still
    owed for the last samples, as if the signal continued smoothly (odd reflection about the
    last sample), without changing the state.
    """

    def __init__(self, factor: int = INTERPOLATION_FACTOR, half: int = INTERPOLATION_HALF_LENGTH,
                 beta: float = INTERPOLATION_BETA):
        self.factor, self.half = int(factor), int(half)
        k = np.arange(-self.half * self.factor, self.half * self.factor + 1) / self.factor
        h = np.sinc(k) * np.kaiser(k.size, beta)
        for p in range(self.factor):
            h[p::self.factor] /= h[p::self.factor].sum()
        self.taps = h
        self._zi = np.zeros(h.size - 1)
        self._skip = self.half * self.factor          # outputs before the first sample's
        self._last = np.empty(0)                      # the last half + 1 inputs

    def process(self, x) -> np.ndarray:
        """Interpolate a block, returning the outputs its inputs complete."""
        x = np.asarray(x, dtype=float).reshape(-1)
        if not x.size:
            return x.copy()
        up = np.zeros(x.size * self.factor)
        up[::self.factor] = x
        y, self._zi = fir_filter(self.taps, up, self._zi)
        self._last = np.concatenate((self._last, x))[-(self.half + 1):]
        if self._skip:
            cut = min(self._skip, y.size)
            y, self._skip = y[cut:], self._skip - cut
        return y

    def tail(self) -> np.ndarray:
        """Return the outputs owed for the last inputs (the half length of them), continued by odd reflection.

        The state is left as it is.
        """
        if not self._last.size:
            return np.empty(0)
        last = self._last
        pad = 2 * last[-1] - last[-2::-1][:self.half]
        pad = np.concatenate((pad, np.full(self.half - pad.size, pad[-1] if pad.size else last[-1])))
        up = np.zeros(self.half * self.factor)
        up[::self.factor] = pad
        y, _ = fir_filter(self.taps, up, self._zi)
        owed = self.half * self.factor - self._skip
        return y[:max(owed, 0)]


class _FineStream:
    """The weighted signal's statistics that depend on its shape between samples.

    The statistics of the weighted signal that depend on its shape between samples (fourth
    powers, running mean squares, the peak), on the signal at ``fs`` Hz (the samples, or their
    band-limited interpolation).
    """

    def __init__(self, fs: float, tau: float):
        self.fs = fs
        self.ms = metrics.MovingMeanSquare(metrics.window_samples(fs, tau))
        self.ems = metrics.ExponentialMeanSquare(fs, tau)
        self.sum_a4 = 0.0
        self.peak = 0.0
        self.max_ms = -math.inf
        self.max_ems = 0.0
        self.last_ms = self.last_ems = math.nan

    def process(self, aw: np.ndarray) -> np.ndarray:
        """Take weighted samples; returns their linear running mean squares."""
        if not aw.size:
            return np.empty(0)
        a2 = aw * aw
        self.sum_a4 += _sum_of_squares(a2)
        self.peak = max(self.peak, float(np.max(np.abs(aw))))
        ms = self.ms.process(a2)
        if not np.all(np.isnan(ms)):
            self.max_ms = max(self.max_ms, float(np.nanmax(ms)))
        ems = self.ems.process(a2)
        self.max_ems = max(self.max_ems, float(np.max(ems)))
        self.last_ms, self.last_ems = float(ms[-1]), float(ems[-1])
        return ms


class StreamingEvaluator:
    """ISO 2631-1 evaluation of one acceleration signal (m/s^2) arriving in blocks.

    ``update(block)`` returns the running values (a :class:`~comfort_eval.metrics.RunningEvaluation`
    of the signal so far, with ``running_rms`` and ``running_rms_exponential`` at the last
    sample); ``result()`` the evaluation of everything fed so far, identical in every value to
    :func:`evaluate` on the concatenated signal.

    a_w comes from the weighted samples (exact for a band-limited signal). Where the rate is
    too low for the weighting's band (below 200 Hz for W_k), MTVV, VDV and the peak come from
    a band-limited interpolation of the weighted signal (:class:`BandLimitedInterpolator`):
    the fourth powers of the samples of a signal with content above fs/4 depend on where the
    samples fall (by several % at 17-30 Hz), those of its interpolation do not. The
    interpolation lags by its half length; the values and the result count the last samples
    as if the signal continued smoothly. ``interpolate`` forces it on or off (None: as the
    rate needs).
    """

    #: samples per internal chunk: bounds the temporaries whatever the block size
    CHUNK = 1 << 16

    def __init__(self, fs: float, weighting: str = 'Wk', tau: float = metrics.TAU, interpolate: bool | None = None):
        fs = float(fs)
        if not (math.isfinite(fs) and fs > 0):
            raise ValueError(f'sample rate must be a positive number of Hz, got {fs!r}')
        self.filter = WeightingFilter(weighting, fs)
        self.weighting, self.fs, self.tau = self.filter.name, fs, float(tau)
        self.window = metrics.window_samples(fs, tau)
        low = not self.filter.design.full_band if interpolate is None else bool(interpolate)
        self.interpolator = BandLimitedInterpolator() if low else None
        self.factor = self.interpolator.factor if self.interpolator is not None else 1
        self._fine = _FineStream(fs * self.factor, tau)
        self._warnings = _low_rate_warning(self.filter.design, self.factor)
        self.samples = 0
        self._sum_a2 = 0.0
        self._x0: float | None = None
        self._s1 = self._s2 = 0.0
        self._xmax, self._xmin = -math.inf, math.inf

    @property
    def duration(self) -> float:
        """Duration of the samples fed so far, s."""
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
        """Process checked samples.

        With ``keep_ms`` return the linear running mean squares of the (interpolated) weighted signal
        they complete.
        """
        out: list[np.ndarray] = []
        if x.size and self._x0 is None:
            self._x0 = float(x[0])
        for lo in range(0, x.size, self.CHUNK):
            chunk = x[lo:lo + self.CHUNK]
            aw = self.filter.process(chunk)
            self._sum_a2 += _sum_of_squares(aw)
            fine = aw if self.interpolator is None else self.interpolator.process(aw)
            ms = self._fine.process(fine)
            d = chunk - self._x0
            self._s1 += float(np.sum(d))
            self._s2 += _sum_of_squares(d)
            self._xmax = max(self._xmax, float(np.max(chunk)))
            self._xmin = min(self._xmin, float(np.min(chunk)))
            self.samples += chunk.size
            if keep_ms:
                out.append(ms)
        if keep_ms:
            return np.concatenate(out) if out else np.empty(0)
        return None

    def _flushed(self) -> tuple[_FineStream, np.ndarray]:
        """Return the fine-stream statistics as if the stream ended here.

        The fine-stream statistics with the interpolation's owed outputs counted (a copy),
        and their running mean squares.
        """
        if self.interpolator is None:
            return self._fine, np.empty(0)
        fine = copy.deepcopy(self._fine)
        return fine, fine.process(self.interpolator.tail())

    def update(self, block) -> metrics.RunningEvaluation:
        """Feed the next block of samples (m/s^2); returns the running values."""
        self._advance(self._check(block))
        return self.values()

    def _summary(self, running: bool = False, fine: _FineStream | None = None) -> metrics.SeatEvaluation:
        n = self.samples
        fine = fine if fine is not None else self._flushed()[0]
        mean_d = self._s1 / n if n else math.nan
        mean = self._x0 + mean_d if n and self._x0 is not None else math.nan      # n > 0: _x0 is set
        values = None
        if running:
            values = (math.sqrt(fine.last_ms) if fine.last_ms >= 0 else math.nan,
                      math.sqrt(fine.last_ems) if fine.last_ems >= 0 else math.nan)
        return metrics.summary(
            weighting=self.weighting, fs=self.fs, samples=n, design=self.filter.design, sum_a2=self._sum_a2,
            sum_a4=fine.sum_a4 / self.factor, peak=fine.peak if n else math.nan,
            max_ms=fine.max_ms if fine.max_ms >= 0 else math.nan, max_ems=fine.max_ems, mean=mean,
            var=self._s2 / n - mean_d ** 2 if n else math.nan,
            unweighted_peak=max(self._xmax - mean, mean - self._xmin) if n else math.nan,
            warnings=self._warnings, running=values, interpolation=self.factor)

    def values(self) -> metrics.RunningEvaluation:
        """Return the running values now.

        The evaluation so far (MTVV NaN until the first full second) with ``running_rms`` (linear, NaN
        until then) and ``running_rms_exponential``.
        """
        return cast(metrics.RunningEvaluation, self._summary(running=True))      # running: a RunningEvaluation

    def result(self) -> metrics.SeatEvaluation:
        """Return the evaluation of everything fed so far (as :func:`evaluate`)."""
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
        from .weighting import design_weighting
        # one interpolation for all axes, so that their running values line up
        low = any(not design_weighting(metrics.AXIS_WEIGHTINGS[a], float(fs)).full_band for a in axes)
        self.evaluators = {a: StreamingEvaluator(fs, metrics.AXIS_WEIGHTINGS[a], interpolate=low) for a in axes}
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
        total: np.ndarray | None = None
        for a in self.axes:
            ms = self.evaluators[a]._advance(checked[a], keep_ms=True)
            total = self.factors[a] ** 2 * ms if total is None else total + self.factors[a] ** 2 * ms
        if total is not None and total.size:
            self._last_total_ms = float(total[-1])
            if not math.isnan(total[-1]):
                self._max_total_ms = max(self._max_total_ms, float(np.nanmax(total)))
        return self.values()

    def _summary(self, final: bool = False) -> metrics.AxesEvaluation:
        flushed = {a: ev._flushed() for a, ev in self.evaluators.items()}
        max_total, last_total = self._max_total_ms, self._last_total_ms
        tails = [self.factors[a] ** 2 * ms for a, (_, ms) in flushed.items()]
        if tails[0].size:
            total = functools.reduce(operator.add, tails)
            last_total = float(total[-1])
            if not np.all(np.isnan(total)):
                max_total = max(max_total, float(np.nanmax(total)))
        if final:
            for a, ev in self.evaluators.items():
                ev.result()                       # refuses a record shorter than the window
            per_axis = {a: ev._summary(fine=flushed[a][0]) for a, ev in self.evaluators.items()}
            running = None
        else:
            per_axis = {a: ev._summary(running=True, fine=flushed[a][0]) for a, ev in self.evaluators.items()}
            running = math.sqrt(last_total) if last_total >= 0 else math.nan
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
            mtvv=math.sqrt(max_total) if max_total >= 0 else math.nan,
            vdv=metrics.combined_vdv({a: r.vdv for a, r in per_axis.items()}, self.factors),
            crest_factor=_nanmax(r.crest_factor for r in per_axis.values()),
            comfort=tuple(comfort_reactions(aw)) if math.isfinite(aw) else (),
            axes=per_axis,
            warnings=tuple(warnings),
            running_total_value=running)

    def values(self) -> metrics.AxesEvaluation:
        """Return the running values now (every axis and the total)."""
        return self._summary()

    def result(self) -> metrics.AxesEvaluation:
        """Return the evaluation of everything fed so far (as :func:`evaluate_axes`)."""
        return self._summary(final=True)


def evaluate(accel, fs: float, weighting: str = 'Wk') -> metrics.SeatEvaluation:
    """ISO 2631-1 evaluation of an acceleration record (m/s^2, sampled at fs Hz, may include gravity).

    a_w, MTVV (linear and exponential), VDV, crest factor, the ratio checks, the Annex C reactions and
    the unweighted (mean-removed) statistics. Raises ValueError for a record shorter than the 1 s
    running window or with non-finite samples.
    """
    ev = StreamingEvaluator(fs, weighting)
    ev.update(accel)
    return ev.result()


def evaluate_axes(axes: Mapping[str, np.ndarray], fs: float,
                  factors: Mapping[str, float] | None = None) -> metrics.AxesEvaluation:
    """Several translational axes of a seated person ({'x': ..., 'y': ..., 'z': ...}, any subset).

    Each weighted by :data:`~comfort_eval.metrics.AXIS_WEIGHTINGS` and evaluated, plus the combined
    values with the multiplying factors (default :data:`~comfort_eval.metrics.SEATED_FACTORS`): ``aw``
    the vibration total value, ``mtvv`` the largest 1 s running total value, ``vdv`` the combined VDV,
    ``crest_factor`` the largest of the axes', ``comfort`` the Annex C reactions to the total value.
    """
    ev = StreamingAxesEvaluator(fs, tuple(axes), factors)
    ev.update({axis: np.asarray(a, dtype=float) for axis, a in axes.items()})
    return ev.result()
