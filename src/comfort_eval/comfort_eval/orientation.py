"""Rotating a measured specific force into seat axes (ISO 2631-1: x forward, y left, z up).

A seat IMU is rarely aligned with the seat. Either its mounting is known (roll, pitch, yaw of
the IMU frame in the seat frame, rad: ``f_seat = R(rpy) f_imu``), or it reports its orientation
(sensor w.r.t. a level world frame, REP 145), whose tilt (roll and pitch, not the heading)
levels the measured vector. Gravity (+g on the level frame's z: an accelerometer at rest reads
the specific force of the support) is then removed per axis.

Or neither is known, and the record's own gravity says which way is up (:func:`find_vertical`:
``--vertical auto``): the mean specific force is the vertical; a sensor mounted y-up, upside
down or tilted is rotated so that it is the seat's z. The heading is not known from gravity,
but the vibration total value does not depend on it (x and y have the same weighting and k).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ride_common.argument_error import ArgumentNote
from ride_common.constants import GRAVITY


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3): a frame rotated by roll, pitch, yaw (REP 103)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def tilt_rotations(q) -> np.ndarray:
    """Return the tilt (roll and pitch, heading removed) of orientation quaternions ``q`` (N, 4), x y z w.

    Rotations (N, 3, 3) that take a vector from the sensor frame to the level frame with the sensor's
    heading.
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    R = np.zeros((q.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cp, sp * sr, sp * cr
    R[:, 1, 1], R[:, 1, 2] = cr, -sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


def valid_orientations(q, covariance0) -> np.ndarray:
    """Which samples carry an orientation.

    orientation_covariance[0] != -1 (REP 145) and a quaternion of unit length (within 1 %).
    """
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1)
    return (np.asarray(covariance0) != -1.0) & (np.abs(norm - 1.0) < 0.01)


# -- which axis is vertical ----------------------------------------------------------------------

#: ``--vertical`` / the node's ``vertical``: from the record's gravity, a sensor axis, the IMU's
#: orientation, or the mounting rotation.
#: (+y is y: in a ROS parameter file or ``-p`` a bare y reads as true, so +y is the way to say it.)
VERTICAL_CHOICES = ('auto', 'x', 'y', 'z', '+x', '+y', '+z', '-x', '-y', '-z', 'orientation', 'mounting')
#: Units of a record's accelerations: m/s^2 (REP 145) or g (many loggers, some drivers).
UNITS = ('m/s2', 'g')
#: A record's gravity within this angle of a sensor axis is taken as that axis (the tilt
#: changes a_w by less than 0.01 %).
AXIS_SNAP_DEG = 0.5
#: Gravity (the median |specific force|) off 9.81 m/s^2 by more than this fraction is reported.
GRAVITY_TOLERANCE = 0.05
#: A given axis more than this far from the record's gravity is reported, degrees.
AXIS_TILT_WARN_DEG = 10.0
#: The mean specific force below this fraction of its median magnitude: the attitude changes.
STEADY_FRACTION = 0.9


def axis_vector(name: str) -> np.ndarray:
    """Return the unit vector of a signed sensor axis: 'x', '+y', '-z' ..."""
    sign = -1.0 if name.startswith('-') else 1.0
    v = np.zeros(3)
    v['xyz'.index(name.lstrip('+-'))] = sign
    return v


def nearest_axis(v) -> str:
    """Return the signed sensor axis ('+x' ... '-z') nearest to the direction of ``v``."""
    v = np.asarray(v, dtype=float)
    i = int(np.argmax(np.abs(v)))
    return ('+' if v[i] >= 0 else '-') + 'xyz'[i]


def angle_deg(a, b) -> float:
    """Return the angle between two vectors, degrees."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    c = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def rotation_to_z(v) -> np.ndarray:
    """Return the smallest rotation R (3, 3) with R v/|v| = +z (Rodrigues).

    The level frame that keeps the sensor's x as close as it can (the heading is not known from
    gravity). For -z, a half turn about x.
    """
    u = np.asarray(v, dtype=float) / np.linalg.norm(v)
    z = np.array([0.0, 0.0, 1.0])
    c = float(u @ z)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    w = np.cross(u, z)
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    return np.eye(3) + K + K @ K / (1.0 + c)


def rpy_from_rotation(R) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of R = Rz(yaw) Ry(pitch) Rx(roll) (:func:`rotation_from_rpy`)."""
    R = np.asarray(R, dtype=float)
    pitch = float(np.arcsin(np.clip(-R[2, 0], -1.0, 1.0)))
    return float(np.arctan2(R[2, 1], R[2, 2])), pitch, float(np.arctan2(R[1, 0], R[0, 0]))


@dataclasses.dataclass(frozen=True)
class Vertical:
    """How the seat axes (z up: ISO 2631-1's vertical) were found from a record's specific force.

    ``method`` auto | axis | orientation | mounting; ``axis`` the signed sensor axis that is
    (or is nearest to) the vertical; ``tilt_deg`` the angle between the record's gravity and
    that axis; ``residual_tilt_deg`` the angle between gravity and the seat's z after the
    rotation; ``gravity_m_s2`` the magnitude of the mean specific force; ``rotation`` R with
    f_seat = R f_sensor (None for ``orientation``: per sample).
    """

    method: str
    axis: str
    tilt_deg: float
    residual_tilt_deg: float
    gravity_m_s2: float
    rotation: np.ndarray | None
    tilt_compensated: bool
    warnings: tuple = ()

    def as_dict(self) -> dict:
        """Return the vertical as the ``vertical`` JSON block."""
        d = {'method': self.method, 'axis': self.axis, 'tilt_deg': self.tilt_deg,
             'residual_tilt_deg': self.residual_tilt_deg, 'gravity_m_s2': self.gravity_m_s2,
             'tilt_compensated': self.tilt_compensated}
        if self.rotation is not None:
            d['rotation_rpy_deg'] = [float(np.degrees(a)) for a in rpy_from_rotation(self.rotation)]
        return d


def _gravity_notes(acc: np.ndarray, units: str, what: str, has_orientation: bool = True) -> tuple[list[str], bool]:
    """Warnings on the record's gravity, and whether it carries gravity at all.

    ``has_orientation``: whether the record carries the IMU's orientation (a bag's Imu messages);
    only then is levelling each sample by it advice the user can follow.
    """
    magnitude = float(np.median(np.linalg.norm(acc, axis=1)))
    mean = float(np.linalg.norm(acc.mean(axis=0)))
    notes: list[str] = []
    if units == 'm/s2' and 0.8 < magnitude < 1.25:
        notes.append(ArgumentNote(f'{what}: the specific force is {magnitude:.3g} m/s^2 (median magnitude), about '
                                  f'1: the record looks like it is in g, not m/s^2 (evaluated as m/s^2: '
                                  f'{GRAVITY:.4g} times too low); give ', 'units', ' g'))
        return notes, True
    if magnitude < 0.3 * GRAVITY:
        notes.append(f'{what}: no gravity in the record (median |specific force| {magnitude:.3g} m/s^2): linear '
                     'acceleration with gravity removed? The vertical cannot be found from it')
        return notes, False
    if abs(magnitude / GRAVITY - 1.0) > GRAVITY_TOLERANCE:
        notes.append(f'{what}: gravity reads {magnitude:.4g} m/s^2 (median |specific force|), '
                     f'{100 * (magnitude / GRAVITY - 1):+.1f} % off {GRAVITY:.4g}: a scale or '
                     'unit error? (evaluated as recorded)')
    if mean < STEADY_FRACTION * magnitude:
        changing = (f'{what}: the mean specific force ({mean:.3g} m/s^2) is well below its typical magnitude '
                    f'({magnitude:.3g} m/s^2): the sensor\'s attitude changes during the record; the vertical from '
                    'the mean direction is an average (')
        notes.append(ArgumentNote(changing, 'use_orientation', ' levels each sample with the IMU\'s orientation)')
                     if has_orientation else
                     changing + 'the record has no orientation to level each sample with: a bag of the IMU\'s '
                     'messages with their orientation has)')
    return notes, True


def find_vertical(acc, vertical: str = 'auto', mounting_rpy=None, levelled=None, units: str = 'm/s2',
                  what: str = 'the IMU', has_orientation: bool = True) -> Vertical:
    """Return the seat frame of a record's specific force ``acc`` (N, 3), m/s^2 (gravity included).

    ``vertical``: 'auto' (the mean specific force is the vertical: the sensor is rotated so
    that it is +z, unless it is within :data:`AXIS_SNAP_DEG` of a sensor axis, then that
    axis), a signed sensor axis ('z', '-y' ...: that axis is rotated onto +z), 'mounting'
    (``mounting_rpy``, rad: f_seat = R(rpy) f_imu) or 'orientation' (``levelled``: the samples
    already levelled by the IMU's own orientation). Warnings (with figures) for units that
    look like g, no gravity, gravity off 9.81, a changing attitude, a given axis or mounting
    far from the record's gravity, and every rotation applied. ``has_orientation``: whether the
    record carries the IMU's orientation (False for a CSV record), which the advice on a changing
    attitude depends on.
    """
    if vertical not in VERTICAL_CHOICES:
        raise ValueError(f'vertical must be one of {", ".join(VERTICAL_CHOICES)}, got {vertical!r}')
    acc = np.asarray(acc, dtype=float).reshape(-1, 3)
    mean = acc.mean(axis=0)
    notes, has_gravity = _gravity_notes(acc, units, what, has_orientation)
    gravity = float(np.linalg.norm(mean))
    nearest = nearest_axis(mean) if has_gravity else '+z'
    tilt = angle_deg(mean, axis_vector(nearest)) if has_gravity else 0.0
    if vertical == 'orientation':
        level = np.asarray(levelled, dtype=float).reshape(-1, 3).mean(axis=0)
        residual = angle_deg(level, [0.0, 0.0, 1.0]) if has_gravity else 0.0
        if has_gravity and residual > AXIS_TILT_WARN_DEG:
            notes.append(ArgumentNote(f'{what}: levelled by its own orientation, gravity is still {residual:.3g} deg '
                                      'from the seat\'s z: is the orientation that of this sensor? (', 'vertical',
                                      ' auto levels by the record\'s gravity)'))
        return Vertical('orientation', nearest, tilt, residual, float(np.linalg.norm(level)), None, True,
                        tuple(notes))
    if vertical == 'mounting':
        R = rotation_from_rpy(*(mounting_rpy if mounting_rpy is not None else (0.0, 0.0, 0.0)))
        residual = angle_deg(R @ mean, [0.0, 0.0, 1.0]) if has_gravity else 0.0
        if has_gravity and residual > AXIS_TILT_WARN_DEG:
            notes.append(ArgumentNote(f'{what}: after the mounting rotation gravity is {residual:.3g} deg from the '
                                      'seat\'s z: check the angles (rad, f_seat = R f_imu; ', 'vertical',
                                      ' auto finds the tilt from the record)'))
        return Vertical('mounting', nearest, tilt, residual, gravity, R, True, tuple(notes))
    if vertical != 'auto' or not has_gravity:
        axis = vertical if vertical != 'auto' else 'z'
        axis = axis if axis.startswith(('-', '+')) else '+' + axis
        R = rotation_to_z(axis_vector(axis))
        given_tilt = angle_deg(mean, axis_vector(axis)) if has_gravity else 0.0
        if vertical == 'auto':
            notes.append(ArgumentNote(f'{what}: the sensor\'s z is taken as vertical (give ', 'vertical', ' AXIS or ',
                                      'mounting_rpy', ')'))
        elif has_gravity and given_tilt > AXIS_TILT_WARN_DEG:
            share = abs(float(mean @ axis_vector(axis))) / gravity
            notes.append(ArgumentNote(f'{what}: the given vertical {axis} carries {100 * share:.3g} % of gravity '
                                      f'({given_tilt:.3g} deg from the record\'s gravity, which is nearest {nearest}): '
                                      'is it the vertical? (', 'vertical', ' auto finds it from the record)'))
        return Vertical('axis', axis, given_tilt, given_tilt, gravity, R, False, tuple(notes))
    if tilt <= AXIS_SNAP_DEG:
        R = rotation_to_z(axis_vector(nearest))
        if nearest != '+z':
            notes.append(f'{what}: gravity is on the sensor\'s {nearest} ({tilt:.2g} deg from it): that axis is '
                         'the seat\'s z (rotated onto it; the horizontal axes keep the sensor\'s handedness)')
        return Vertical('auto', nearest, tilt, tilt, gravity, R, False, tuple(notes))
    R = rotation_to_z(mean)
    notes.append(f'{what}: gravity is {tilt:.3g} deg from the sensor\'s {nearest}: rotated so that it is the seat\'s '
                 'z (tilt compensated from the mean direction; the heading is the sensor\'s x, projected)')
    return Vertical('auto', nearest, tilt, 0.0, gravity, R, True, tuple(notes))


def level_by_orientation(acc, orientation, covariance0, yaw: float = 0.0) -> tuple[np.ndarray, int]:
    """Level the specific force sample by sample by the IMU's orientation.

    The specific force (N, 3) levelled sample by sample by the IMU's orientation (its roll and
    pitch; then ``yaw`` about the vertical), and how many samples had no valid orientation
    (those left as measured).
    """
    acc = np.asarray(acc, dtype=float).reshape(-1, 3)
    R = tilt_rotations(orientation)
    ok = valid_orientations(orientation, covariance0 if covariance0 is not None else np.zeros(len(acc)))
    R[~ok] = np.eye(3)
    level = np.einsum('nij,nj->ni', R, acc)
    return level @ rotation_from_rpy(0.0, 0.0, yaw).T, int(np.count_nonzero(~ok))
