"""Ride-safety events of the nonlinear model: wheel lift-off and suspension stop contact.

The linear model can only estimate lift-off from RDL <= -1 (``safety.RdlStatistics``); the
nonlinear model (``halfcar_model.nonlinear``) lets the wheel leave the road and the
suspension meet its stops, and reports per axle the total tyre load (N, >= 0, exactly 0 while
the wheel is off the road) and the stop force (N, tension convention: the bump stop's is
negative, the rebound stop's positive, 0 out of contact). From those, per axle:

* ``lift_off_fraction``: fraction of samples with zero tyre load (the time fraction for
  uniformly sampled signals); ``lift_off_events``: separate lift-offs (a lift-off that runs
  across blocks counts once); ``longest_lift_off_s``; ``min_tire_load_N``;
* ``bump_stop_fraction``, ``rebound_stop_fraction``, ``stop_fraction`` (either stop):
  fractions of samples in contact; ``stop_events``: separate stop contacts;
  ``max_stop_force_N``: the largest stop force magnitude;
* ``rdl``: ``safety.rdl_statistics`` of the nonlinear ride's RDL (>= -1), and ``linear_rdl``:
  the same of the linear model's RDL on the same road, when given (the estimate the study
  used), so the two stand side by side.

Streaming with bounded state (:class:`AxleEventStatistics`, :class:`RideEventStatistics`: a
few counters and the state of the last sample); :func:`event_statistics` is the streaming
form fed in one call. No ROS dependency.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ride_common.constants import AXLES

from .safety import RdlStatistics


def _series(values, what: str) -> np.ndarray:
    x = np.asarray(values, dtype=float).reshape(-1)
    bad = np.flatnonzero(~np.isfinite(x))
    if bad.size:
        raise ValueError(f'{what} sample {bad[0]} is not a finite number ({x[bad[0]]})')
    return x


def _runs(active: np.ndarray) -> np.ndarray:
    """Return the lengths of the runs of True in a boolean block.

    Lengths of the runs of True in a boolean block, in order (a run still open at the end
    counts up to the block's end).
    """
    edges = np.diff(np.concatenate(([0], active.astype(np.int8), [0])))
    return np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)


class AxleEventStatistics:
    """Lift-off and stop-contact statistics of one axle, fed in blocks of any size."""

    def __init__(self, fs: float):
        fs = float(fs)
        if not (math.isfinite(fs) and fs > 0):
            raise ValueError(f'sample rate must be a positive number of Hz, got {fs!r}')
        self.fs = fs
        self.samples = 0
        self._lifted = self._in_stop = False
        self._lift_samples = self._lift_events = 0
        self._lift_run = self._longest_run = 0           # samples
        self._bump = self._rebound = self._stop = self._stop_events = 0
        self._min_load = math.inf
        self._max_stop = 0.0
        self._rdl = RdlStatistics()
        self._linear_rdl = RdlStatistics()

    def update(self, tire_force, stop_force=None, rdl=None,
               linear_rdl=None) -> 'AxleEventStatistics':
        """Feed a block of one axle's signals.

        Feed a block: total tyre load (N), optionally the stop force (N, bump < 0, rebound
        > 0), the nonlinear RDL and the linear model's RDL of the same samples.
        """
        load = _series(tire_force, 'tyre force')
        n = load.size
        stop = np.zeros(n) if stop_force is None else _series(stop_force, 'stop force')
        for name, other in (('stop force', stop), ('RDL', rdl), ('linear RDL', linear_rdl)):
            if other is not None and np.size(other) != n:
                raise ValueError(f'{name} has {np.size(other)} samples, the tyre force {n}')
        if n == 0:
            return self
        lifted = load <= 0.0
        runs = _runs(lifted)
        carried = self._lifted and lifted[0]      # the lift-off open at the last block goes on
        if runs.size:
            if carried:
                runs[0] += self._lift_run
            self._longest_run = max(self._longest_run, int(runs.max()))
        self._lift_events += runs.size - (1 if carried else 0)
        self._lift_samples += int(np.count_nonzero(lifted))
        self._lift_run = int(runs[-1]) if lifted[-1] else 0
        self._lifted = bool(lifted[-1])
        self._min_load = min(self._min_load, float(load.min()))

        in_stop = stop != 0.0
        contacts = _runs(in_stop).size
        self._stop_events += contacts - (1 if self._in_stop and in_stop[0] else 0)
        self._in_stop = bool(in_stop[-1])
        self._bump += int(np.count_nonzero(stop < 0.0))
        self._rebound += int(np.count_nonzero(stop > 0.0))
        self._stop += int(np.count_nonzero(in_stop))
        self._max_stop = max(self._max_stop, float(np.abs(stop).max()))
        if rdl is not None:
            self._rdl.update(rdl)
        if linear_rdl is not None:
            self._linear_rdl.update(linear_rdl)
        self.samples += n
        return self

    def result(self) -> dict:
        """Return the axle's event statistics of the samples fed so far."""
        if not self.samples:
            raise ValueError('no tyre force samples')
        n = self.samples
        return {
            'samples': n,
            'duration_s': n / self.fs,
            'lift_off_fraction': self._lift_samples / n,
            'lift_off_events': self._lift_events,
            'longest_lift_off_s': self._longest_run / self.fs,
            'min_tire_load_N': self._min_load,
            'bump_stop_fraction': self._bump / n,
            'rebound_stop_fraction': self._rebound / n,
            'stop_fraction': self._stop / n,
            'stop_events': self._stop_events,
            'max_stop_force_N': self._max_stop,
            'rdl': self._rdl.result().as_dict() if self._rdl.samples else None,
            'linear_rdl': self._linear_rdl.result().as_dict() if self._linear_rdl.samples else None,
        }


class RideEventStatistics:
    """:class:`AxleEventStatistics` of each axle, fed with named signals.

    ``<axle>_tire_force`` (required), ``<axle>_stop_force`` and ``<axle>_rdl`` (optional) -- e.g. the
    merged ``events`` and ``outputs`` of ``halfcar_model.nonlinear.simulate_nonlinear`` -- and
    optionally the linear ride's signals for ``linear_rdl``.
    """

    def __init__(self, fs: float, axles=AXLES):
        self.axles = tuple(axles)
        self.stats = {axle: AxleEventStatistics(fs) for axle in self.axles}

    def update(self, signals: Mapping, linear: Mapping | None = None) -> 'RideEventStatistics':
        """Feed a block of every axle's signals (``<axle>_tire_force`` and the optional ones)."""
        for axle in self.axles:
            key = f'{axle}_tire_force'
            if key not in signals:
                raise ValueError(f'no {key} signal')
            self.stats[axle].update(signals[key], signals.get(f'{axle}_stop_force'),
                                    signals.get(f'{axle}_rdl'),
                                    None if linear is None else linear.get(f'{axle}_rdl'))
        return self

    def result(self) -> dict:
        """Return the event statistics per axle."""
        return {axle: s.result() for axle, s in self.stats.items()}


def event_statistics(signals: Mapping, fs: float, linear: Mapping | None = None,
                     axles=AXLES) -> dict:
    """Per-axle event statistics of a whole ride (see the module docstring).

    ``linear``: the linear model's outputs on the same road (for ``linear_rdl``).
    """
    return RideEventStatistics(fs, axles).update(signals, linear).result()


#: The stop statistics of :meth:`AxleEventStatistics.result`.
STOP_KEYS = ('bump_stop_fraction', 'rebound_stop_fraction', 'stop_fraction', 'stop_events',
             'max_stop_force_N')


def axle_safety(result: Mapping, stops: bool = True) -> dict:
    """Return one axle's ``safety`` block, both models side by side.

    One axle's :meth:`AxleEventStatistics.result` with the RDL of both models side by side as
    flat keys (the ``safety.<axle>`` block of ``ridecomfort simulate``, ``evaluate`` and ``bag
    analyze``): ``rdl_rms``, ``rdl_min``, ``rdl_max_abs`` of the ride's RDL and the same with
    ``_linear`` of the linear model's, and ``lift_off_fraction_linear``, the linear estimate
    (fraction of samples with RDL <= -1); None where that RDL was not given. ``stops=False``:
    the stop force was not known (a record without it), so the :data:`STOP_KEYS` are None.
    """
    out = dict(result)
    if not stops:
        out.update(dict.fromkeys(STOP_KEYS))
    for suffix, key in (('', 'rdl'), ('_linear', 'linear_rdl')):
        r = result.get(key)
        for name in ('rms', 'min', 'max_abs'):
            out[f'rdl_{name}{suffix}'] = None if r is None else r[name]
    r = result.get('linear_rdl')
    out['lift_off_fraction_linear'] = None if r is None else r['lift_off_fraction']
    return out
