"""Road-free identification (issue 24), the library: perturbed vehicles driven over synthetic
roads that the identification is never given, their sensors read as real ones are (each
channel through the same anti-alias filter, noise on every channel including the wheel
sensors, +-1 % gain errors), at 200 and 500 Hz, over ISO classes B-D at several speeds. The
references are the perturbed vehicles' true values: recovered within 2 % (stiffness) and 3 %
(damping), the 95 % intervals covering them in most trials; with suspension travel sensors in
place of the hub accelerometers too. ``identify`` on bags (the project's writer's and
rosbags') is src/ridecomfort/test/test_roadfree_cli.py."""

from __future__ import annotations

import numpy as np
import pytest

from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle
from ride_analysis.drive_bags import TRAVEL_CHANNELS, as_wheel_drive, simulated_drive
from ride_analysis.roadfree import identify_road_free

#: Each trial: three drives, class, speed (km/h); 30 s each.
DRIVES = (('B', 20.0), ('C', 30.0), ('D', 40.0))
IMU_GAINS = ('seat', 'front_body', 'rear_body', 'front_wheel', 'rear_wheel')


def perturbed(seed: int, spread: float = 0.2):
    """The default vehicle with each suspension value off by up to +-``spread``."""
    v = default_vehicle()
    factors = 1 + np.random.default_rng(seed).uniform(-spread, spread, 4)
    return v.replace(**{n: f * getattr(v, n) for n, f in zip(SUSPENSION_NAMES, factors)})


def gain_errors(seed: int, imu: float = 0.01, travel: float = 0.002) -> dict:
    """+-``imu`` on every accelerometer, +-``travel`` on the travel sensors (calibrated against
    a known travel), signs from ``seed``; the same on every drive of a vehicle."""
    signs = np.random.default_rng(1000 + seed).choice([-1.0, 1.0], 7)
    sizes = [imu] * len(IMU_GAINS) + [travel] * len(TRAVEL_CHANNELS)
    return {c: 1 + s * e for c, s, e in zip(IMU_GAINS + tuple(TRAVEL_CHANNELS), signs, sizes)}


def trial(seed: int, sensors: str, fs: float, duration: float = 30.0, drives=DRIVES):
    truth = perturbed(seed)
    gains = gain_errors(seed)
    wheel = [
        as_wheel_drive(
            simulated_drive(truth, road, kmh, fs, duration, seed=10 * seed + i, gains=gains),
            sensors,
            f'{road}{kmh:g}',
        )
        for i, (road, kmh) in enumerate(drives)
    ]
    return truth, identify_road_free(default_vehicle(), wheel)


def errors(result, truth) -> dict:
    """Relative errors of the identified values: of the ``identify --json`` document, or of
    the identified vehicle of a library result (which must hold its ``identified`` values)."""
    if isinstance(result, dict):
        return {n: result['identified'][n] / getattr(truth, n) - 1.0 for n in result['parameters']}
    found = {n: getattr(result.identified_vehicle, n) for n in result.parameters}
    assert found == result.identified
    return {n: value / getattr(truth, n) - 1.0 for n, value in found.items()}


def covered(result, truth) -> list[bool]:
    return [lo <= getattr(truth, n) <= hi for n, (lo, hi) in result.interval_95.items()]


def assert_accurate(result, truth):
    e = errors(result, truth)
    for name, err in e.items():
        assert abs(err) < (0.02 if 'stiffness' in name else 0.03), e


@pytest.mark.parametrize(
    'sensors, fs, seeds',
    [('imu', 200.0, (0, 1, 2)), ('imu', 500.0, (3,)), ('travel', 200.0, (4, 5))],
)
def test_perturbed_vehicles_on_roads_never_given(sensors, fs, seeds):
    """Three drives per vehicle (classes B, C, D at 20, 30, 40 km/h), noise on every channel,
    gain errors: every value within 2 % / 3 %, and the intervals cover most of them (the
    coverage over many seeds is in docs/validate.md: benchmarks/roadfree_coverage.py)."""
    hits = []
    for seed in seeds:
        truth, r = trial(seed, sensors, fs)
        assert r.method == 'road-free' and r.parameters == list(SUSPENSION_NAMES)
        assert_accurate(r, truth)
        hits += covered(r, truth)
        # the hub IMUs' and the seat's gains against the body IMUs are found
        gains = gain_errors(seed)
        body = np.sqrt(gains['front_body'] * gains['rear_body'])
        seat = r.sensor_gain['seat']['value']
        assert seat == pytest.approx(gains['seat'] / body, abs=0.006)
        if sensors == 'imu':
            for axle in ('front', 'rear'):
                g = r.sensor_gain[f'{axle}_wheel']['value']
                assert g == pytest.approx(gains[f'{axle}_wheel'] / gains[f'{axle}_body'], abs=0.006)
        else:
            assert set(r.sensor_gain) == {'seat'}      # a travel sensor's is not fitted
        assert 0.7 < r.fit_statistic < 1.5              # the model explains the drives
        assert not r.warnings
    assert np.mean(hits) >= 0.6, hits


def test_consistent_under_input_noise_where_least_squares_is_not():
    """Ten times the hub accelerometers' noise (2 m/s^2 RMS): the estimate stays within its
    interval of the truth, while fitting the same output error in the least-squares sense (what
    an H1 transmissibility fit does) is biased by the input noise: springs softer by over 10 %."""
    truth = perturbed(7)
    noise = {'seat': 0.05, 'front_body': 0.05, 'rear_body': 0.05,
             'front_wheel': 2.0, 'rear_wheel': 2.0}
    drives = [
        as_wheel_drive(simulated_drive(truth, road, kmh, 200.0, 30.0, seed=70 + i, noise=noise))
        for i, (road, kmh) in enumerate(DRIVES)
    ]
    r = identify_road_free(default_vehicle(), drives, fit_gains=False)
    for name, (lo, hi) in r.interval_95.items():
        assert lo <= getattr(truth, name) <= hi, (name, lo, hi, getattr(truth, name))
    assert_accurate(r, truth)
    # least squares of the same output error, each channel scaled by its power
    import scipy.optimize

    from ride_analysis.roadfree import RoadFreeFit

    fits = [RoadFreeFit(d, (0.5, 30.0)) for d in drives]
    v0 = default_vehicle()

    def residual(x):
        v = v0.replace(**{n: getattr(v0, n) * np.exp(a) for n, a in zip(SUSPENSION_NAMES, x)})
        e = [fit.errors(v, {})[0] / np.abs(fit.Y).std(axis=1, keepdims=True) for fit in fits]
        e = np.concatenate([x.ravel() for x in e])
        return np.concatenate((e.real, e.imag))

    ls = np.exp(scipy.optimize.least_squares(residual, np.zeros(4)).x)
    ls_errors = {n: f * getattr(v0, n) / getattr(truth, n) - 1 for n, f in zip(SUSPENSION_NAMES, ls)}
    # softer: the input noise in the residual, -H N_u, is smaller where |H| is
    for name in ('front_suspension_stiffness', 'rear_suspension_stiffness'):
        assert ls_errors[name] < -0.1, ls_errors


def test_a_wheel_channel_at_another_rate_is_said():
    from ride_analysis.wheel_drive import _timing_notes

    notes = _timing_notes('bag', '/vehicle/wheel/rear/imu', np.arange(0, 10, 1 / 500), 200.0)
    assert len(notes) == 1 and 'samples at 500 Hz, the body IMUs at 200 Hz' in notes[0]
    assert _timing_notes('bag', 'x', np.arange(0, 10, 1 / 200), 200.0) == []
