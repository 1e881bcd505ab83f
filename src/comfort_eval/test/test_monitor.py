"""The seat monitor without ROS: rate estimation, seat axes, bad samples, batch equality."""

import math

import numpy as np
import pytest

from comfort_eval.evaluator import evaluate, evaluate_axes
from comfort_eval.monitor import MonitorSettings, SeatMonitor
from comfort_eval.orientation import rotation_from_rpy, tilt_rotations, valid_orientations
from comfort_eval.timebase import RateEstimator, estimate_rate, rate_from_steps

G = 9.80665


def test_rate_of_clean_stamps_is_exact():
    assert estimate_rate(np.arange(1000) / 200.0) == 200.0
    assert estimate_rate(np.arange(1000) / 1000.0 + 12345.0) == 1000.0


@pytest.mark.parametrize('seed', range(5))
def test_jittery_stamps_give_the_rate_within_a_fraction_of_a_percent(seed):
    """+-2 ms of uniform jitter on a 5 ms period: the median step alone is off by several
    percent over 200 steps (its standard error is about 3 %); the estimate is within 0.5 %."""
    rng = np.random.default_rng(seed)
    t = np.arange(201) / 200.0 + rng.uniform(-0.002, 0.002, 201)
    assert rate_from_steps(np.diff(t)) == pytest.approx(200.0, rel=0.005)


def test_gaps_do_not_bias_the_rate():
    t = np.delete(np.arange(1000) / 100.0, np.s_[100:140])    # 40 samples missing
    assert estimate_rate(t) == 100.0


def test_rate_estimator_holds_until_a_window_and_follows_a_lasting_change():
    est = RateEstimator(window=50)
    est.push(np.arange(30) / 200.0)
    assert est.fs is None
    est.push(np.arange(30, 60) / 200.0)
    assert est.fs == 200.0 and not est.changed()
    rng = np.random.default_rng(3)
    jittery = np.arange(60, 400) / 200.0 + rng.uniform(-0.002, 0.002, 340)
    for block in np.array_split(jittery, 17):
        est.push(block)
        assert not est.changed()                 # jitter is not a change of rate
    later = jittery[-1] + np.arange(1, 200) / 100.0
    changes = 0
    for block in np.array_split(later, 10):
        est.push(block)
        changes += est.changed()
    assert changes == 1 and est.fs == 100.0


def test_rotation_from_rpy_rolls_gravity_as_the_closed_form():
    """An accelerometer rolled by phi about x reads g (0, sin phi, cos phi) at rest:
    f_imu = R^T (0, 0, g) with R = Rx(phi)."""
    phi = math.radians(20)
    R = rotation_from_rpy(phi, 0.0, 0.0)
    assert R.T @ [0, 0, G] == pytest.approx([0.0, G * math.sin(phi), G * math.cos(phi)])
    # yaw then pitch then roll: Rz(90 deg) takes x to y
    assert rotation_from_rpy(0.0, 0.0, math.pi / 2) @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-12)
    assert np.linalg.det(rotation_from_rpy(0.3, -0.2, 1.1)) == pytest.approx(1.0)


def test_tilt_levels_a_tilted_reading_and_drops_the_heading():
    roll, pitch, yaw = 0.2, -0.3, 1.0
    R = rotation_from_rpy(roll, pitch, yaw)
    # quaternion of R (x y z w), from the closed form of an rpy rotation
    cr, sr, cp, sp, cy, sy = (f(x / 2) for x in (roll, pitch, yaw) for f in (math.cos, math.sin))
    q = np.array([[sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                   cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy]])
    f_level = np.array([0.0, 0.0, G])
    f_imu = R.T @ f_level
    levelled = tilt_rotations(q)[0] @ f_imu
    assert levelled == pytest.approx(f_level, abs=1e-9)
    assert valid_orientations(q, [0.0]).tolist() == [True]
    assert valid_orientations(q, [-1.0]).tolist() == [False]           # REP 145: unknown
    assert valid_orientations(2 * q, [0.0]).tolist() == [False]        # not a unit quaternion


def test_monitor_equals_batch_and_skips_bad_samples():
    rng = np.random.default_rng(1)
    n = 1500
    t = np.arange(n) / 200.0
    a = 0.5 * np.sin(2 * np.pi * 6 * t) + 0.2 * rng.normal(size=n)
    acc = np.column_stack([np.zeros(n), np.zeros(n), a + G])
    acc[[100, 800, 1200], 2] = [np.nan, np.inf, 1e300]
    keep = np.ones(n, bool)
    keep[[100, 800, 1200]] = False
    m = SeatMonitor(MonitorSettings())
    for block in np.array_split(np.arange(n), 37):
        m.feed(t[block], acc[block])
    s = m.summary()
    assert s['stamps']['rejected'] == 3 and s['samples'] == n - 3
    assert s['fs_hz'] == 200.0 and s['rate']['estimated']
    assert s['aw'] == pytest.approx(evaluate(a[keep], 200.0).aw, rel=1e-12)


def test_monitor_three_axes_with_a_mounting_rotation():
    rng = np.random.default_rng(2)
    n = 800
    seat = rng.normal(size=(n, 3)) * [0.2, 0.3, 0.5]
    rpy = (0.1, -0.25, 0.4)
    f_imu = (seat + [0, 0, G]) @ rotation_from_rpy(*rpy)
    m = SeatMonitor(MonitorSettings(axes='xyz', sample_rate_hz=100.0, mounting_rpy=rpy))
    m.feed(np.arange(n) / 100.0, f_imu)
    ref = evaluate_axes({'x': seat[:, 0], 'y': seat[:, 1], 'z': seat[:, 2]}, 100.0)
    assert m.summary()['aw'] == pytest.approx(ref.aw, rel=1e-9)


def test_axes_setting_is_checked():
    with pytest.raises(ValueError, match='distinct letters'):
        MonitorSettings(axes='zz')
    assert MonitorSettings(axes='zx').axes == 'xz'
