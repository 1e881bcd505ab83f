"""Rotating a measured specific force into seat axes (ISO 2631-1: x forward, y left, z up).

A seat IMU is rarely aligned with the seat. Either its mounting is known (roll, pitch, yaw of
the IMU frame in the seat frame, rad: ``f_seat = R(rpy) f_imu``), or it reports its orientation
(sensor w.r.t. a level world frame, REP 145), whose tilt (roll and pitch, not the heading)
levels the measured vector. Gravity (+g on the level frame's z: an accelerometer at rest reads
the specific force of the support) is then removed per axis.
"""

from __future__ import annotations

import numpy as np


def rotation_from_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (3, 3): a frame rotated by roll, pitch, yaw (REP 103)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def tilt_rotations(q) -> np.ndarray:
    """The tilt (roll and pitch, heading removed) of orientation quaternions ``q`` (N, 4), x y z w:
    rotations (N, 3, 3) that take a vector from the sensor frame to the level frame with the
    sensor's heading."""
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
    """Which samples carry an orientation: orientation_covariance[0] != -1 (REP 145) and a
    quaternion of unit length (within 1 %)."""
    q = np.asarray(q, dtype=float).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1)
    return (np.asarray(covariance0) != -1.0) & (np.abs(norm - 1.0) < 0.01)
