"""Ride-safety statistics against closed forms for sines and a Gaussian."""

import math

import numpy as np
import pytest
import scipy.stats

from comfort_eval.safety import deflection_statistics, gaussian_lift_off_fraction, rdl_statistics


def sine(amplitude, n=200_000, cycles=50):
    return amplitude * np.sin(2 * np.pi * cycles * np.arange(n) / n)


def test_rdl_of_a_sine():
    """RDL = 1.25 sin: the tyre load (1 + RDL) F_static is <= 0 while sin <= -0.8: an arc
    pi - 2 asin 0.8 of each 2 pi, a fraction (pi/2 - asin 0.8)/pi of the time, and |RDL| >= 1 twice as long."""
    s = rdl_statistics(sine(1.25))
    p = (math.pi / 2 - math.asin(0.8)) / math.pi
    assert s.lift_off_fraction == pytest.approx(p, abs=1e-3)
    assert s.abs_ge_1_fraction == pytest.approx(2 * p, abs=1e-3)
    assert s.rms == pytest.approx(1.25 / math.sqrt(2), rel=1e-6)
    assert s.max == pytest.approx(1.25, rel=1e-6) and s.min == pytest.approx(-1.25, rel=1e-6)
    assert s.max_abs == pytest.approx(1.25, rel=1e-6) and s.lift_off is True


def test_rdl_below_one_never_lifts_off():
    s = rdl_statistics(sine(0.4))
    assert s.lift_off_fraction == 0.0 and s.abs_ge_1_fraction == 0.0 and s.lift_off is False


def test_rdl_per_axle_and_gaussian_counterpart():
    rng = np.random.default_rng(0)
    front, rear = 0.3 * rng.normal(size=400_000), 0.6 * rng.normal(size=400_000)
    s = rdl_statistics({'front': front, 'rear': rear})
    assert set(s) == {'front', 'rear'}
    for axle, sigma in (('front', 0.3), ('rear', 0.6)):
        expected = scipy.stats.norm.cdf(-1 / sigma)
        assert s[axle].lift_off_fraction == pytest.approx(expected, rel=0.05, abs=2e-5)
        assert float(gaussian_lift_off_fraction(sigma)) == pytest.approx(expected, rel=1e-12)


def test_deflection_of_a_sine():
    d = deflection_statistics(sine(0.02))            # 3 sigma = 3 * 0.02 / sqrt 2 = 0.0424 m
    assert d.rms == pytest.approx(0.02 / math.sqrt(2), rel=1e-6)
    assert d.three_sigma == pytest.approx(0.06 / math.sqrt(2), rel=1e-6)
    assert d.max_abs == pytest.approx(0.02, rel=1e-6)
    assert d.allowable_travel == 0.03 and d.within_travel is False and d.max_within_travel is True
    assert d.utilization == pytest.approx(0.06 / math.sqrt(2) / 0.03, rel=1e-6)
    ok = deflection_statistics(sine(0.02), allowable_travel=0.05)
    assert ok.within_travel is True and ok.exceedance_fraction == 0.0
    tight = deflection_statistics(sine(0.02), allowable_travel=0.01)      # |sin| > 0.5: 2/3 of the time
    assert tight.exceedance_fraction == pytest.approx(2 / 3, abs=1e-3)


@pytest.mark.parametrize('fn, arg, message', [
    (rdl_statistics, [], 'no RDL samples'),
    (rdl_statistics, [0.1, float('nan')], 'RDL sample 1 is not a finite number'),
    (deflection_statistics, [0.1], None),
])
def test_bad_input(fn, arg, message):
    if message is None:
        with pytest.raises(ValueError, match='allowable travel'):
            fn(arg, allowable_travel=0.0)
    else:
        with pytest.raises(ValueError, match=message):
            fn(arg)
