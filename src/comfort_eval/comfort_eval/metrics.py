"""ISO 2631-1 metrics of a weighted acceleration a_w(t), and a_w from an acceleration PSD.

    a_w    = sqrt(1/T int a_w^2 dt)                              overall weighted RMS, m/s^2
    a_w(t0) = sqrt(1/tau int_{t0-tau}^{t0} a_w^2 dt)             running RMS, linear, tau = 1 s (eq. 4)
    a_w(t0) = sqrt(1/tau int_{-inf}^{t0} a_w^2 e^{(t-t0)/tau} dt)  running RMS, exponential form
    MTVV   = max_t0 a_w(t0)                                      maximum transient vibration value
    VDV    = (int a_w^4 dt)^(1/4)                                vibration dose value, m/s^1.75
    CF     = max |a_w| / a_w                                     crest factor

The basic method (a_w alone) may underestimate shocks when MTVV/a_w > 1.5 or
VDV/(a_w T^(1/4)) > 1.75 (ISO 2631-1 6.3); it is normally sufficient for a crest factor <= 9 (6.2).

The evaluation of a record (:func:`comfort_eval.evaluator.evaluate`) is the streaming
evaluator fed in one call, so batch and streaming results come from the same code; this module
holds the quantities and the result types both use.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Mapping

import numpy as np

from . import weighting as _w
from .comfort import comfort_reactions
from .iir import first_order

#: Running-RMS integration time tau, s (ISO 2631-1 6.3: eq. 4 and its exponential form).
TAU = 1.0
#: ISO 2631-1 6.3: above these ratios the basic method underestimates; crest factor limit of 6.2.
MTVV_RATIO_LIMIT = 1.5
VDV_RATIO_LIMIT = 1.75
CREST_FACTOR_LIMIT = 9.0
#: Multiplying factors for the vibration total value of a seated person: the suite's default,
#: ISO 2631-1's factors for health (clause 7). See COMFORT_FACTORS for the comfort convention.
SEATED_FACTORS = {'x': 1.4, 'y': 1.4, 'z': 1.0}
#: Seat-surface translational factors for comfort (ISO 2631-1 clause 8), the alternative.
COMFORT_FACTORS = {'x': 1.0, 'y': 1.0, 'z': 1.0}
#: Largest |acceleration| (m/s^2, about 1000 g) an evaluated signal may hold: no vehicle or seat
#: accelerometer reads more, and squares and fourth powers of larger values overflow or swamp
#: every sum (a single 1e300 would turn a whole evaluation into inf).
MAX_ABS_ACCELERATION = 1e4
#: Weighting of each translational axis of a seated person.
AXIS_WEIGHTINGS = {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}


# -- frequency domain ------------------------------------------------------------------------

@functools.lru_cache(maxsize=32)
def _psd_weights(f_bytes: bytes, weighting: str, band: tuple[float, float], method: str) -> np.ndarray:
    """Quadrature weights c with a_w^2 = psd @ c: |W|^2 f times the ln-f trapezoid weights."""
    f = np.frombuffer(f_bytes, dtype=float)
    lo, hi = band
    inside = (f >= lo * (1 - 1e-9)) & (f <= hi * (1 + 1e-9))
    if np.count_nonzero(inside) < 2:
        raise ValueError(f'fewer than 2 frequency lines inside the band {lo:g}-{hi:g} Hz')
    if method == 'exact':
        w2 = np.abs(_w.frequency_response(weighting, f)) ** 2
    else:
        w2 = _w.basic_weighting(f) ** 2
    idx = np.flatnonzero(inside)
    dlnf = np.diff(np.log(f[idx]))
    trap = np.zeros(idx.size)
    trap[:-1] += dlnf / 2
    trap[1:] += dlnf / 2
    c = np.zeros_like(f)
    c[idx] = w2[idx] * f[idx] * trap
    c.setflags(write=False)
    return c


def aw_from_psd(f, psd, weighting: str = 'Wk', band=(0.5, 80.0), method: str = 'exact') -> np.ndarray:
    """Weighted RMS acceleration a_w, m/s^2, from a one-sided acceleration PSD.

    ``psd`` in (m/s^2)^2/Hz at the frequencies ``f`` (Hz, increasing, > 0), shape (..., nf):
    leading dimensions (e.g. candidate designs) broadcast and the result has shape (...).
    ``a_w^2 = int |W(f)|^2 G(f) df`` over the lines inside ``band``, by the trapezoidal rule in
    ln f (the suite's log-spaced grids). ``method='exact'`` uses Annex A weighting
    ``weighting``; ``'paper'`` the basic vertical weighting
    (:func:`~comfort_eval.weighting.basic_weighting`). The quadrature weights
    (:func:`aw_psd_weights`) are cached per frequency grid, so a call is one matrix-vector product.
    """
    f, name, (lo, hi) = _checked(f, weighting, band, method)
    psd = np.asarray(psd, dtype=float)
    if psd.shape[-1:] != f.shape:
        raise ValueError(f'the PSD has {psd.shape[-1:]} lines on its last axis, the frequencies {f.size}')
    c = _psd_weights(np.ascontiguousarray(f).tobytes(), name, (lo, hi), method)
    return np.sqrt(np.maximum(psd @ c, 0.0))


def aw_psd_weights(f, weighting: str = 'Wk', band=(0.5, 80.0), method: str = 'exact'):
    """Return the quadrature weights of :func:`aw_from_psd`.

    The quadrature weights c (Hz, one per line, read-only) of :func:`aw_from_psd`:
    ``a_w^2 = psd @ c``, i.e. |W(f)|^2 f times the ln-f trapezoid weights inside ``band``, 0
    outside. For callers that fold the weighting into their own integration loop.
    """
    f, name, band = _checked(f, weighting, band, method)
    return _psd_weights(np.ascontiguousarray(f).tobytes(), name, band, method)


def _checked(f, weighting, band, method):
    """Return the arguments of :func:`aw_from_psd` validated: (f, weighting name, (low, high))."""
    f = np.asarray(f, dtype=float)
    if f.ndim != 1 or f.size < 2:
        raise ValueError(f'the frequencies must be a 1-D array of at least 2 lines, got shape {f.shape}')
    if not (np.all(np.isfinite(f)) and f[0] > 0 and np.all(np.diff(f) > 0)):
        raise ValueError('the frequencies must be finite, > 0 Hz and strictly increasing')
    if method not in ('exact', 'paper'):
        raise ValueError(f"method must be 'exact' or 'paper', got {method!r}")
    name = _w.weighting_parameters(weighting).name
    if method == 'paper' and name != 'Wk':
        raise ValueError(f"the paper's basic weighting is vertical only (weighting='Wk'), got {weighting!r}")
    lo, hi = (float(b) for b in band)
    if not 0 < lo < hi:
        raise ValueError(f'a band is (low, high) with 0 < low < high, got {band!r}')
    return f, name, (lo, hi)


def acceleration_psd(accel, fs: float, resolution: float = 0.125):
    """One-sided PSD (Welch, Hann, 50 % overlap, mean removed) of an acceleration record.

    Returns ``(f, G)`` without the DC line; G in (m/s^2)^2/Hz. Segments are as long as the
    record allows up to a line spacing of ``resolution`` Hz.
    """
    x = np.asarray(accel, dtype=float).reshape(-1)
    nperseg = min(x.size, 1 << max(int(math.ceil(math.log2(fs / resolution))), 4))
    import scipy.signal  # here, not at the top: it takes most of a second to import
    f, G = scipy.signal.welch(x, fs, window='hann', nperseg=nperseg, detrend='constant')
    return f[1:], G[1:]


def aw_paper_from_signal(accel, fs: float) -> float:
    """a_w, m/s^2, the paper's way.

    The basic vertical weighting applied to the Welch PSD of the (unweighted) acceleration over 0.5-80
    Hz (or up to the Nyquist frequency).
    """
    f, G = acceleration_psd(accel, fs)
    hi = min(_w.BASIC_BAND[1], f[-1])
    return float(aw_from_psd(f, G, 'Wk', (_w.BASIC_BAND[0], hi), method='paper'))


# -- time domain -----------------------------------------------------------------------------

def window_samples(fs: float, tau: float = TAU) -> int:
    """Return the samples in the linear running-RMS window of tau seconds at fs."""
    return max(int(round(tau * fs)), 1)


class MovingMeanSquare:
    """Mean of the last n values of a stream of squares, block by block (holds n-1 values).

    Samples whose window is not yet full (the first n-1 of the stream) give NaN.
    """

    def __init__(self, n: int):
        self.n = int(n)
        self._tail = np.empty(0)

    def process(self, a2: np.ndarray) -> np.ndarray:
        """Return the window means of the next block of squares (NaN until the window is full)."""
        x = np.concatenate([self._tail, a2]) if self._tail.size else a2
        c = np.empty(x.size + 1)
        c[0] = 0.0
        np.cumsum(x, out=c[1:])
        m = self._tail.size
        ends = np.arange(m, x.size)                      # window ends at x[j], j = m + i
        out = np.full(a2.size, np.nan)
        full = ends >= self.n - 1
        j = ends[full]
        out[full] = (c[j + 1] - c[j + 1 - self.n]) / self.n
        np.maximum(out, 0.0, out=out)                    # rounding of the difference; NaN stays
        if self.n > 1:
            self._tail = x[-(self.n - 1):].copy()
        return out


class ExponentialMeanSquare:
    """The exponential running mean square of ISO 2631-1 6.3, discretised.

    y[k] = beta y[k-1] + (1 - beta) a^2[k], beta = exp(-T/tau), from y = 0 before the first sample (the
    integral from -inf of a signal that starts at 0).
    """

    def __init__(self, fs: float, tau: float = TAU):
        self.beta = math.exp(-1.0 / (tau * fs))
        self._y = 0.0

    def process(self, a2: np.ndarray) -> np.ndarray:
        """Return the exponential running means of the next block of squares."""
        if a2.size == 0:
            return a2.copy()
        y, _ = first_order(1.0 - self.beta, self.beta, a2, self.beta * self._y)
        self._y = float(y[-1])
        return y


def running_rms(aw, fs: float, tau: float = TAU, method: str = 'linear') -> np.ndarray:
    """Return the running RMS of a weighted signal, m/s^2, at every sample.

    ``'linear'``: ISO 2631-1 eq. 4 over the last round(tau fs) samples, NaN until the first
    window is full; ``'exponential'``: the exponential form with time constant tau.
    """
    a = np.asarray(aw, dtype=float).reshape(-1)
    if method == 'linear':
        return np.sqrt(MovingMeanSquare(window_samples(fs, tau)).process(a * a))
    if method == 'exponential':
        return np.sqrt(ExponentialMeanSquare(fs, tau).process(a * a))
    raise ValueError(f"method must be 'linear' or 'exponential', got {method!r}")


def mtvv(aw, fs: float, tau: float = TAU) -> float:
    """Maximum transient vibration value (linear running RMS, tau = 1 s), m/s^2."""
    r = running_rms(aw, fs, tau)
    if np.all(np.isnan(r)):
        raise ValueError(f'the record ({np.size(aw) / fs:.3g} s) is shorter than the {tau:g} s running window')
    return float(np.nanmax(r))


def vdv(aw, fs: float) -> float:
    """Vibration dose value (int a_w^4 dt)^(1/4), m/s^1.75."""
    a2 = np.square(np.asarray(aw, dtype=float))
    return float(np.sum(a2 * a2) / fs) ** 0.25


def weighted_rms(aw) -> float:
    """Overall RMS of a weighted signal, m/s^2 (no mean removal: the weighting has none)."""
    a = np.asarray(aw, dtype=float)
    return float(np.sqrt(np.mean(a * a)))


def crest_factor(aw) -> float:
    """Max |a_w| / a_w (NaN for a zero signal)."""
    a = np.asarray(aw, dtype=float)
    rms = weighted_rms(a)
    return float(np.max(np.abs(a)) / rms) if rms > 0 else math.nan


def vibration_total_value(aw: Mapping[str, float], factors: Mapping[str, float] | None = None) -> float:
    """a_v = sqrt(sum_i k_i^2 a_wi^2) over the axes given (default factors: seated, 1.4/1.4/1)."""
    k = SEATED_FACTORS if factors is None else factors
    return float(math.sqrt(sum((k[axis] * value) ** 2 for axis, value in aw.items())))


def combined_vdv(vdvs: Mapping[str, float], factors: Mapping[str, float] | None = None) -> float:
    """VDV of several axes: (sum_i (k_i VDV_i)^4)^(1/4)."""
    k = SEATED_FACTORS if factors is None else factors
    return float(sum((k[axis] * value) ** 4 for axis, value in vdvs.items()) ** 0.25)


# -- the results -----------------------------------------------------------------------------

def _ratio(num, den):
    return num / den if den > 0 and math.isfinite(num) else math.nan


@dataclasses.dataclass(frozen=True)
class SeatEvaluation:
    """The ISO 2631-1 evaluation of one acceleration signal.

    The ISO 2631-1 evaluation of one acceleration signal (m/s^2; VDV m/s^1.75), with the
    checks of the basic method (6.2, 6.3) and the Annex C reactions to a_w.
    """

    weighting: str
    fs_hz: float
    duration_s: float
    samples: int
    band_hz: tuple[float, float]        # where the digital weighting matches Annex A to 1 %
    filter_max_error: float
    aw: float
    mtvv: float
    mtvv_exponential: float
    vdv: float
    peak: float                         # max |a_w|
    crest_factor: float
    mtvv_ratio: float
    vdv_ratio: float
    mtvv_ratio_exceeded: bool
    vdv_ratio_exceeded: bool
    crest_factor_exceeded: bool
    basic_method_sufficient: bool
    comfort: tuple[str, ...]
    mean: float                         # of the unweighted signal (gravity, if included)
    unweighted_rms: float               # about the mean
    unweighted_peak: float              # largest excursion from the mean
    warnings: tuple[str, ...]
    interpolation: int = 1              # MTVV, VDV, peak on a band-limited x-fold interpolation (low rates)

    def as_dict(self) -> dict:
        """Return the ``ridecomfort evaluate --json`` keys."""
        d = dataclasses.asdict(self)
        d['band_hz'], d['comfort'], d['warnings'] = list(self.band_hz), list(self.comfort), list(self.warnings)
        return d


@dataclasses.dataclass(frozen=True)
class RunningEvaluation(SeatEvaluation):
    """A :class:`SeatEvaluation` of the signal so far, with its running RMS values.

    A :class:`SeatEvaluation` of the signal so far, plus the running RMS values at its last
    sample (linear, NaN until the first full second; exponential).
    """

    running_rms: float = math.nan
    running_rms_exponential: float = math.nan


def summary(*, weighting: str, fs: float, samples: int, design, sum_a2: float, sum_a4: float, peak: float,
            max_ms: float, max_ems: float, mean: float, var: float, unweighted_peak: float,
            warnings: list[str], running: tuple[float, float] | None = None,
            interpolation: int = 1) -> SeatEvaluation:
    """Return the evaluation from the accumulated statistics (:class:`StreamingEvaluator`).

    With ``running`` (linear, exponential running RMS) a :class:`RunningEvaluation`.
    """
    duration = samples / fs
    aw = math.sqrt(sum_a2 / samples) if samples else math.nan
    mtvv_value = math.sqrt(max_ms) if math.isfinite(max_ms) else math.nan
    vdv_value = (sum_a4 / fs) ** 0.25
    cf = _ratio(peak, aw)
    mtvv_ratio = _ratio(mtvv_value, aw)
    vdv_ratio = _ratio(vdv_value, aw * duration ** 0.25) if samples else math.nan
    translational = weighting in ('Wk', 'Wd')
    notes = list(warnings)
    if not translational:
        notes.append(f'comfort reactions (Annex C) apply to translational Wk/Wd values, not {weighting}')
    fields = dict(
        weighting=weighting, fs_hz=fs, duration_s=duration, samples=samples, band_hz=tuple(design.band_hz),
        filter_max_error=design.max_error, aw=aw, mtvv=mtvv_value,
        mtvv_exponential=math.sqrt(max_ems) if samples else math.nan, vdv=vdv_value, peak=peak,
        crest_factor=cf, mtvv_ratio=mtvv_ratio, vdv_ratio=vdv_ratio,
        mtvv_ratio_exceeded=bool(mtvv_ratio > MTVV_RATIO_LIMIT), vdv_ratio_exceeded=bool(vdv_ratio > VDV_RATIO_LIMIT),
        crest_factor_exceeded=bool(cf > CREST_FACTOR_LIMIT),
        basic_method_sufficient=not (mtvv_ratio > MTVV_RATIO_LIMIT or vdv_ratio > VDV_RATIO_LIMIT
                                     or cf > CREST_FACTOR_LIMIT),
        comfort=tuple(comfort_reactions(aw)) if translational and math.isfinite(aw) else (),
        mean=mean, unweighted_rms=math.sqrt(max(var, 0.0)), unweighted_peak=unweighted_peak,
        warnings=tuple(notes), interpolation=int(interpolation))
    if running is None:
        return SeatEvaluation(**fields)
    return RunningEvaluation(**fields, running_rms=running[0], running_rms_exponential=running[1])


@dataclasses.dataclass(frozen=True)
class AxesEvaluation:
    """Several translational axes of a seated person evaluated together.

    per-axis :class:`SeatEvaluation` and the combined values with the multiplying factors k.
    """

    weighting: dict                     # axis -> weighting name
    axis_factors: dict                  # axis -> k
    fs_hz: float
    duration_s: float
    samples: int
    band_hz: tuple[float, float]
    aw: float                           # vibration total value sqrt(sum k^2 a_w^2)
    mtvv: float                         # largest 1 s running total value
    vdv: float                          # (sum (k VDV)^4)^(1/4)
    crest_factor: float                 # largest of the axes'
    comfort: tuple[str, ...]
    axes: dict                          # axis -> SeatEvaluation
    warnings: tuple[str, ...]
    running_total_value: float | None = None     # running values only (StreamingAxesEvaluator.values)

    def as_dict(self) -> dict:
        """Return the keys of ``ridecomfort evaluate`` of an x/y/z record.

        ``aw`` (= ``total_value``, the vibration total value), per axis its evaluation with its factor
        ``k``.
        """
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d.update(band_hz=list(self.band_hz), comfort=list(self.comfort), warnings=list(self.warnings),
                 weighting=dict(self.weighting), axis_factors=dict(self.axis_factors),
                 axes={a: {**r.as_dict(), 'k': self.axis_factors[a]} for a, r in self.axes.items()},
                 total_value=self.aw)
        if self.running_total_value is None:
            d.pop('running_total_value')
        return d

