"""Time stamps of a signal: its sample rate, its grid, its gaps (one estimate, one policy).

Every path that reads samples with stamps (a bag, a CSV, the live node) takes its rate and
its gaps from here, so that they agree:

* **The rate** is the rate of the uniform grid the stamps sit on (:func:`fit_grid`), from the
  whole record: the phase coherence of the stamps, |mean exp(2 pi i f t)|, peaks at the
  sensor's rate whatever the jitter (stamps taken on receipt, bursts) and the dropouts (they
  only remove terms); the lowest such peak above count/span is the rate (dropouts make
  count/span a lower bound). Each sample then gets its slot on the grid (:class:`SlotCounter`:
  a running median of the stamps' offset from the grid, so that one late or early stamp moves
  nothing, and a dropout moves the offset by whole periods), and a least-squares line through
  (slot, stamp) gives the rate to a few ppm. Clean stamps give the exact rate.
* **Jitter**: how far the stamps stray from their slots (r.m.s. and 99th percentile, in
  sample periods). Below :data:`REGULAR_TOLERANCE` the stamps are the grid. Stamps whose
  offset from the grid is stationary (it changes over :data:`WANDER_LAG` samples no more
  than :data:`WANDER_LIMIT` times its jitter) are a jittered grid (a sensor that samples on its own
  clock, stamped on receipt): each sample is taken at its slot. Others are not a grid at all
  (a phone's sensor events, a random walk away from any grid): the samples are interpolated
  at a uniform grid (:mod:`comfort_eval.recording`).
* **Gaps** are runs of missing slots (a step spanning more than ``gap_factor`` periods of the
  grid, default :data:`GAP_FACTOR`: one missing sample is a gap). They are read across: the
  samples after a gap follow the ones before it, nothing is invented in it, and its time is
  counted in ``gap_time_s``, so that ``duration_s + gap_time_s`` is the span of the stamps
  (plus one period).

:class:`StampFilter` (live) keeps the samples whose stamps move forward, counts duplicates,
samples out of order and gaps, and recognises a new ride (stamps jumping back by more than a
threshold). The batch paths look ahead instead (:func:`split_rides`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .iir import first_order

#: Stamps straying from their grid slots by at most this fraction of a period (99th
#: percentile) are the grid: taken as they are.
REGULAR_TOLERANCE = 0.01
#: The stamps' offset from the grid may change this many times more over :data:`WANDER_LAG`
#: samples than over a few (its jitter) and they are still a jittered grid (1 to 1.2 for any
#: latency tried, 8 for a random walk away from the grid); beyond, the sampling is irregular.
WANDER_LIMIT = 2.5
#: Lag, in samples, over which the wander is measured.
WANDER_LAG = 1024
#: A wander below this (periods) is a grid, whatever its jitter.
REGULAR_WANDER = 0.05
#: A gap spans more than this many sample periods from one sample to the next (1.5: one
#: missing sample is a gap).
GAP_FACTOR = 1.5
#: Samples each side of the running median of the grid offset (a burst or a late stamp
#: shorter than this moves nothing).
LEVEL_HALF_WINDOW = 12
#: The running median must move this many periods past its last count to count a slot missing.
STEP_UP = 0.7
#: Time constant, in samples, of the grid phase that follows a slow drift of the sensor's
#: clock against the recorder's.
PHASE_SAMPLES = 256
#: Samples of the record's start whose phase coherence gives the first estimate of the rate.
COARSE_SAMPLES = 1024
#: A live stream's slots are decided this many at a time (at most this many more samples late).
LIVE_BATCH = 16
#: Digits the estimated rate is given to (finer than any clock here).
RATE_DIGITS = 9


def _rounded(fs: float) -> float:
    return float(f'{fs:.{RATE_DIGITS}g}')


@dataclasses.dataclass(frozen=True)
class Grid:
    """Stamps on a uniform grid: ``t = t0 + slots / fs + jitter``.

    ``slots`` (int64, strictly increasing from 0) are the samples' grid positions; the
    missing ones are dropouts. ``jitter`` and ``jitter_max`` are the r.m.s. and the 99th
    percentile of the stamps' deviation from their slots (about the median deviation), and
    ``wander`` its median change over :data:`WANDER_LAG` samples, all in sample periods;
    ``regular`` is True when the stamps are a (possibly jittered) grid (a stationary
    deviation: module docstring); ``coherence`` the phase coherence of the stamps at ``fs`` (1 for a
    clean grid, 0 for no grid); ``method`` how ``fs`` was found ('grid fit' or 'given').
    """

    fs: float
    t0: float
    slots: np.ndarray
    jitter: float
    jitter_max: float
    wander: float
    regular: bool
    coherence: float
    method: str

    @property
    def missing(self) -> np.ndarray:
        """Missing slots in each step (n - 1,)."""
        return np.diff(self.slots) - 1

    @property
    def uniform(self) -> bool:
        """The stamps are the grid (within :data:`REGULAR_TOLERANCE`)."""
        return self.regular and self.jitter_max <= REGULAR_TOLERANCE


def _coherence(t, f) -> np.ndarray:
    """Complex mean of exp(2 pi i f t) over the stamps t (s, from 0) for each frequency f."""
    out = np.empty(f.size, dtype=complex)
    for lo in range(0, f.size, 64):
        ph = 2 * np.pi * np.outer(f[lo:lo + 64], t)
        out[lo:lo + 64] = np.cos(ph).mean(axis=1) + 1j * np.sin(ph).mean(axis=1)
    return out


def _coarse_rate(t) -> tuple[float, float]:
    """(rate, coherence) from the first :data:`COARSE_SAMPLES` stamps (s, increasing).

    The lowest peak of their phase coherence within 0.5 of the highest, above 0.98 count/span (dropouts
    only raise the rate above it) and below 2.5 count/span.

    The coherence is the spectrum of the spike train of the stamps: binned at 1/20 of the
    shortest period searched and transformed, then refined on the exact stamps.
    """
    def layout(m):
        """(stamps from 0, lowest and highest rate searched, bin width, bins) of the first m."""
        tt = t[:m] - t[0]
        f_cs = (m - 1) / float(tt[-1])
        dtau = 1.0 / (20.0 * 2.5 * f_cs)
        return tt, 0.98 * f_cs, 2.5 * f_cs, dtau, int(float(tt[-1]) / dtau) + 1

    m = min(t.size, COARSE_SAMPLES)
    tt, lo, hi, dtau, bins = layout(m)
    while bins > 1 << 18 and m > 64:          # a long gap early on: fewer stamps
        m //= 2
        tt, lo, hi, dtau, bins = layout(m)
    if m < 16 or bins > 1 << 18:
        return (t.size - 1) / float(t[-1] - t[0]), math.nan
    train = np.bincount(np.minimum((tt / dtau + 0.5).astype(np.int64), bins - 1), minlength=bins)
    nfft = 1 << int(math.ceil(math.log2(4 * bins)))
    spectrum = np.abs(np.fft.rfft(train, nfft)) / m
    f = np.fft.rfftfreq(nfft, dtau)
    inside = np.flatnonzero((f >= lo) & (f <= hi))
    c = spectrum[inside]
    peak = float(c.max())
    i = int(np.flatnonzero(c >= 0.5 * peak)[0])
    while i + 1 < c.size and c[i + 1] >= c[i]:
        i += 1
    f0, df = float(f[inside[i]]), float(f[1] - f[0])
    # refine on the exact stamps: three points and a parabola, twice
    for step in (df, df / 4):
        grid = f0 + step * np.array([-1.0, 0.0, 1.0])
        y = np.abs(_coherence(tt, grid))
        j = int(np.argmax(y))
        if j != 1:
            f0 = float(grid[j])
            continue
        den = y[0] - 2 * y[1] + y[2]
        if den < 0:
            f0 += 0.5 * float((y[0] - y[2]) / den) * step
    return f0, float(np.abs(_coherence(tt, np.array([f0])))[0])


class SlotCounter:
    """The grid slots of a stream of stamps (s, increasing) at a known rate, block by block.

    The offset of each stamp from the grid, r = t fs - index (periods), is smoothed by a
    running median over 2 h + 1 samples (h = :data:`LEVEL_HALF_WINDOW`: a late, early or
    bunched stamp moves it by nothing) and read against a slowly following phase (an
    exponential mean of exp(2 pi i r) over :data:`PHASE_SAMPLES`, unwrapped: a clock drift
    moves it, a dropout, a whole number of periods, does not); the rounded difference,
    never decreasing, is the number of slots missing so far. A sample's slot is decided once
    h later samples are in (:meth:`flush` decides the rest at the end, as the batch does).
    ``history`` keeps every decided slot (``slots``, ``levels``; a live stream needs only the
    last); ``batch`` decides that many at a time at least (less work per message, the same
    slots).
    """

    def __init__(self, fs: float, half_window: int = LEVEL_HALF_WINDOW, history: bool = True, batch: int = 1):
        self.fs, self.h = float(fs), int(half_window)
        self.history, self.batch = bool(history), max(int(batch), 1)
        self._t0: float | None = None
        self._r = np.empty(0)            # offsets of the samples not yet decided, with h before
        self._undecided = 0              # how many of them at the end are undecided
        self._n = 0                      # samples pushed
        self._z: complex | None = None   # exponential mean of exp(2 pi i level)
        self._phase: float | None = None  # unwrapped phase of it, periods
        self._missing = 0                # slots missing so far (never decreasing)
        self._decided = 0                # samples whose slot is decided
        self.slots = np.empty(0, dtype=np.int64)      # decided slots, in order
        self.levels = np.empty(0)        # the smoothed offset of each decided sample, periods

    def push(self, t) -> np.ndarray:
        """Add stamps; returns the slots decided by them (of earlier samples, h behind)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if not t.size:
            return np.empty(0, dtype=np.int64)
        if self._t0 is None:
            self._t0 = float(t[0])
        r = (t - self._t0) * self.fs - np.arange(self._n, self._n + t.size)
        self._n += t.size
        if self._r.size == 0:
            r = np.concatenate((np.full(self.h, r[0]), r))          # the start held since -inf
        self._r = np.concatenate((self._r, r))
        self._undecided += t.size
        ready = self._undecided - self.h
        return self._decide(ready if ready >= self.batch else 0)

    def flush(self) -> np.ndarray:
        """Decide the last samples (the end held, as the start is)."""
        if not self._undecided:
            return np.empty(0, dtype=np.int64)
        self._r = np.concatenate((self._r, np.full(self.h, self._r[-1])))
        self._undecided += self.h
        return self._decide(self._undecided - self.h)

    def _decide(self, count: int) -> np.ndarray:
        if count <= 0:
            return np.empty(0, dtype=np.int64)
        w = 2 * self.h + 1
        first = self._r.size - self._undecided - self.h        # window start of the first undecided
        windows = np.lib.stride_tricks.sliding_window_view(self._r[first:first + count + w - 1], w)
        level = np.median(windows, axis=1)
        beta = 1.0 - 1.0 / PHASE_SAMPLES
        u = np.exp(2j * np.pi * level)
        if self._z is None or self._phase is None:        # both set together, on the first push
            self._z, self._phase = complex(u[0]), float(level[0])
        z, _ = first_order(1.0 - beta, beta, u, beta * self._z)
        self._z = complex(z[-1])
        angle = np.angle(z) / (2 * np.pi)
        # unwrap against the last phase: steps of the wrapped angle are below half a period
        steps = np.diff(np.concatenate(([self._phase], angle)))
        steps -= np.round(steps)
        phase = self._phase + np.cumsum(steps)
        self._phase = float(phase[-1])
        # a slot more once the offset is 0.7 period past the last count (not 0.5: the median
        # of a few heavily jittered stamps strays that far, a dropout moves it a whole period)
        missing = np.maximum.accumulate(np.maximum(np.floor(level - phase + 1.0 - STEP_UP).astype(np.int64),
                                                   self._missing))
        self._missing = int(missing[-1])
        index = np.arange(self._decided, self._decided + count)
        self._decided += count
        slots = index + missing
        if self.history:
            self.slots = np.concatenate((self.slots, slots))
            self.levels = np.concatenate((self.levels, level))
        self._undecided -= count
        self._r = self._r[-(self._undecided + 2 * self.h):]
        return slots


def fit_grid(t, fs: float | None = None) -> Grid:
    """Return the uniform grid of stamps ``t`` (s, strictly increasing, at least 2).

    The rate (given, or from the whole record: see the module docstring), the slots and the jitter.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError('a grid needs at least 2 strictly increasing stamps')
    n = t.size
    given = fs is not None
    if fs is not None:
        f0, coherence = float(fs), math.nan
    elif n < 16:
        f0, coherence = (n - 1) / float(t[-1] - t[0]), math.nan
    else:
        f0, coherence = _coarse_rate(t)
    T = 1.0 / f0
    for _ in range(1 if given else 3):
        counter = SlotCounter(1.0 / T)
        counter.push(t)
        counter.flush()
        k = counter.slots
        if given:
            break
        kc = k - k.mean()
        T_new = float(kc @ (t - t.mean()) / (kc @ kc))
        converged = abs(T_new / T - 1.0) < 1e-12
        T = T_new
        if converged:
            break
    t0 = float(t.mean() - T * k.mean())
    e = (t - (t0 + k * T)) / T
    e -= np.median(e)
    wander, spread = _wander(e)
    jitter_max = float(np.quantile(np.abs(e), 0.99)) if n > 2 else float(np.max(np.abs(e)))
    if not given:
        coherence = float(np.abs(_coherence(t[:min(n, 1 << 16)] - t[0], np.array([1.0 / T])))[0])
    fs_out = float(fs) if fs is not None else _rounded(1.0 / T)
    regular = wander <= max(WANDER_LIMIT * spread, REGULAR_WANDER)
    return Grid(fs=fs_out, t0=t0, slots=k, jitter=float(np.sqrt(np.mean(e * e))), jitter_max=jitter_max,
                wander=wander, regular=regular, coherence=coherence,
                method='given' if given else 'grid fit')


def _wander(e) -> tuple[float, float]:
    """(wander, jitter spread), periods.

    The median change of the deviations ``e`` from the grid over :data:`WANDER_LAG` samples, and over a
    few. A jittered grid's deviations are stationary (the two agree, whatever the latency: bursts, late
    stamps, a slot misjudged here and there); stamps that random-walk away from any grid (irregular
    sampling) wander as the square root of the lag.
    """
    n = e.size
    long = min(WANDER_LAG, n // 4)
    short = min(16, long // 4)
    if short < 1:
        return 0.0, 0.0
    return (float(np.median(np.abs(e[long:] - e[:-long]))), float(np.median(np.abs(e[short:] - e[:-short]))))


def _running_median(x, h: int) -> np.ndarray:
    """Centred running median over 2 h + 1 samples, the ends held."""
    x = np.asarray(x, dtype=float)
    padded = np.concatenate((np.full(h, x[0]), x, np.full(h, x[-1])))
    return np.median(np.lib.stride_tricks.sliding_window_view(padded, 2 * h + 1), axis=1)


def estimate_rate(t) -> float:
    """Sample rate (Hz, :data:`RATE_DIGITS` significant digits) of stamps ``t`` (s).

    The rate of their grid (:func:`fit_grid`); steps that do not advance are ignored.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    t = t[np.concatenate(([True], np.diff(t) > 0))] if t.size else t
    t = t[np.concatenate(([True], t[1:] > np.maximum.accumulate(t)[:-1]))] if t.size else t
    if t.size < 2:
        raise ValueError('cannot tell the sample rate: the stamps do not advance')
    return fit_grid(t).fs


def rate_from_steps(dt) -> float:
    """Sample rate (Hz) from stamp steps (s): :func:`estimate_rate` of the stamps they make."""
    dt = np.asarray(dt, dtype=float).reshape(-1)
    dt = dt[dt > 0]
    if dt.size == 0:
        raise ValueError('cannot tell the sample rate: the stamps do not advance')
    return estimate_rate(np.concatenate(([0.0], np.cumsum(dt))))


# -- live streams ------------------------------------------------------------------------------

@dataclasses.dataclass
class StampCounts:
    """What a stamp filter dropped and found: the counts of the ``stamps`` block."""

    duplicates: int = 0          # same stamp as the sample before, dropped
    out_of_order: int = 0        # stamp before the sample before (within the restart threshold), dropped
    gaps: int = 0                # runs of missing grid slots (GAP_FACTOR)
    gap_time_s: float = 0.0      # time missing in those gaps
    longest_gap_s: float = 0.0   # the longest of them

    def as_dict(self) -> dict:
        """Return the counts as JSON keys."""
        return dataclasses.asdict(self)


class StampFilter:
    """Accept samples with increasing stamps at ``fs`` (Hz).

    Count duplicates, samples out of order and gaps (runs of missing slots of the grid,
    :class:`SlotCounter`: decided :data:`LEVEL_HALF_WINDOW` samples later, :data:`LIVE_BATCH` at a
    time); stamps going back by more than ``restart_threshold_s`` start a new ride.
    """

    def __init__(self, fs: float, gap_factor: float = GAP_FACTOR, restart_threshold_s: float = 1.0):
        self.fs, self.gap_factor, self.restart_threshold_s = float(fs), float(gap_factor), float(restart_threshold_s)
        self.counts = StampCounts()
        self.last_t: float | None = None
        self._slots = SlotCounter(self.fs, history=False, batch=LIVE_BATCH)
        self._last_slot: int | None = None

    def push(self, t) -> tuple[np.ndarray, int | None]:
        """Filter a block of stamps.

        Indices of the accepted samples of ``t`` (s), and the index where a new ride starts
        (None if none does; the samples before it belong to the old ride).
        """
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return np.empty(0, dtype=int), None
        prev = np.concatenate(([self.last_t if self.last_t is not None else -np.inf], t[:-1]))
        if np.all(t > prev):
            # the common case, vectorised: everything moves forward
            self.last_t = float(t[-1])
            self._count(self._slots.push(t))
            return np.arange(t.size), None
        kept: list[int] = []
        restart: int | None = None
        for i, ti in enumerate(t.tolist()):
            if self.last_t is not None and ti <= self.last_t:
                if self.last_t - ti > self.restart_threshold_s:
                    restart = i
                    break
                if ti == self.last_t:
                    self.counts.duplicates += 1
                else:
                    self.counts.out_of_order += 1
                continue
            kept.append(i)
            self.last_t = ti
        keep = np.asarray(kept, dtype=int)
        self._count(self._slots.push(t[keep]))
        return keep, restart

    def _count(self, slots: np.ndarray):
        if not slots.size:
            return
        seq = slots if self._last_slot is None else np.concatenate(([self._last_slot], slots))
        self._last_slot = int(slots[-1])
        missing = np.diff(seq) - 1
        gaps = missing[missing + 1 > self.gap_factor]
        if gaps.size:
            self.counts.gaps += int(gaps.size)
            self.counts.gap_time_s += float(gaps.sum()) / self.fs
            self.counts.longest_gap_s = max(self.counts.longest_gap_s, float(gaps.max()) / self.fs)


class RateEstimator:
    """The sample rate of a live stream from its stamps, over a sliding window.

    A live IMU's stamps jitter (a driver stamping when it reads, a publisher waking late) and
    arrive in bursts; the first few say little. The estimate is the grid rate
    (:func:`fit_grid`) of the first ``window`` + 1 stamps once that many are in, whatever the
    blocks they came in (``fs`` is None before); :meth:`changed`, checked once a window on the
    last ``window`` + 1, says when a full window since the
    estimate disagrees with it by more than ``tolerance`` (relative), i.e. the rate really
    changed (a driver reconfigured from 200 to 100 Hz), not one burst or the jitter.
    """

    def __init__(self, window: int = 200, tolerance: float = 0.05):
        if int(window) < 4:
            raise ValueError(f'the rate window needs at least 4 steps, got {window!r}')
        self.window, self.tolerance = int(window), float(tolerance)
        self._t = np.empty(0)
        self.fs: float | None = None
        self.grid: Grid | None = None         # the grid of the window at the last estimate
        self._since = 0                       # steps pushed since the last estimate or check

    def push(self, t) -> None:
        """Add stamps (s, in order; duplicates and steps back are ignored)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if not t.size:
            return
        last = self._t[-1] if self._t.size else -np.inf
        t = t[t > np.maximum.accumulate(np.concatenate(([last], t)))[:-1]]
        if not t.size:
            return
        self._t = np.concatenate((self._t, t))
        self._since += t.size
        if self.fs is None and self._t.size > self.window:
            # the first window + 1 stamps, however they arrived in blocks: the same estimate
            self._t = self._t[:self.window + 1]
            self.fs, self._since = self.current(), 0
            self._t = np.concatenate((self._t, t))[-(self.window + 1):]
        self._t = self._t[-(self.window + 1):]

    @property
    def stamps(self) -> np.ndarray:
        """The stamps of the window (s)."""
        return self._t.copy()

    def current(self) -> float:
        """Return the rate of the last window now, Hz."""
        self.grid = fit_grid(self._t)
        return self.grid.fs

    def changed(self) -> bool:
        """Tell whether the rate has changed.

        True once a whole window since the estimate gives a rate off by more than the
        tolerance, and the window's later half agrees with it (the window is past the change,
        not straddling it); then ``fs`` takes the new rate.
        """
        if self.fs is None or self._since < self.window:
            return False
        self._since = 0
        t = self._t
        if abs((t.size - 1) / float(t[-1] - t[0]) / self.fs - 1.0) <= 0.5 * self.tolerance:
            return False                  # count/span agrees: no grid fit needed (jitter barely moves it)
        now = self.current()
        if abs(now / self.fs - 1.0) <= self.tolerance:
            return False
        if abs(fit_grid(self._t[self._t.size // 2:]).fs / now - 1.0) > self.tolerance:
            return False
        self.fs = now
        return True
