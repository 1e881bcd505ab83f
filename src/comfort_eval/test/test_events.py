"""Lift-off and stop-contact statistics against hand-made signals and a sample-by-sample count."""

import math

import numpy as np
import pytest

from comfort_eval.events import AxleEventStatistics, RideEventStatistics, event_statistics
from comfort_eval.safety import rdl_statistics


def count_by_hand(load, stop, fs):
    """The statistics by walking the samples one at a time (the independent reference)."""
    lifted_before = in_stop_before = False
    events = stop_events = run = longest = 0
    for f, s in zip(load, stop):
        lifted, in_stop = f <= 0, s != 0
        if lifted and not lifted_before:
            events += 1
        run = run + 1 if lifted else 0
        longest = max(longest, run)
        if in_stop and not in_stop_before:
            stop_events += 1
        lifted_before, in_stop_before = lifted, in_stop
    n = len(load)
    return {
        'samples': n, 'duration_s': n / fs,
        'lift_off_fraction': sum(f <= 0 for f in load) / n, 'lift_off_events': events,
        'longest_lift_off_s': longest / fs, 'min_tire_load_N': min(load),
        'bump_stop_fraction': sum(s < 0 for s in stop) / n,
        'rebound_stop_fraction': sum(s > 0 for s in stop) / n,
        'stop_fraction': sum(s != 0 for s in stop) / n, 'stop_events': stop_events,
        'max_stop_force_N': max(abs(s) for s in stop),
    }


def assert_same(actual: dict, expected: dict):
    """Equal dicts, numbers to rounding (block sums differ from one sum in the last bits)."""
    assert actual.keys() == expected.keys()
    for key, value in expected.items():
        if isinstance(value, dict):
            assert_same(actual[key], value)
        else:
            assert actual[key] == pytest.approx(value, rel=1e-12), key


LOAD = [2900.0, 2950.0, 0.0, 0.0, 1200.0, 0.0, 3100.0, 3000.0, 0.0, 0.0, 0.0, 450.0]
STOP = [0.0, -10.0, -25.0, 0.0, 0.0, 40.0, 0.0, 0.0, -5.0, -5.0, 0.0, 0.0]


def test_hand_made_signals():
    r = AxleEventStatistics(100.0).update(LOAD, STOP).result()
    assert r['samples'] == 12 and r['duration_s'] == pytest.approx(0.12)
    assert r['lift_off_fraction'] == pytest.approx(6 / 12)
    assert r['lift_off_events'] == 3
    assert r['longest_lift_off_s'] == pytest.approx(0.03)
    assert r['min_tire_load_N'] == 0.0
    assert r['bump_stop_fraction'] == pytest.approx(4 / 12)
    assert r['rebound_stop_fraction'] == pytest.approx(1 / 12)
    assert r['stop_fraction'] == pytest.approx(5 / 12)
    assert r['stop_events'] == 3
    assert r['max_stop_force_N'] == 40.0
    assert r['rdl'] is None and r['linear_rdl'] is None


@pytest.mark.parametrize('cuts', [[], [3], list(range(1, 12)), [9, 10], [2, 3, 9, 10, 11]])
def test_any_block_split_counts_the_same(cuts):
    """A lift-off running across block boundaries (even through a whole block) counts once."""
    stats = AxleEventStatistics(100.0)
    edges = [0] + cuts + [len(LOAD)]
    for lo, hi in zip(edges[:-1], edges[1:]):
        stats.update(LOAD[lo:hi], STOP[lo:hi])
    r = stats.result()
    expected = count_by_hand(LOAD, STOP, 100.0)
    for key, value in expected.items():
        assert r[key] == pytest.approx(value), key


def test_random_signals_in_random_blocks_against_the_sample_by_sample_count():
    rng = np.random.default_rng(11)
    n = 20_000
    # runs of contact and lift-off of random lengths, stops touched now and then
    load = np.repeat(rng.choice([0.0, 1.0], size=n), rng.integers(1, 40, size=n))[:n]
    load = load * rng.uniform(500, 5000, size=n)
    stop = np.repeat(rng.choice([0.0, 0.0, 0.0, -1.0, 1.0], size=n),
                     rng.integers(1, 40, size=n))[:n]
    stop = stop * rng.uniform(1, 900, size=n)
    stats = AxleEventStatistics(500.0)
    edges = np.unique(np.concatenate([[0, load.size], rng.integers(0, load.size, 200)]))
    for lo, hi in zip(edges[:-1], edges[1:]):
        stats.update(load[lo:hi], stop[lo:hi])
    r = stats.result()
    expected = count_by_hand(load.tolist(), stop.tolist(), 500.0)
    for key, value in expected.items():
        assert r[key] == pytest.approx(value, rel=1e-12), key


def test_rdl_of_the_nonlinear_ride_next_to_the_linear_estimate():
    rng = np.random.default_rng(2)
    linear = rng.normal(0, 0.8, 5000)
    nonlinear = np.maximum(linear, -1.0)
    load = 3000.0 * (1 + nonlinear)
    stats = RideEventStatistics(200.0, axles=('front',))
    for lo in range(0, 5000, 777):
        sl = slice(lo, lo + 777)
        stats.update({'front_tire_force': load[sl], 'front_rdl': nonlinear[sl]},
                     {'front_rdl': linear[sl]})
    r = stats.result()['front']
    assert_same(r['rdl'], rdl_statistics(nonlinear).as_dict())
    assert_same(r['linear_rdl'], rdl_statistics(linear).as_dict())
    assert r['rdl']['min'] == -1.0 and r['linear_rdl']['min'] < -1.0
    # the nonlinear RDL's "lift-off" (RDL <= -1) is exactly the time without tyre load
    assert r['rdl']['lift_off_fraction'] == r['lift_off_fraction']
    batch = event_statistics({'front_tire_force': load, 'front_rdl': nonlinear}, 200.0,
                             {'front_rdl': linear}, axles=('front',))
    assert_same(batch['front'], r)


def test_bad_input():
    with pytest.raises(ValueError, match='not a finite number'):
        AxleEventStatistics(100.0).update([1.0, math.nan])
    with pytest.raises(ValueError, match='stop force has 1 samples, the tyre force 2'):
        AxleEventStatistics(100.0).update([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match='no tyre force samples'):
        AxleEventStatistics(100.0).update([]).result()
    with pytest.raises(ValueError, match='sample rate'):
        AxleEventStatistics(0.0)
    with pytest.raises(ValueError, match='no rear_tire_force'):
        RideEventStatistics(100.0).update({'front_tire_force': [1.0]})


def test_on_a_nonlinear_ride():
    from halfcar_model.elements import AxleElements, NonlinearElements
    from halfcar_model.nonlinear import simulate_nonlinear
    from halfcar_model.simulate import simulate
    from halfcar_model.vehicle import load_vehicle
    from road_profile.iso8608 import RoadSpectrum
    from road_profile.synthesis import RoadStream

    v = load_vehicle()
    axle = AxleElements(tire_lift_off=True, bump_stop_travel=0.05, bump_stop_stiffness=80000.0)
    speed, fs = 40 / 3.6, 500.0
    q = RoadStream(RoadSpectrum.from_class('E'), speed / fs, seed=3).next(15_000)
    ride = simulate_nonlinear(v, NonlinearElements(axle, axle), q, fs, speed)
    linear = simulate(v, q, fs, speed)
    r = event_statistics({**ride.events, **ride.outputs}, fs, linear.outputs)
    for name in ('front', 'rear'):
        expected = count_by_hand(ride.events[f'{name}_tire_force'].tolist(),
                                 ride.events[f'{name}_stop_force'].tolist(), fs)
        for key, value in expected.items():
            assert r[name][key] == pytest.approx(value), key
        assert r[name]['lift_off_events'] > 5 and r[name]['stop_events'] > 0
        contact = ride.events[f'{name}_tire_contact']
        assert r[name]['lift_off_fraction'] == pytest.approx(1 - contact.mean())
        assert r[name]['rdl']['min'] == -1.0 and r[name]['linear_rdl']['min'] < -1.0
