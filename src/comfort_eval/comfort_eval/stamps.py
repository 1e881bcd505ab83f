"""Time stamps of a live or played-back signal: duplicates, out-of-order samples and gaps.

A stream evaluator needs samples in time order at a fixed rate. Live data are not always
that: a duplicated message, one overtaken in transit, a dropped run. :class:`StampFilter`
keeps the samples whose stamps move forward, counts what it drops and the gaps it sees, and
recognises a new ride (stamps jumping back by more than a threshold, as when a road or a bag
restarts). Gaps are counted and reported; the samples after a gap are evaluated as if
contiguous (nothing is invented to fill them).
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class StampCounts:
    duplicates: int = 0          # same stamp as the sample before, dropped
    out_of_order: int = 0        # stamp before the sample before (within the restart threshold), dropped
    gaps: int = 0                # steps longer than gap_factor sample periods
    gap_time_s: float = 0.0      # time missing in those gaps

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


class StampFilter:
    """Accept samples with increasing stamps; ``fs`` (Hz) sets what counts as a gap."""

    def __init__(self, fs: float, gap_factor: float = 1.5, restart_threshold_s: float = 1.0):
        self.fs, self.gap_factor, self.restart_threshold_s = float(fs), float(gap_factor), float(restart_threshold_s)
        self.counts = StampCounts()
        self.last_t: float | None = None

    def push(self, t) -> tuple[np.ndarray, int | None]:
        """Indices of the accepted samples of ``t`` (s), and the index where a new ride starts
        (None if none does; the samples before it belong to the old ride)."""
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return np.empty(0, dtype=int), None
        prev = np.concatenate(([self.last_t if self.last_t is not None else -np.inf], t[:-1]))
        if np.all(t > prev):
            # the common case, vectorised: everything moves forward
            self._count_gaps(np.diff(np.concatenate(([t[0]] if self.last_t is None else [self.last_t], t))))
            self.last_t = float(t[-1])
            return np.arange(t.size), None
        keep, restart = [], None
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
            if self.last_t is not None:
                self._count_gaps(np.array([ti - self.last_t]))
            keep.append(i)
            self.last_t = ti
        return np.asarray(keep, dtype=int), restart

    def _count_gaps(self, dt):
        period = 1.0 / self.fs
        long = dt > self.gap_factor * period
        if np.any(long):
            self.counts.gaps += int(np.count_nonzero(long))
            self.counts.gap_time_s += float(np.sum(dt[long] - period))


def rate_from_steps(dt) -> float:
    """Sample rate (Hz) from positive stamp steps (s), to 6 significant digits.

    The median step tells the period roughly; the rate is 1 / the mean of the steps shorter than
    1.9 times it. The mean of consecutive steps telescopes: the jitter of the stamps in between
    cancels (a driver stamping with +-2 ms of jitter on a 5 ms period gives the rate within 0.4 %
    over 200 steps, where the median alone is off by 3 % typically). The steps left out are gaps
    (two periods or more: dropped samples). Clean stamps give the exact rate (200 Hz gives 200).
    """
    dt = np.asarray(dt, dtype=float)
    dt = dt[dt > 0]
    if dt.size == 0:
        raise ValueError('cannot tell the sample rate: the stamps do not advance')
    core = dt[dt < 1.9 * float(np.median(dt))]
    return float(f'{1.0 / float(np.mean(core)):.6g}')


def estimate_rate(t) -> float:
    """Sample rate (Hz) from stamps (s): :func:`rate_from_steps` of their steps."""
    return rate_from_steps(np.diff(np.asarray(t, dtype=float)))


class RateEstimator:
    """The sample rate of a live stream from its stamps, over a sliding window of steps.

    A live IMU's stamps jitter (a driver stamping when it reads, a publisher waking late) and
    arrive in bursts; the first few steps say little. The estimate is :func:`rate_from_steps` of
    the last ``window`` positive steps once that many are in (``fs`` is None before);
    :meth:`changed` says when a full window since the estimate disagrees with it by more than
    ``tolerance`` (relative), i.e. the rate really changed (a driver reconfigured from 200 to
    100 Hz), not one burst or the jitter (which moves a 200-step estimate by well under 1 %).
    """

    def __init__(self, window: int = 200, tolerance: float = 0.05):
        if int(window) < 4:
            raise ValueError(f'the rate window needs at least 4 steps, got {window!r}')
        self.window, self.tolerance = int(window), float(tolerance)
        self._steps = np.empty(0)
        self._last = None
        self.fs: float | None = None
        self._since = 0                      # steps pushed since the estimate was set

    def push(self, t) -> None:
        """Add stamps (s, in order; duplicates and steps back are ignored)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        if not t.size:
            return
        seq = t if self._last is None else np.concatenate(([self._last], t))
        steps = np.diff(seq)
        steps = steps[steps > 0]
        self._last = float(max(t[-1], self._last if self._last is not None else -np.inf))
        if steps.size:
            self._steps = np.concatenate((self._steps, steps))[-self.window:]
            self._since += steps.size
        if self.fs is None and self._steps.size >= self.window:
            self.fs, self._since = self.current(), 0

    def current(self) -> float:
        """The rate of the last window now, Hz (6 significant digits)."""
        return rate_from_steps(self._steps)

    def changed(self) -> bool:
        """True once a whole window since the estimate gives a rate off by more than the
        tolerance, and the window's later half agrees with it (the window is past the change,
        not straddling it); then ``fs`` takes the new rate."""
        if self.fs is None or self._since < self.window:
            return False
        now = self.current()
        if abs(now / self.fs - 1.0) <= self.tolerance:
            return False
        if abs(rate_from_steps(self._steps[self._steps.size // 2:]) / now - 1.0) > self.tolerance:
            return False
        self.fs, self._since = now, 0
        return True
