"""The seat monitor: a live seat IMU and the axle signals evaluated as they arrive, without ROS.

What comfort_eval_node does with its messages, so that the node only decodes and publishes:

* bad samples are counted and skipped, never evaluated: a non-finite stamp or acceleration, or
  one beyond :data:`~comfort_eval.metrics.MAX_ABS_ACCELERATION` (an IMU glitch, a unit slip);
  a monitor on a real vehicle must not stop on one bad message;
* the sample rate is the configured one, or estimated from the stamps: the rate of the grid
  they sit on over the first window (:class:`~comfort_eval.timebase.RateEstimator`, the estimate
  of a bag's), samples held until then; a lasting change of rate starts a new evaluation at
  the new rate (counted);
* duplicated and out-of-order samples are dropped, gaps (runs of missing grid slots, the same
  policy as a bag's: :mod:`comfort_eval.timebase`) counted and read across, stamps going back
  further than the restart threshold start a new evaluation
  (:class:`~comfort_eval.timebase.StampFilter`);
* the specific force is rotated into seat axes (``vertical``: by default from the record's
  gravity, the mean of the samples held before the evaluation starts, so that a y-up or
  tilted IMU gives the vertical; or a sensor axis, a mounting rotation, the IMU's own
  orientation: :mod:`comfort_eval.orientation`), gravity removed per axis;
* one axis (the old single-axis evaluation and its keys) or several together with the ISO
  2631-1 weightings and multiplying factors (:class:`~comfort_eval.evaluator.StreamingAxesEvaluator`);
* per axle: RDL from the total tyre load and the static load, suspension deflection, and the
  events a nonlinear vehicle shows (wheel off the ground: :mod:`comfort_eval.events`).

Every number equals the batch evaluation of the accepted samples (``ridecomfort evaluate``,
:func:`comfort_eval.safety.rdl_statistics` ...).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ride_common.constants import AXLES, GRAVITY

from .evaluator import StreamingAxesEvaluator, StreamingEvaluator
from .events import AxleEventStatistics
from .metrics import AXIS_WEIGHTINGS, MAX_ABS_ACCELERATION, SEATED_FACTORS, AxesEvaluation, RunningEvaluation
from .orientation import UNITS, VERTICAL_CHOICES, Vertical, find_vertical, level_by_orientation
from .safety import ALLOWABLE_TRAVEL, DeflectionStatistics, RdlStatistics, rdl_from_load
from .timebase import GAP_FACTOR, RateEstimator, StampFilter, fit_grid

AXES = 'xyz'


@dataclasses.dataclass(frozen=True)
class MonitorSettings:
    """How the monitor evaluates.

    ``axes`` a subset of 'xyz' (one axis: that axis's weighting, default W_k for z and W_d for x/y;
    several: the vibration total value with ``factors``), ``sample_rate_hz`` (0: from the stamps over
    ``rate_window`` steps), which way is up (``vertical``:
    :data:`~comfort_eval.orientation.VERTICAL_CHOICES`; a non-zero ``mounting_rpy`` (rad) or
    ``use_orientation`` (the IMU's own tilt) choose theirs), the accelerations' ``units``, stamp checks
    and the allowable travel (m).
    """

    axes: str = 'z'
    weighting: str = ''
    factors: tuple[float, float, float] = (SEATED_FACTORS['x'], SEATED_FACTORS['y'], SEATED_FACTORS['z'])
    sample_rate_hz: float = 0.0
    rate_window: int = 200
    mounting_rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    use_orientation: bool = False
    gap_factor: float = GAP_FACTOR
    restart_threshold_s: float = 1.0
    allowable_travel_m: float = ALLOWABLE_TRAVEL
    max_abs_acceleration: float = MAX_ABS_ACCELERATION
    vertical: str = 'auto'
    units: str = 'm/s2'

    def __post_init__(self):
        axes = ''.join(a for a in AXES if a in self.axes)
        if not axes or len(axes) != len(self.axes) or set(self.axes) - set(AXES):
            raise ValueError(f'axes must be distinct letters of xyz, got {self.axes!r}')
        object.__setattr__(self, 'axes', axes)
        if self.units not in UNITS:
            raise ValueError(f'units must be one of {", ".join(UNITS)}, got {self.units!r}')
        if self.vertical not in VERTICAL_CHOICES:
            raise ValueError(f'vertical must be one of {", ".join(VERTICAL_CHOICES)}, got {self.vertical!r}')
        method = self.vertical
        if self.use_orientation:
            if method not in ('auto', 'orientation'):
                raise ValueError(f'use_orientation levels by the IMU\'s orientation: not with vertical {method}')
            method = 'orientation'
        elif any(self.mounting_rpy) and method == 'auto':
            method = 'mounting'
        elif any(self.mounting_rpy) and method not in ('mounting',):
            raise ValueError(f'mounting_rpy gives the mounting: not with vertical {method}')
        object.__setattr__(self, 'vertical', method)


class Evaluation:
    """One ride's evaluation state: the seat signal and the axle statistics."""

    def __init__(self, settings: MonitorSettings, fs: float):
        s = settings
        self.fs = fs
        self.seat: StreamingEvaluator | StreamingAxesEvaluator
        if len(s.axes) == 1:
            self.seat = StreamingEvaluator(fs, s.weighting or AXIS_WEIGHTINGS[s.axes])
        else:
            self.seat = StreamingAxesEvaluator(fs, tuple(s.axes), dict(zip(AXES, s.factors)))
        self.stamps = StampFilter(fs, s.gap_factor, s.restart_threshold_s)
        self.axle_stamps = StampFilter(fs, s.gap_factor, s.restart_threshold_s)
        self.rdl = {axle: RdlStatistics() for axle in AXLES}
        self.deflection = {axle: DeflectionStatistics(s.allowable_travel_m) for axle in AXLES}
        self.events = {axle: AxleEventStatistics(fs) for axle in AXLES}
        self.values: RunningEvaluation | AxesEvaluation | None = None
        self.first_t: float | None = None
        self.last_t: float | None = None
        self.last_axle_t: float | None = None

    @property
    def samples(self) -> int:
        """Seat samples evaluated so far."""
        return self.seat.samples if isinstance(self.seat, StreamingEvaluator) else \
            next(iter(self.seat.evaluators.values())).samples


class SeatMonitor:
    """Feed seat samples (:meth:`feed`) and axle samples (:meth:`feed_axles`).

    Read the running evaluation (:meth:`summary`). ``on_restart(evaluation)`` is called with an
    evaluation that ends (stamps going back, a new rate) before the next one starts.
    """

    def __init__(self, settings: MonitorSettings, on_restart=None):
        self.settings = settings
        self._on_restart = on_restart
        self.rejected = 0
        self.rate_changes = 0
        self.static_loads: dict[str, float] = {}
        self.vertical: Vertical | None = None    # once found
        self.notes: list[str] = []           # decisions not yet logged (take_notes)
        self.reset()

    def reset(self):
        """Forget the evaluation and what is held for the rate estimate (a new ride)."""
        self.evaluation: Evaluation | None = None
        self._rate = RateEstimator(self.settings.rate_window)
        self._pending_t, self._pending_a = [], []          # until the rate and the vertical are known
        self._pending_axles = []
        self._grid = None

    def take_notes(self) -> list[str]:
        """Return the decisions (which axis is vertical, units, irregular stamps) since the last call."""
        notes, self.notes = self.notes, []
        return notes

    @property
    def fs(self) -> float | None:
        """The sample rate of the evaluation, Hz (None until it has started)."""
        return self.evaluation.fs if self.evaluation else None

    # -- seat ------------------------------------------------------------------------------
    def seat_axes(self, acc, orientation=None, covariance0=None) -> np.ndarray:
        """Return the specific force (N, 3, m/s^2, in the units set) in seat axes with gravity removed (m/s^2).

        The vertical must be known (it is once the evaluation has started).
        """
        acc = np.asarray(acc, dtype=float).reshape(-1, 3)
        if self.settings.units == 'g':
            acc = acc * GRAVITY
        vertical = self.vertical
        if vertical is None:
            raise RuntimeError('the vertical is not known yet: the evaluation has not started')
        if vertical.method == 'orientation' or vertical.rotation is None:     # None only for 'orientation'
            seat = level_by_orientation(acc, orientation, covariance0 if covariance0 is not None
                                        else np.zeros(len(acc)), self.settings.mounting_rpy[2])[0]
        else:
            seat = acc @ vertical.rotation.T
        seat[:, 2] -= GRAVITY
        return seat

    def _find_vertical(self, acc, orientation, covariance0):
        """Find the seat frame from the samples held (their mean specific force, for 'auto')."""
        s = self.settings
        scale = GRAVITY if s.units == 'g' else 1.0
        levelled = None
        if s.vertical == 'orientation':
            levelled = level_by_orientation(scale * acc, orientation, covariance0, s.mounting_rpy[2])[0]
        self.vertical = vertical = find_vertical(scale * acc, s.vertical, s.mounting_rpy, levelled, s.units,
                                                 'the seat IMU')
        self.notes += list(vertical.warnings)

    def feed(self, t, acc, orientation=None, covariance0=None) -> int:
        """Feed seat samples; return how many were rejected.

        Seat samples: stamps (N,) s and specific force (N, 3) m/s^2 in the IMU frame (gravity
        included, as an accelerometer reads it). Returns how many were rejected.
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        acc = np.asarray(acc, dtype=float).reshape(-1, 3)
        limit = self.settings.max_abs_acceleration / (GRAVITY if self.settings.units == 'g' else 1.0)
        good = np.isfinite(t) & np.isfinite(acc).all(axis=1) & (np.abs(acc) <= limit).all(axis=1)
        bad = int(np.count_nonzero(~good))
        self.rejected += bad
        n = t.size
        orientation = np.zeros((n, 4)) if orientation is None else np.asarray(orientation, dtype=float).reshape(-1, 4)
        covariance0 = np.full(n, -1.0) if covariance0 is None else np.asarray(covariance0, dtype=float).reshape(-1)
        if bad:
            t, acc, orientation, covariance0 = t[good], acc[good], orientation[good], covariance0[good]
        if not t.size:
            return bad
        self._seat(t, np.column_stack([acc, orientation, covariance0]))
        return bad

    def _seat(self, t, raw):
        """Take seat samples: stamps and the raw columns (acceleration 3, orientation 4, covariance 1)."""
        s = self.settings
        if self.evaluation is None:
            self._pending_t.append(t)
            self._pending_a.append(raw)
            held = sum(p.size for p in self._pending_t)
            if s.sample_rate_hz > 0:
                fs = s.sample_rate_hz
                if s.vertical == 'auto' and held < s.rate_window:
                    return                          # the vertical needs a window of samples
            else:
                self._rate.push(t)
                if self._rate.fs is None:
                    return
                fs = self._rate.fs
            t, raw = np.concatenate(self._pending_t), np.concatenate(self._pending_a)
            self._pending_t, self._pending_a = [], []
            first = slice(0, s.rate_window + 1)      # the same samples whatever blocks they came in
            self._find_vertical(raw[first, :3], raw[first, 3:7], raw[first, 7])
            self._time_base(t[first], fs)
            self.evaluation = Evaluation(s, fs)
        elif s.sample_rate_hz <= 0:
            self._rate.push(t)
            if self._rate.changed() and self._rate.fs is not None:        # changed: fs is the new rate
                self.rate_changes += 1
                self._finish()
                self.evaluation = Evaluation(s, self._rate.fs)
                self._time_base(self._rate.stamps, self._rate.fs)
        ev = self.evaluation
        keep, restart = ev.stamps.push(t)
        if keep.size:
            block = self.seat_axes(raw[keep, :3], raw[keep, 3:7], raw[keep, 7])[:, [AXES.index(a) for a in s.axes]]
            if isinstance(ev.seat, StreamingEvaluator):                         # one axis
                ev.values = ev.seat.update(block[:, 0])
            else:
                ev.values = ev.seat.update({axis: block[:, i] for i, axis in enumerate(s.axes)})
            if ev.first_t is None:
                ev.first_t = float(t[keep[0]])
            ev.last_t = float(t[keep[-1]])
        self._feed_axles()
        if restart is not None:
            self._finish()
            self.reset()
            self._seat(t[restart:], raw[restart:])

    def _time_base(self, t, fs):
        """Fit the grid of the first stamps of an evaluation.

        Its jitter, and whether they are a grid at all (a live stream is evaluated in order at ``fs``:
        irregular stamps are said).
        """
        t = np.asarray(t, dtype=float)
        t = t[np.concatenate(([True], np.diff(t) > 0))]
        if t.size < 4:
            return
        self._grid = fit_grid(t - t[0], fs)
        if not self._grid.regular:
            self.notes.append(f'the seat IMU\'s stamps are not on a uniform grid (their offset from the best one '
                              f'drifts by {self._grid.wander:.3g} periods): evaluated in arrival order at {fs:.6g} Hz; '
                              'a bag of them is resampled by bag analyze')
        elif not self._grid.uniform:
            self.notes.append(f'the seat IMU\'s stamps jitter by {100 * self._grid.jitter:.3g} % of the period r.m.s. '
                              f'about a {fs:.6g} Hz grid: each sample taken at its slot')

    def _finish(self):
        if self._on_restart is not None and self.evaluation is not None:
            self._on_restart(self.evaluation)

    # -- axles -----------------------------------------------------------------------------
    def feed_axles(self, t, deflection=None, tire_load=None):
        """Feed axle samples.

        Axle samples: stamps (N,) s, deflection (N, 2) m and total tyre load (N, 2) N per axle
        (front, rear; None or NaN where a message lacks them).
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        self._pending_axles.append((t, deflection, tire_load))
        if self.evaluation is not None:
            self._feed_axles()

    def _feed_axles(self):
        """Axle samples up to now (the two streams arrive interleaved)."""
        ev = self.evaluation
        if not self._pending_axles or ev is None:
            return
        pending, self._pending_axles = self._pending_axles, []
        t = np.concatenate([p[0] for p in pending])
        defl, load = _stack(pending, 1), _stack(pending, 2)
        good = np.isfinite(t) & np.isfinite(defl).all(axis=1) & np.isfinite(load).all(axis=1)
        self.rejected += int(np.count_nonzero(~good & np.isfinite(t)))
        t, defl, load = t[good], defl[good], load[good]
        keep, restart = ev.axle_stamps.push(t)
        if restart is not None:
            keep = keep[keep < restart]
        if not keep.size:
            return
        ev.last_axle_t = float(t[keep[-1]])
        for i, axle in enumerate(AXLES):
            ev.deflection[axle].update(defl[keep, i])
            G = self.static_loads.get(axle)
            if G:
                ev.rdl[axle].update(rdl_from_load(load[keep, i], G))
            ev.events[axle].update(load[keep, i])

    # -- results ---------------------------------------------------------------------------
    @property
    def progress(self) -> float | None:
        """The ride time up to which everything received is evaluated, s.

        The ride (sensor) time up to which everything received is evaluated (or held for
        the rate estimate, which needs ``rate_window`` steps first), s.
        """
        ev = self.evaluation
        if ev is None and self._pending_t:
            seat = float(self._pending_t[-1][-1])
            axles = [float(p[0][-1]) for p in self._pending_axles if p[0].size]
            return min(seat, max(axles)) if axles else seat
        if ev is None or ev.last_t is None:
            return None
        return ev.last_t if ev.last_axle_t is None else min(ev.last_t, ev.last_axle_t)

    def summary(self) -> dict:
        """Return the evaluation so far.

        The ``ridecomfort evaluate`` keys (the running values among them), ``stamps`` (counts, rejected
        samples, the first and last stamp), ``rate``, and per axle ``rdl``, ``deflection`` and
        ``events``.
        """
        ev = self.evaluation
        out = ev.values.as_dict() if ev is not None and ev.values is not None else {}
        stamps = ev.stamps.counts.as_dict() if ev is not None else {}
        grid = self._grid
        out['stamps'] = {**stamps, 'rejected': self.rejected, 'first_s': ev.first_t if ev else None,
                         'last_s': ev.last_t if ev else None,
                         'rate_method': 'given' if self.settings.sample_rate_hz > 0 else 'grid fit',
                         'jitter': grid.jitter if grid else None, 'jitter_max': grid.jitter_max if grid else None,
                         'resampled': bool(grid is not None and not grid.uniform),
                         'resample_method': None if grid is None else ('none' if grid.uniform else 'grid')}
        if ev is not None and ev.first_t is not None and ev.last_t is not None:
            out['stamps']['span_s'] = ev.last_t - ev.first_t + 1.0 / ev.fs
        if self.vertical is not None:
            out['vertical'] = self.vertical.as_dict()
            out['units'] = self.settings.units
            out['warnings'] = list(self.vertical.warnings) + list(out.get('warnings', []))
        out['rate'] = {'fs_hz': ev.fs if ev else None, 'estimated': self.settings.sample_rate_hz <= 0,
                       'changes': self.rate_changes}
        if ev is not None and ev.deflection['front'].samples:
            out['deflection'] = {axle: s.result().as_dict() for axle, s in ev.deflection.items()}
            out['events'] = {axle: s.result() for axle, s in ev.events.items()}
        if ev is not None and ev.rdl['front'].samples:
            out['rdl'] = {axle: s.result().as_dict() for axle, s in ev.rdl.items()}
        return out


def _stack(pending, index) -> np.ndarray:
    """Return one column of the pending axle entries as an (N, 2) array.

    Column ``index`` of the pending (t, deflection, load) entries as one (N, 2) array (NaN
    where an entry has none).
    """
    return np.concatenate([np.full((p[0].size, 2), np.nan) if p[index] is None
                           else np.asarray(p[index], dtype=float).reshape(-1, 2) for p in pending])

