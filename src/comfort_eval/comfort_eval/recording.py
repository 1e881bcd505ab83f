"""A recorded signal made ready for evaluation: rides, order, rate, gaps and resampling.

The one policy for every record read from a file (a bag's Imu topic, an acceleration CSV, the
drives of ``validate`` and ``identify``); the live node applies the same rate and gap policy
(:mod:`comfort_eval.timebase`) to a stream.

* **Rides.** Stamps that jump back by more than ``restart_threshold_s``, or that go back and
  stay back over time the ride already covered (a road or a vehicle restarted, a bag that
  holds two recordings), start a new ride (:func:`split_rides`). Every ride is evaluated on
  its own; the longest one is the record's result and the others are named, with the
  seconds left out.
* **Order.** Within a ride, samples are taken in stamp order: a sample that arrived late is
  put in its place, unless another sample already holds its slot (then it is dropped);
  samples with a stamp already seen are dropped. Both are counted.
* **Rate and gaps** (:func:`comfort_eval.timebase.fit_grid`): the rate of the stamps' uniform
  grid over the whole ride; gaps are runs of missing slots, read across (nothing is filled
  in); ``duration_s + gap_time_s`` is the span of the stamps plus one period.
* **Resampling.** Stamps within 1 % of a period of their grid are taken as they are. Stamps
  that jitter about a grid (a sensor sampling on its own clock, stamped on receipt) give each
  sample its slot: the stamps' jitter is not the signal's. Stamps that are no grid at all (a
  phone's sensor events, steps of 1 to 121 ms) are resampled at their mean rate by a cubic
  spline through the stamps, within the runs between gaps.

Every decision is a line in the ride's ``warnings`` with its figures.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .timebase import GAP_FACTOR, WANDER_LAG, Grid, fit_grid

#: Time bases of a recorded topic: header stamps (log times when there are none), or either.
TIMINGS = ('auto', 'header', 'log')
#: Stamps going back further than this (s) start a new ride at once.
RESTART_THRESHOLD_S = 1.0
#: Samples after a step back that must stay back (and advance) for it to be a new ride.
REWIND_RUN = 3
#: Irregular stamps: a step longer than this many median steps is a gap (no interpolation
#: across it).
IRREGULAR_GAP_FACTOR = 3.0
#: Two samples nearer than this fraction of a period hold one slot: a late one of them goes.
SAME_SLOT = 0.25


@dataclasses.dataclass
class RideSeries:
    """One ride of a record on a uniform grid.

    ``values`` (n, k) at ``fs`` Hz, sample i at ``times[i]`` (s; the grid jumps at gaps).

    ``source`` are the input indices of the samples taken (in stamp order), ``t`` their
    stamps; ``stamps`` the counts and decisions (the ``stamps`` JSON block), ``warnings``
    their lines.
    """

    number: int
    source: np.ndarray
    t: np.ndarray
    fs: float
    t0: float
    values: np.ndarray
    times: np.ndarray            # the time of each uniform sample (the stamps' time base), s
    grid: Grid | None
    stamps: dict
    warnings: list

    @property
    def samples(self) -> int:
        """Samples of the ride on its grid."""
        return int(self.values.shape[0])

    @property
    def duration_s(self) -> float:
        """Duration of the ride on its grid, s."""
        return self.samples / self.fs


@dataclasses.dataclass
class Record:
    """Every ride of a record, and which one is its result (the longest)."""

    rides: list
    chosen: int
    warnings: list

    @property
    def ride(self) -> RideSeries:
        """The ride evaluated (the longest)."""
        return self.rides[self.chosen]


def _rewinds(seg: np.ndarray, b: int, latest: float, threshold: float) -> bool:
    """Whether the step back at ``seg[b]`` (below the ride's ``latest`` stamp) starts a new ride.

    It goes back more than ``threshold``, or it stays back for :data:`REWIND_RUN` samples over time the
    ride already covered (a restart, not a late sample filling a hole).
    """
    tb = float(seg[b])
    if latest - tb > threshold:
        return True
    after = seg[b:b + REWIND_RUN]
    if after.size < 2 or not (np.all(after < latest) and np.all(np.diff(after) > 0)):
        return False
    recent = seg[max(0, b - 64):b]
    steps = np.diff(recent)
    steps = steps[steps > 0]
    if not steps.size:
        return False
    rate = 1.0 / float(np.median(steps))
    expected = (latest - tb) * rate
    lookback = seg[max(0, b - int(2 * expected) - 16):b]
    covered = int(np.count_nonzero((lookback >= tb) & (lookback < latest)))
    return expected >= 2 and covered >= 0.5 * expected


def split_rides(t, restart_threshold_s: float = RESTART_THRESHOLD_S) -> list[np.ndarray]:
    """Return the rides of stamps ``t`` (s, in arrival order).

    Index arrays (arrival order) of consecutive samples, split where the stamps start over
    (:func:`_rewinds`).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    rides, start = [], 0
    while start < t.size:
        seg = t[start:]
        latest = np.maximum.accumulate(seg)
        end = seg.size
        for b in (np.flatnonzero(seg[1:] < latest[:-1]) + 1).tolist():
            if _rewinds(seg, b, float(latest[b - 1]), restart_threshold_s):
                end = b
                break
        rides.append(start + np.arange(end))
        start += end
    return rides


def _ordered(t: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, dict]:
    """Return one ride's samples in stamp order, with the counts of those dropped.

    The samples ``idx`` of one ride in stamp order, duplicates and late samples that find
    their slot taken dropped; with the counts.
    """
    ts = t[idx]
    late = np.concatenate(([False], ts[1:] < np.maximum.accumulate(ts)[:-1]))
    order = np.argsort(ts, kind='stable')
    ts, idx, late = ts[order], idx[order], late[order]
    dup = np.concatenate(([False], np.diff(ts) == 0))
    counts = {'duplicates': int(np.count_nonzero(dup)), 'out_of_order': int(np.count_nonzero(late & ~dup))}
    ts, idx, late = ts[~dup], idx[~dup], late[~dup]
    dropped = np.zeros(ts.size, dtype=bool)
    if np.any(late) and ts.size > 2:
        step = float(np.median(np.diff(ts)))
        close = np.flatnonzero(np.diff(ts) < SAME_SLOT * step)
        dropped[close[late[close]]] = True
        dropped[close[late[close + 1] & ~late[close]] + 1] = True
    counts['out_of_order_dropped'] = int(np.count_nonzero(dropped))
    return idx[~dropped], counts


def _cubic(ts: np.ndarray, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Return the cubic spline through the samples at other times.

    The cubic spline (not-a-knot) through the samples (ts, x (n, k)) at times ``tau`` (within
    [ts[0], ts[-1]]); a straight line through fewer than 4. (A phone at 17 Hz with steps up to
    121 ms keeps 2.5 Hz within 1 % so, a local cubic through 4 stamps loses 2 %.)
    """
    if ts.size < 4:
        return np.column_stack([np.interp(tau, ts, x[:, j]) for j in range(x.shape[1])])
    import scipy.interpolate
    return scipy.interpolate.make_interp_spline(ts, x, k=3, axis=0)(tau)


def _resample_irregular(ts: np.ndarray, x: np.ndarray):
    """(fs, values, their times, gap steps (index, length s)) of irregular samples.

    Gaps are steps beyond :data:`IRREGULAR_GAP_FACTOR` median steps; the rate is the mean rate of the
    runs between them; each run is interpolated on its own grid, the runs concatenated.
    """
    dt = np.diff(ts)
    median = float(np.median(dt))
    gap_steps = np.flatnonzero(dt > IRREGULAR_GAP_FACTOR * median)
    covered = float(ts[-1] - ts[0]) - float(dt[gap_steps].sum())
    fs = float(f'{(ts.size - 1 - gap_steps.size) / covered:.6g}')
    bounds = np.concatenate(([0], gap_steps + 1, [ts.size]))
    parts, times = [], []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        run = ts[lo:hi]
        count = int(np.floor((run[-1] - run[0]) * fs + 1e-9)) + 1
        tau = run[0] + np.arange(count) / fs
        parts.append(_cubic(run, x[lo:hi], tau) if run.size > 1 else x[lo:hi].copy())
        times.append(tau)
    return fs, np.concatenate(parts), np.concatenate(times), [(int(i), float(dt[i])) for i in gap_steps]


def _ms(seconds: float) -> str:
    return f'{1e3 * seconds:.3g} ms'


#: How gaps are handled: read across (evaluation: nothing filled in), or bridged by the reader
#: (``validate``/``identify``: the drive's time runs on, the road position needs it).
GAP_POLICIES = {'read across': 'read across (the samples after a gap follow those before it, nothing is filled '
                               'in; the gap time is not in duration_s)',
                'bridged': 'bridged by linear interpolation (the drive\'s time runs on: the road position needs '
                           'it)'}


def condition_ride(t, values, number: int = 1, fs: float | None = None, what: str = 'the record',
                   source=None, counts: dict | None = None, gaps: str = 'read across') -> RideSeries:
    """Condition one ride's samples onto a uniform grid.

    One ride's samples (stamps ``t`` s, increasing; ``values`` (n, k)) on a uniform grid,
    with the ``stamps`` block and the warnings (module docstring; ``gaps``: the
    :data:`GAP_POLICIES` line the reader applies).
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(values, dtype=float).reshape(t.size, -1)
    source = np.arange(t.size) if source is None else np.asarray(source)
    counts = dict(counts or {'duplicates': 0, 'out_of_order': 0, 'out_of_order_dropped': 0})
    notes = []
    if t.size < 2:
        raise ValueError(f'{what}: {t.size} sample(s) in the ride: need at least 2')
    grid = fit_grid(t, fs)
    span = float(t[-1] - t[0])
    count_span = (t.size - 1) / span
    if grid.regular:
        rate, out = grid.fs, x
        missing = grid.missing
        method = 'none' if grid.uniform else 'grid'
        times = t if method == 'none' else grid.t0 + grid.slots / rate
        steps = np.flatnonzero(missing + 1 > GAP_FACTOR)
        holes = [(int(i), float((missing[i] + 1) / rate)) for i in steps]
        gap_time = float(missing[steps].sum()) / rate
        if method == 'grid':
            notes.append(f'{what}: the stamps jitter by {100 * grid.jitter:.3g} % of the sample period r.m.s. '
                         f'({100 * grid.jitter_max:.3g} % at the 99th percentile) about a uniform {rate:.6g} Hz '
                         'grid (stamped on receipt?): resampled onto that grid, each sample at its slot '
                         '(the stamps\' jitter is not the signal\'s)')
    else:
        rate, out, times, holes = _resample_irregular(t, x)
        gap_time = float(sum(length - 1.0 / rate for _, length in holes))
        method = 'cubic'
        dt = np.diff(t)
        notes.append(f'{what}: the stamps are not on a uniform grid (steps of {_ms(dt.min())} to '
                     f'{_ms(dt.max())}, median {_ms(float(np.median(dt)))}; their offset from the best grid '
                     f'drifts by {grid.wander:.3g} periods over {min(WANDER_LAG, t.size // 4)} samples): '
                     f'resampled onto a uniform {rate:.6g} Hz grid (their mean '
                     'rate between gaps) by a cubic spline through the stamps')
    if grid.regular and abs(rate / count_span - 1.0) > 0.005:
        notes.append(f'{what}: {rate:.6g} Hz from the grid of the whole ride; count/span gives '
                     f'{count_span:.6g} Hz: the difference is the {gap_time:.3f} s of gaps')
    if holes:
        longest = max(holes, key=lambda g: g[1])
        notes.append(f'{what}: {len(holes)} gap{"s" if len(holes) > 1 else ""} ({gap_time:.3f} s in all, '
                     f'{100 * gap_time / (span + 1 / rate):.3g} % of the span; the longest {longest[1]:.3f} s '
                     f'after t = {t[longest[0]]:.3f} s): {GAP_POLICIES[gaps]}')
    if counts['duplicates']:
        notes.append(f'{what}: {counts["duplicates"]} samples repeat a stamp already seen: dropped')
    if counts['out_of_order']:
        kept = counts['out_of_order'] - counts['out_of_order_dropped']
        notes.append(f'{what}: {counts["out_of_order"]} samples arrived out of order: {kept} put in place by '
                     f'their stamps, {counts["out_of_order_dropped"]} dropped (their slot already held)')
    stamps = {
        'duplicates': counts['duplicates'], 'out_of_order': counts['out_of_order'],
        'out_of_order_dropped': counts['out_of_order_dropped'],
        'gaps': len(holes), 'gap_time_s': gap_time, 'longest_gap_s': max((g[1] for g in holes), default=0.0),
        'first_s': float(t[0]), 'last_s': float(t[-1]), 'span_s': span + 1.0 / rate,
        'rate_method': grid.method if grid.regular else 'mean rate',
        'count_span_hz': count_span, 'jitter': grid.jitter, 'jitter_max': grid.jitter_max,
        'grid_coherence': grid.coherence, 'resampled': method != 'none', 'resample_method': method,
    }
    return RideSeries(number, source, t, rate, float(times[0]), out, times, grid, stamps, notes)


def condition(t, values, fs: float | None = None, what: str = 'the record',
              restart_threshold_s: float = RESTART_THRESHOLD_S, min_samples: int = 2,
              gaps: str = 'read across') -> Record:
    """Condition every ride of a record onto a uniform grid.

    Every ride of a record (stamps ``t`` s in arrival order, ``values`` (n, k)) on a uniform
    grid (:func:`condition_ride`), the longest chosen; rides of fewer than ``min_samples``
    samples after ordering are named but not conditioned.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(values, dtype=float).reshape(t.size, -1)
    rides, short = [], []
    for number, idx in enumerate(split_rides(t, restart_threshold_s), 1):
        keep, counts = _ordered(t, idx)
        if keep.size < max(min_samples, 2):
            short.append((number, idx.size))
            continue
        rides.append(condition_ride(t[keep], x[keep], number, fs, what, keep, counts, gaps))
    total = len(rides) + len(short)
    if not rides:
        raise ValueError(f'{what}: no ride of at least {max(min_samples, 2)} samples in the record')
    chosen = max(range(len(rides)), key=lambda i: rides[i].duration_s)
    notes = []
    if total > 1:
        r = rides[chosen]
        others = [o for o in rides if o is not r]
        left = sum(o.duration_s for o in others)
        named = ', '.join(f'{o.number} ({o.duration_s:.3g} s)' for o in others[:8])
        more = f' and {len(others) - 8} more' if len(others) > 8 else ''
        tiny = f'; {len(short)} too short to evaluate ({sum(n for _, n in short)} samples)' if short else ''
        notes.append(f'{what}: the stamps start over {total - 1} time{"s" if total > 2 else ""}: {total} rides; '
                     f'ride {r.number} is evaluated ({r.duration_s:.3f} s, {r.samples} samples, stamps '
                     f'{r.stamps["first_s"]:.3f} to {r.stamps["last_s"]:.3f} s); {left:.3f} s left out: ride'
                     f'{"s" if len(others) > 1 else ""} {named}{more}{tiny} (each ride\'s own results under '
                     'rides)')
    for r in rides:
        r.stamps.update(rides=total, ride=rides[chosen].number,
                        evaluated_s=rides[chosen].duration_s,
                        left_out_s=sum(o.duration_s for o in rides if o is not rides[chosen]))
    return Record(rides, chosen, notes)



def matching_ride(record: Record, log_ns, lo_ns: int, hi_ns: int) -> RideSeries | None:
    """Return the ride of a companion topic recorded over another topic's ride.

    The ride of a companion topic (log times ``log_ns`` of its samples) recorded over the
    log times ``lo_ns``-``hi_ns`` of another topic's ride (the most overlap), or None.
    """
    log_ns = np.asarray(log_ns)

    def overlap(r):
        s = log_ns[r.source]
        return min(hi_ns, int(s.max())) - max(lo_ns, int(s.min()))
    best = max(record.rides, key=overlap)
    return best if overlap(best) > 0 else None


def ride_summaries(record: Record, results_of, chosen: dict, origin_s: float = 0.0) -> list[dict]:
    """Return the ``rides`` block of a record.

    The ``rides`` block: per ride its span and counts, whether it is the one evaluated at the
    top level (``chosen``: its results), and its own results (``results_of(ride)`` -> the
    evaluation's keys; a ride too short to evaluate says why under ``error``).
    """
    out = []
    for r in record.rides:
        entry = {'ride': r.number, 'first_s': origin_s + r.stamps['first_s'], 'last_s': origin_s + r.stamps['last_s'],
                 'samples': r.samples, 'duration_s': r.duration_s, 'gap_time_s': r.stamps['gap_time_s'],
                 'fs_hz': r.fs, 'evaluated': r is record.ride}
        try:
            results = chosen if r is record.ride else results_of(r)
        except ValueError as exc:
            entry['error'] = str(exc)
            out.append(entry)
            continue
        entry.update({key: results[key] for key in ('aw', 'mtvv', 'vdv', 'crest_factor', 'total_value')
                      if key in results})
        entry['comfort'] = list(results['comfort'])
        out.append(entry)
    return out
