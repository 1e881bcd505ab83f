"""A drive recorded on the vehicle, read from its bag.

It holds the seat's and the body's vertical accelerations on one uniform time grid (gravity and
sensor offsets removed) and the driving speed (the ``road_travel`` velocity of ``/vehicle/state``,
or given). Validation and both identifications read drives through :func:`read_drive`; no rclpy
(:mod:`ride_bag`'s decoders).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ride_common import names
from ride_common.argument_error import ArgumentError, ArgumentNote
from ride_common.timestamps import to_nanoseconds

#: Measured channels: name -> (model output, Imu topic). The seat is required, the body optional.
CHANNELS = {
    'seat': ('seat_accel', names.qualified(names.SEAT_IMU)),
    'front_body': ('front_body_accel', names.qualified(names.BODY_FRONT_IMU)),
    'rear_body': ('rear_body_accel', names.qualified(names.BODY_REAR_IMU)),
}
STATE_TOPIC = names.qualified(names.STATE)
#: A speed in the bag that varies more than this (relative standard deviation) is reported.
SPEED_SPREAD_WARN = 0.02


@dataclasses.dataclass(frozen=True)
class MeasuredDrive:
    """One recorded drive on a uniform time grid.

    ``accel`` channel -> vertical acceleration (m/s^2, mean removed: gravity and the sensor offset),
    sampled at ``fs`` (Hz) from ``t0`` (s, the stamps' time base); ``speed`` in m/s and where it
    came from (``'bag'``: the ``road_travel`` velocity of /vehicle/state, ``'given'``).
    """

    path: str
    fs: float
    t0: float
    accel: dict
    speed: float
    speed_source: str
    warnings: tuple = ()

    @property
    def samples(self) -> int:
        """Return the number of samples per channel."""
        return int(self.accel['seat'].size)

    @property
    def duration_s(self) -> float:
        """Return the drive's duration in s."""
        return self.samples / self.fs

    @property
    def channels(self) -> tuple[str, ...]:
        """Return the channels recorded, in :data:`CHANNELS` order."""
        return tuple(name for name in CHANNELS if name in self.accel)

    @property
    def speed_kmh(self) -> float:
        """Return the driving speed in km/h."""
        return self.speed * 3.6

    def describe(self) -> dict:
        """Return the drive's description for the JSON documents (bag, speed, rate, duration, channels)."""
        return {
            'bag': self.path,
            'speed_kmh': self.speed_kmh,
            'speed_source': self.speed_source,
            'fs_hz': self.fs,
            'duration_s': self.duration_s,
            'samples': self.samples,
            'channels': list(self.channels),
        }


def _speed_from_state(bag, origin_ns: int, span) -> tuple[float | None, float]:
    """Return the median driving speed (m/s) of /vehicle/state's road_travel velocity and its spread.

    The median is taken within the span (s after ``origin_ns``) of the seat stamps, the spread is
    relative; None when the bag does not have it.
    """
    if STATE_TOPIC not in bag.topics or not bag.topics[STATE_TOPIC].message_count:
        return None, 0.0
    js = bag.read_joint_state(STATE_TOPIC)
    if names.TRAVEL_JOINT not in js.names:
        return None, 0.0
    v = js.column('velocity', names.TRAVEL_JOINT)
    t = (
        (js.stamp_ns if np.any(js.stamp_ns) else js.log_time_ns).astype(np.int64) - origin_ns
    ) * 1e-9
    inside = (t >= span[0] - 1e-6) & (t <= span[1] + 1e-6) & np.isfinite(v)
    v = v[inside] if np.any(inside) else v[np.isfinite(v)]
    if v.size == 0 or not np.median(v) > 0:
        return None, 0.0
    median = float(np.median(v))
    return median, float(np.std(v) / median)


def vertical_series(bag, topic: str, what: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Return the stamps (ns) and vertical specific force (m/s^2) of an Imu topic, with its warnings.

    The topic is read as every recording is (:func:`comfort_eval.bag_analysis.seat_record`: the
    vertical from the record's gravity, the stamps' grid, gaps read across, the longest ride).
    """
    from comfort_eval.bag_analysis import SeatOptions, seat_record
    record, vertical, _, origin, _, notes = seat_record(bag, topic, SeatOptions(gaps='bridged'), what)
    ride = record.ride
    ns = origin + to_nanoseconds(ride.times)
    return ns, ride.values[:, 2], notes + list(record.warnings) + list(ride.warnings) + list(vertical.warnings)


def read_drive(path, speed_kmh: float | None = None, need_speed: bool = True) -> MeasuredDrive:
    """Read the drive recorded in the bag at ``path`` (see the module docstring).

    Each channel is read as every recording is (:func:`comfort_eval.bag_analysis.seat_record`:
    header stamps, else log times; the vertical from the record's gravity, so that a y-up or
    tilted IMU gives its vertical; rides split where the stamps start over, the longest seat
    ride taken and the others named with the seconds left out; samples in stamp order; the
    rate of the stamps' grid), each body channel's ride the one recorded with the seat's. The
    seat's rate sets the grid ``t0 + k / fs``; every channel is read there by linear
    interpolation of its own samples, across gaps too (the drive's time runs on: the road
    position needs it; each gap is a warning). Times stay in integer nanoseconds until they are
    made relative to the first sample (epoch seconds as floats resolve only 0.2 us).
    ``speed_kmh`` overrides the bag's speed. Raises ValueError (one line) for a bag without a
    seat IMU and, with ``need_speed``, for a speed that cannot be found (without it such a
    drive's speed is NaN, source ``'none'``: road-free identification does not use it).
    """
    from ride_bag import BagReader

    path = str(path)
    with BagReader(path) as bag:
        series, fs, origin, log_span, warnings = _seat_series(bag, path)
        warnings += _body_series(bag, path, series, origin, log_span)
        span = (float(series['seat'][0][0]), float(series['seat'][0][-1]))
        found, spread = _speed_from_state(bag, origin, span)
    speed, source = _drive_speed(path, found, spread, speed_kmh, need_speed, warnings)
    lo, accel = _common_grid(path, series, span, fs, warnings)
    return MeasuredDrive(path, fs, origin * 1e-9 + lo, accel, speed, source, tuple(warnings))


def _seat_series(bag, path: str):
    """Return the seat channel of a drive.

    ``series`` ({'seat': (times s, vertical m/s^2)}), its rate (Hz), the stamps' origin (ns), the
    seat ride's span in log time (ns) and the warnings.
    """
    from comfort_eval.bag_analysis import SeatOptions, seat_record

    seat_topic = CHANNELS['seat'][1]
    if seat_topic not in bag.topics or not bag.topics[seat_topic].message_count:
        raise ValueError(
            f'{path}: no seat IMU ({seat_topic}, sensor_msgs/msg/Imu) in the bag: '
            'a drive needs one'
        )
    if bag.topics[seat_topic].message_count < 2:
        raise ValueError(f'{path}: the seat IMU has {bag.topics[seat_topic].message_count} message(s): '
                         'not a drive')
    record, vertical, _, origin, log_ns, notes = seat_record(bag, seat_topic, SeatOptions(gaps='bridged'),
                                                             f'{path}: {seat_topic}')
    ride = record.ride
    warnings = notes + list(record.warnings) + list(ride.warnings) + list(vertical.warnings)
    log_span = (int(log_ns[ride.source].min()), int(log_ns[ride.source].max()))
    return {'seat': (ride.times, ride.values[:, 2])}, ride.fs, origin, log_span, warnings


def _body_series(bag, path: str, series: dict, origin: int, log_span) -> list[str]:
    """Add to ``series`` each body channel's ride recorded with the seat's.

    Times are on the seat's origin; returns the warnings.
    """
    from comfort_eval.bag_analysis import SeatOptions, seat_record
    from comfort_eval.recording import matching_ride

    warnings = []
    for name in ('front_body', 'rear_body'):
        topic = CHANNELS[name][1]
        if topic in bag.topics and bag.topics[topic].message_count > 1:
            body, body_vertical, _, body_origin, body_log, body_notes = seat_record(
                bag, topic, SeatOptions(gaps='bridged'), f'{path}: {topic}')
            match = matching_ride(body, body_log, *log_span)
            if match is None:
                warnings.append(f'{path}: {topic} has no samples over the seat ride; left out')
                continue
            warnings += body_notes + list(match.warnings) + list(body_vertical.warnings)
            series[name] = (match.times + (body_origin - origin) * 1e-9, match.values[:, 2])
    return warnings


def _drive_speed(path: str, found, spread: float, speed_kmh, need_speed: bool, warnings: list) -> tuple[float, str]:
    """Return the drive's speed (m/s) and its source.

    Given, the bag's, or none (NaN) when the caller does not need it; appends to ``warnings``.
    """
    if speed_kmh is not None:
        speed, source = float(speed_kmh) / 3.6, 'given'
        if found is not None and abs(found / speed - 1) > 0.01:
            warnings.append(
                f'{path}: the bag says {3.6 * found:.4g} km/h, {speed_kmh:g} km/h given is used'
            )
    elif found is not None:
        speed, source = found, 'bag'
        if need_speed and spread > SPEED_SPREAD_WARN:
            warnings.append(
                f'{path}: the speed varies by {100 * spread:.1f} % (standard deviation); '
                'the model drives at its median, constant'
            )
    elif not need_speed:
        speed, source = math.nan, 'none'
    else:
        from halfcar_model.ride import RideArgumentError

        raise RideArgumentError(
            f'{path}: the speed cannot be found (no {names.TRAVEL_JOINT} velocity on '
            f'{STATE_TOPIC}): give it with speed_kmh (speeds_kmh for several bags)',
            ('speed_kmh', 'speeds_kmh'),
        )
    return speed, source


def _common_grid(path: str, series: dict, span, fs: float, warnings: list) -> tuple[float, dict]:
    """Return the channels on the seat's grid over their common span.

    A body channel covering less than 90 % of the drive is left out, with a warning; returns (the
    grid's start s, channel -> the acceleration, mean removed).
    """
    lo, hi = span
    for name in list(series):
        tb = series[name][0]
        if name != 'seat' and (tb.size < 2 or min(hi, tb[-1]) - max(lo, tb[0]) < 0.9 * (hi - lo)):
            warnings.append(
                f'{path}: {CHANNELS[name][1]} covers too little of the drive; left out'
            )
            del series[name]
    for name, (tb, _) in series.items():
        lo, hi = max(lo, float(tb[0])), min(hi, float(tb[-1]))
    n = int(math.floor((hi - lo) * fs + 1e-6)) + 1
    if n < 2:
        raise ValueError(f'{path}: the drive has fewer than 2 samples')
    grid = lo + np.arange(n) / fs
    accel = {}
    for name, (tb, a) in series.items():
        if not np.all(np.isfinite(a)):
            raise ValueError(f'{path}: {CHANNELS[name][1]} has non-finite accelerations')
        x = np.interp(grid, tb, a)
        accel[name] = x - x.mean()
    return lo, accel


def load_road(road_source, processing: dict | None = None):
    """Return the processed profile of a FILE ``road_source`` (None for ``iso:``)."""
    if road_source.kind == 'iso':
        return None
    from road_profile.roads import profile_road

    if not Path(road_source.what).is_file():
        raise ArgumentError(ArgumentNote('', 'road', f' {road_source.what}: no such file'))
    return profile_road(road_source.what, **(processing or {}))
