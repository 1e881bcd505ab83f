"""End to end: the graph as separate processes (road, vehicle, comfort, optimiser, recorder).

Drive an ISO road, optimise through the service (applied to the running vehicle node), drive
again; the live comfort numbers equal an offline batch simulation and evaluation of the same
road with the same vehicles, nothing is lost, and the recorded bags analyse to the same.
"""

import numpy as np
from offline import offline_drive
import pytest

from comfort_eval.bag_analysis import analyze_bag
from halfcar_model.vehicle import load_vehicle
from ride_common.units import from_kmh
from ridecomfort.graph.definition import FAST_ROAD_PARAMETERS
from ridecomfort.graph.drives import Drives, RoadSpec
from ridecomfort.graph.session import road_samples


def offline(vehicle, road: RoadSpec):
    return offline_drive(vehicle, road.road_class, road.seed, road.speed_kmh, road.sample_rate_hz, road.length_m)


def test_drive_optimize_drive(tmp_path):
    road = RoadSpec(source='iso', road_class='C', seed=4, speed_kmh=30.0, sample_rate_hz=200.0, length_m=150.0)
    vehicle = load_vehicle()
    with Drives(tmp_path, record=True, log=lambda s: None, optimizer_parameters={'grid': 6}) as drives:
        before = drives.drive('before', road, vehicle, timeout=120)
        result = drives.optimize()
        after = drives.drive('after', road, vehicle, timeout=120)
    ride, ref = offline(vehicle, road)
    assert before['samples'] == ride.t.size                         # nothing lost
    for key in ('aw', 'mtvv', 'vdv'):
        assert before[key] == pytest.approx(ref[key], rel=1e-9), key
    optimum = vehicle.replace(**result['optimum']['parameters'])
    ride_after, ref_after = offline(optimum, road)
    assert after['samples'] == ride_after.t.size
    assert after['aw'] == pytest.approx(ref_after['aw'], rel=1e-9)
    assert after['aw'] < before['aw']
    rdl = np.sqrt(np.mean(ride_after.outputs['rear_rdl'] ** 2))
    assert after['rdl']['rear']['rms'] == pytest.approx(rdl, rel=1e-9)
    for label, live in (('before', before), ('after', after)):
        # each drive timed from its own first road sample to its own last evaluated one (the
        # second drive ends at the same stamp as the first: its latched report is not its end);
        # None only when the runner had not yet discovered the comfort node when the drive ended
        # (session.drive_end): not measured rather than a repeat's later time
        wall = live['drive']['wall_s']
        assert wall is None or (wall > 0 and live['drive']['real_time_factor'] > 0), live['drive']
        assert (wall is None) == bool(live['drive']['warnings']), live['drive']    # untimed: said why
        bag = analyze_bag(tmp_path / f'bag_{label}')
        counts = {t['name']: t['count'] for t in bag.topics}
        assert counts['/vehicle/seat/imu'] == live['samples']        # recorded without loss
        # a fast drive's road goes in the graph's larger blocks (the node's own default is 50)
        samples = road_samples(road.length_m, from_kmh(road.speed_kmh), road.sample_rate_hz)
        assert counts['/road/profile'] == -(-samples // FAST_ROAD_PARAMETERS['block_size'])
        assert bag.seat['aw'] == pytest.approx(live['aw'], rel=1e-9)
        for axle in ('front', 'rear'):                                 # the hub IMUs too
            assert counts[f'/vehicle/wheel/{axle}/imu'] == live['samples']
    # road-free identify on the graph's bag, from a vehicle 20 % off: the road is not given
    from ride_analysis.roadfree import identify_road_free
    from ride_analysis.wheel_drive import read_wheel_drive
    names = ('front_suspension_stiffness', 'rear_suspension_stiffness', 'front_suspension_damping',
             'rear_suspension_damping')
    start = vehicle.replace(**{n: (1.2 if i % 2 else 0.8) * getattr(vehicle, n) for i, n in enumerate(names)})
    r = identify_road_free(start, [read_wheel_drive(tmp_path / 'bag_before')])
    for n in names:   # the hub IMUs sampled without an anti-alias filter: ~1 % (docs/validate.md)
        found = getattr(r.identified_vehicle, n)
        assert found == pytest.approx(getattr(vehicle, n), rel=0.02 if 'stiff' in n else 0.03), n
