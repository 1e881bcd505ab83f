"""A drive with its wheel channels, for the road-free identification.

It is the measured drive (:mod:`.measured_drive`) plus per axle the hub accelerometer or the
suspension travel on the seat's grid, read from the bag with the checks of their stamps.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from halfcar_model.frequency import WHEEL_SENSORS
from ride_common import names
from ride_common.constants import AXLES

from .measured_drive import CHANNELS, MeasuredDrive, read_drive, vertical_series

#: Hub accelerometers (sensor_msgs/Imu, linear_acceleration.z) per axle.
WHEEL_IMU_TOPICS = {
    'front': names.qualified(names.WHEEL_FRONT_IMU),
    'rear': names.qualified(names.WHEEL_REAR_IMU),
}
#: Suspension travel: sensor_msgs/JointState, position of the axle's suspension joint.
AXLES_TOPIC = names.qualified(names.AXLES)
#: ``sensors`` of :func:`read_wheel_drive`: per axle the hub IMU when there is one, else travel.
SENSOR_CHOICES = ('auto',) + WHEEL_SENSORS


@dataclasses.dataclass(frozen=True)
class WheelDrive:
    """A recorded drive with the motion of both axles.

    ``drive`` the body channels on their grid (:func:`ride_analysis.measured_drive.read_drive`),
    ``inputs`` axle -> the wheel channel on the same grid (mean removed; m/s^2 from a hub IMU, m of
    suspension travel), ``sensors`` axle -> its kind
    (:data:`~halfcar_model.frequency.WHEEL_SENSORS`), ``topics`` axle -> where it came from.
    """

    drive: MeasuredDrive
    inputs: dict
    sensors: dict
    topics: dict
    warnings: tuple = ()
    #: the bag's metadata.yaml custom_data and first message time (ns), when read from a bag
    custom_data: dict = dataclasses.field(default_factory=dict)
    start_ns: int | None = None

    @property
    def path(self) -> str:
        """Return the bag path of the drive."""
        return self.drive.path

    def describe(self) -> dict:
        """Return the body drive's description with the wheel sensors and their topics per axle."""
        return {
            **self.drive.describe(),
            'wheel_sensors': {
                axle: {'sensor': self.sensors[axle], 'topic': self.topics[axle]}
                for axle in AXLES
            },
        }


def _has(bag, topic: str) -> bool:
    return topic in bag.topics and bool(bag.topics[topic].message_count)


def _travel(bag) -> dict:
    """Axle -> (stamps ns, deflection m) from the suspension joints of vehicle/axles."""
    if not _has(bag, AXLES_TOPIC):
        return {}
    js = bag.read_joint_state(AXLES_TOPIC)
    ns = (js.stamp_ns if np.any(js.stamp_ns) else js.log_time_ns).astype(np.int64)
    out = {}
    for axle in AXLES:
        joint = names.suspension_joint(axle)
        if joint in js.names:
            x = js.column('position', joint)
            if np.any(np.isfinite(x)):
                out[axle] = (ns, x)
    return out


def _missing(path, sensors: str) -> str:
    imu = ', '.join(WHEEL_IMU_TOPICS.values())
    travel = (
        f'{AXLES_TOPIC} (sensor_msgs/msg/JointState, position of '
        f'{", ".join(names.suspension_joint(a) for a in AXLES)})'
    )
    wanted = {
        'imu': f'the hub accelerometers {imu} (sensor_msgs/msg/Imu)',
        'travel': f'the suspension travel {travel}',
        'auto': f'hub accelerometers ({imu}, sensor_msgs/msg/Imu) or suspension travel ({travel})',
    }[sensors]
    return (
        f'{path}: road-free identification needs the motion of both axles: {wanted}; the bag '
        'has not got them (or give the road the drive went over)'
    )


def _timing_notes(path, topic: str, t, fs: float) -> list[str]:
    """Return warnings for a wheel channel (stamps ``t``, s) that is not sampled as the body is.

    It may have another rate (read at the body's samples by interpolation, without the anti-alias
    filter the channels must share) or gaps (read across by linear interpolation).
    """
    dt = np.diff(t)
    rate = 1.0 / float(np.median(dt))
    notes = []
    if abs(rate / fs - 1.0) > 0.01:
        notes.append(
            f'{path}: {topic} samples at {rate:.4g} Hz, the body IMUs at {fs:.4g} Hz: it is read '
            "at the body's samples by linear interpolation, not through the anti-alias filter the "
            'channels must share (resample it as the others are)'
        )
    gaps = dt > 1.5 / rate
    if np.any(gaps):
        notes.append(
            f'{path}: {topic} has {int(gaps.sum())} gaps ({float(np.sum(dt[gaps])):.3f} s), read '
            'across by linear interpolation'
        )
    return notes


def read_wheel_drive(path, speed_kmh: float | None = None, sensors: str = 'auto') -> WheelDrive:
    """Read the drive in the bag at ``path`` with its wheel channels.

    The body channels as :func:`~ride_analysis.measured_drive.read_drive` reads them (the speed is
    not needed), and per axle the hub accelerometer (:data:`WHEEL_IMU_TOPICS`) or the suspension
    travel (:data:`AXLES_TOPIC`), as ``sensors`` asks ('auto': the hub IMU where there is one), read
    onto the body's grid by linear interpolation of its own stamps (header stamps, else log times).
    The drive is cut to the span all channels cover. Raises ValueError (one line) naming the missing
    topics for a bag without what the method needs.
    """
    from ride_bag import BagReader

    if sensors not in SENSOR_CHOICES:
        raise ValueError(f'wheel sensors: one of {", ".join(SENSOR_CHOICES)}, got {sensors!r}')
    drive = read_drive(path, speed_kmh, need_speed=False)
    path = drive.path
    body = [c for c in drive.channels if c != 'seat']
    if not body:
        wanted = ', '.join(CHANNELS[c][1] for c in ('front_body', 'rear_body'))
        raise ValueError(
            f'{path}: road-free identification needs a body IMU besides the seat ({wanted}, '
            'sensor_msgs/msg/Imu): the bag has neither'
        )
    with BagReader(path) as bag:
        custom, start_ns = dict(bag.custom_data or {}), bag.start_ns
        imu = {a: vertical_series(bag, t, f'{path}: {t}') for a, t in WHEEL_IMU_TOPICS.items()
               if _has(bag, t)}
        travel = _travel(bag) if sensors == 'travel' or (sensors == 'auto' and len(imu) < 2) else {}
    series: dict[str, tuple] = {}
    kinds: dict[str, str] = {}
    topics: dict[str, str] = {}
    warnings = list(drive.warnings)
    for axle in AXLES:
        if sensors in ('auto', 'imu') and axle in imu:
            ns, x, notes = imu[axle]
            series[axle], kinds[axle], topics[axle] = (ns, x), 'imu', WHEEL_IMU_TOPICS[axle]
            warnings += notes
        elif sensors in ('auto', 'travel') and axle in travel:
            series[axle], kinds[axle] = travel[axle], 'travel'
            topics[axle] = f'{AXLES_TOPIC} {names.suspension_joint(axle)}'
    if len(series) < 2:
        raise ValueError(_missing(path, sensors))
    fs, n = drive.fs, drive.samples
    lo, hi, grid = 0, n - 1, {}
    for axle, (ns, x) in series.items():
        order = np.argsort(ns, kind='stable')
        ns, first = np.unique(ns[order], return_index=True)
        x = np.asarray(x, dtype=float)[order[first]]
        if ns.size < 2 or not np.all(np.isfinite(x)):
            raise ValueError(f'{path}: {topics[axle]} has no usable samples (fewer than 2, or non-finite)')
        # seconds after the drive's first sample (the difference of two epoch times as floats:
        # good to 0.2 us)
        t = (ns - ns[0]) * 1e-9 + (ns[0] * 1e-9 - drive.t0)
        warnings += _timing_notes(path, topics[axle], t, fs)
        lo = max(lo, int(math.ceil(t[0] * fs - 1e-6)))
        hi = min(hi, int(math.floor(t[-1] * fs + 1e-6)))
        grid[axle] = (t, x)
    if hi - lo + 1 < 2:
        raise ValueError(f'{path}: the wheel channels do not overlap the body channels in time')
    if hi - lo + 1 < n:
        warnings.append(
            f'{path}: the wheel channels cover {(hi - lo + 1) / fs:.4g} s of the '
            f'{n / fs:.4g} s drive: the common span is used'
        )
    k = np.arange(lo, hi + 1)
    inputs = {}
    for axle, (t, x) in grid.items():
        u = np.interp(k / fs, t, x)
        inputs[axle] = u - u.mean()
    accel = {c: x[lo : hi + 1] - x[lo : hi + 1].mean() for c, x in drive.accel.items()}
    cut = dataclasses.replace(drive, t0=drive.t0 + lo / fs, accel=accel, warnings=())
    return WheelDrive(cut, inputs, kinds, topics, tuple(warnings), custom, start_ns)
