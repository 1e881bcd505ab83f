"""Road-free ``identify`` (issue 24): perturbed vehicles driven over synthetic roads that the
identification is never given, their sensors read as real ones are (each channel through the
same anti-alias filter, noise on every channel including the wheel sensors, +-1 % gain errors),
at 200 and 500 Hz, over ISO classes B-D at several speeds. The references are the perturbed
vehicles' true values: recovered within 2 % (stiffness) and 3 % (damping), the 95 % intervals
covering them in most trials; with suspension travel sensors in place of the hub
accelerometers too; bags of the project's writer and of rosbags (an independent writer)."""

from __future__ import annotations

import numpy as np
import pytest
from test_validate_identify import assert_one_line_error, cli, cli_json

from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle, load_vehicle
from ride_analysis.drive_bags import (
    IMU_CHANNELS,
    TRAVEL_CHANNELS,
    as_wheel_drive,
    simulated_drive,
    write_drive_bag,
)
from ride_analysis.roadfree import identify_road_free
from ride_common.constants import GRAVITY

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


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Drives of a perturbed vehicle (front stiffness -15 %, rear damping +20 %) with noise and
    gain errors, as the recorder writes them (project writer), and noise-free drives written
    by rosbags."""
    root = tmp_path_factory.mktemp('roadfree')
    v = default_vehicle()
    truth = v.replace(front_suspension_stiffness=0.85 * v.front_suspension_stiffness,
                      rear_suspension_damping=1.2 * v.rear_suspension_damping)
    gains = gain_errors(11)
    noisy = [
        write_drive_bag(root / f'noisy_{road}{kmh:g}',
                        simulated_drive(truth, road, kmh, 200.0, 30.0, seed=i, gains=gains),
                        vehicle_id='car7')
        for i, (road, kmh) in enumerate(DRIVES[:2])
    ]
    clean = [
        write_rosbags_bag(root / f'clean_{road}{kmh:g}',
                          simulated_drive(truth, road, kmh, 500.0, 20.0, seed=20 + i, noise={},
                                          oversample=4))
        for i, (road, kmh) in enumerate(DRIVES[1:])
    ]
    return {'root': root, 'truth': truth, 'noisy': noisy, 'clean': clean}


def write_rosbags_bag(path, sim):
    """The drive written and serialised by rosbags (standing in for ros2 bag record): the five
    IMUs and the suspension joints of /vehicle/axles; no /vehicle/state (the speed is not needed)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Imu, JointState = T['sensor_msgs/msg/Imu'], T['sensor_msgs/msg/JointState']
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Vec, Quat = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    z9 = np.zeros(9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        imus = {name: w.add_connection('/' + topic, 'sensor_msgs/msg/Imu', typestore=store)
                for name, (_, topic, _) in IMU_CHANNELS.items()}
        axles = w.add_connection('/vehicle/axles', 'sensor_msgs/msg/JointState', typestore=store)
        for i, ns in enumerate(sim.stamps_ns.tolist()):
            header = Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='')
            for name, conn in imus.items():
                msg = Imu(header=header, orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                          orientation_covariance=z9, angular_velocity=Vec(x=0.0, y=0.0, z=0.0),
                          angular_velocity_covariance=z9,
                          linear_acceleration=Vec(x=0.0, y=0.0,
                                                  z=float(sim.channels[name][i] + GRAVITY)),
                          linear_acceleration_covariance=z9)
                w.write(conn, ns + 20_000, store.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
            js = JointState(header=header, name=['front_suspension', 'rear_suspension'],
                            position=np.array([sim.channels['front_travel'][i],
                                               sim.channels['rear_travel'][i]]),
                            velocity=np.zeros(0), effort=np.zeros(0))
            w.write(axles, ns + 30_000, store.serialize_cdr(js, 'sensor_msgs/msg/JointState'))
    return path


def test_cli_road_free_contract_and_vehicle_file(bags):
    out = bags['root'] / 'identified.yaml'
    r = cli_json('identify', '--bags', *bags['noisy'], '--write-vehicle', out)
    assert r['method'] == 'road-free' and r['road_source'] is None and not r['less_accurate']
    assert_accurate(r, bags['truth'])
    assert set(r['identified']) == set(SUSPENSION_NAMES) == set(r['interval_95'])
    for name, (lo, hi) in r['interval_95'].items():
        assert lo < r['identified'][name] < hi
    assert set(r['residual']) == {'seat', 'front_body', 'rear_body'}
    assert all(0 < x < 0.3 for x in r['residual'].values())
    aw = r['seat_aw']
    assert set(aw) == {'test', 'identified', 'initial'} and len(aw['test']) == 2
    for test, identified in zip(aw['test'], aw['identified']):
        assert identified == pytest.approx(test, rel=0.02)
    for d in r['drives']:
        assert d['wheel_sensors']['front'] == {'sensor': 'imu', 'topic': '/vehicle/wheel/front/imu'}
        assert d['speed_source'] == 'bag'
    written = load_vehicle(out)
    for name, value in r['identified'].items():
        assert getattr(written, name) == pytest.approx(value, rel=1e-12)
    assert 'any road (road-free)' in out.read_text()
    # the same bags with the suspension travel instead of the hub accelerometers
    t = cli_json('identify', '--bags', *bags['noisy'], '--wheel-sensors', 'travel')
    assert_accurate(t, bags['truth'])
    assert {d['wheel_sensors']['rear']['sensor'] for d in t['drives']} == {'travel'}
    # the seat on request
    s = cli_json('identify', '--bag', bags['noisy'][1], '--parameters',
                 'front_suspension_stiffness,rear_suspension_damping,seat_stiffness,seat_damping')
    assert s['identified']['seat_stiffness'] == pytest.approx(bags['truth'].seat_stiffness, rel=0.03)
    assert s['identified']['seat_damping'] == pytest.approx(bags['truth'].seat_damping, rel=0.05)
    # the human table
    status, text, _ = cli('identify', '--bag', bags['noisy'][0])
    assert status == 0 and text.startswith('road-free') and 'sensor gains' in text


def test_rosbags_bags_without_state_noise_free(bags):
    """rosbags wrote them (no /vehicle/state: the speed is not needed); noise-free, 500 Hz: the
    hub IMUs and the travel sensors both recover the vehicle within 0.3 %."""
    for sensors in ('imu', 'travel'):
        r = cli_json('identify', '--bags', *bags['clean'], '--wheel-sensors', sensors)
        e = errors(r, bags['truth'])
        assert max(abs(x) for x in e.values()) < 0.003, (sensors, e)
        assert [d['speed_source'] for d in r['drives']] == ['none', 'none']


def test_missing_wheel_channels_and_bad_parameters_are_one_line(bags, tmp_path):
    sim = simulated_drive(default_vehicle(), 'C', 30.0, 200.0, 20.0, seed=3)
    body_only = write_drive_bag(tmp_path / 'body_only', sim, channels=('seat', 'front_body', 'rear_body'))
    assert_one_line_error(cli('identify', '--bag', body_only), '/vehicle/wheel/front/imu',
                          '/vehicle/wheel/rear/imu', '/vehicle/axles')
    one_wheel = write_drive_bag(tmp_path / 'one_wheel', sim,
                                channels=('seat', 'front_body', 'rear_body', 'front_wheel'))
    assert_one_line_error(cli('identify', '--bag', one_wheel, '--wheel-sensors', 'imu'),
                          '/vehicle/wheel/rear/imu')
    seat_only = write_drive_bag(tmp_path / 'seat_only', sim,
                                channels=('seat', 'front_wheel', 'rear_wheel'))
    assert_one_line_error(cli('identify', '--bag', seat_only), '/vehicle/body/front/imu')
    noisy = bags['noisy'][0]
    assert_one_line_error(cli('identify', '--bag', noisy, '--parameters', 'front_tire_stiffness'),
                          'front_tire_stiffness', 'not in the road-free model')
    assert_one_line_error(cli('identify', '--bag', noisy, '--road', 'iso:C', '--wheel-sensors',
                              'travel'), '--wheel-sensors')
    short = write_drive_bag(tmp_path / 'short', simulated_drive(default_vehicle(), 'C', 30.0,
                                                                 200.0, 2.0, seed=3))
    assert_one_line_error(cli('identify', '--bag', short), 'road-free identification', 'needs at least')


def test_a_mixed_axle_set_and_a_partial_wheel_recording(tmp_path):
    """Front hub IMU, rear travel sensor (the rear IMU is missing): 'auto' takes what each axle
    has. Hub IMUs recorded from 3 s into the drive on, the front one with 10 samples lost: the
    drive is cut to the common span, the gap read across, and both said."""
    from ride_analysis.measured_drive import read_drive
    from ride_analysis.wheel_drive import read_wheel_drive
    from ride_bag import BagWriter
    from ride_bag.cdr.encode import imu_messages

    v = perturbed(9)
    sim = simulated_drive(v, 'C', 36.0, 200.0, 30.0, seed=9, gains=gain_errors(9))
    bag = write_drive_bag(tmp_path / 'mixed', sim,
                          channels=('seat', 'front_body', 'rear_body', 'front_wheel', 'rear_travel'))
    r = cli_json('identify', '--bag', bag)
    d = r['drives'][0]
    assert d['wheel_sensors']['front']['sensor'] == 'imu'
    assert d['wheel_sensors']['rear']['sensor'] == 'travel'
    assert_accurate(r, v)
    late = 600
    with BagWriter(tmp_path / 'late') as w:
        for name, (_, topic, frame) in IMU_CHANNELS.items():
            keep = np.arange(late if 'wheel' in name else 0, sim.stamps_ns.size)
            if name == 'front_wheel':
                keep = keep[(keep < 3000) | (keep >= 3010)]
            ns = sim.stamps_ns[keep]
            force = np.zeros((ns.size, 3))
            force[:, 2] = sim.channels[name][keep] + GRAVITY
            w.add_topic('/' + topic, 'sensor_msgs/msg/Imu')
            for stamp, data in zip(ns.tolist(), imu_messages(ns, force, frame_id=frame)):
                w.write('/' + topic, data, stamp)
    wd = read_wheel_drive(tmp_path / 'late')
    assert wd.drive.samples == sim.stamps_ns.size - late
    assert any('cover 27 s of the 30 s drive' in w for w in wd.warnings), wd.warnings
    assert any('/vehicle/wheel/front/imu has 1 gaps (0.055 s)' in w for w in wd.warnings), wd.warnings
    assert not any('samples at' in w for w in wd.warnings)
    full = read_drive(tmp_path / 'late', 36.0)
    seat = full.accel['seat'][late:]
    np.testing.assert_allclose(wd.drive.accel['seat'], seat - seat.mean(), atol=1e-12)
    wheel = sim.channels['rear_wheel'][late:]
    np.testing.assert_allclose(wd.inputs['rear'], wheel - wheel.mean(), atol=1e-9)


def test_a_wheel_channel_at_another_rate_is_said():
    from ride_analysis.wheel_drive import _timing_notes

    notes = _timing_notes('bag', '/vehicle/wheel/rear/imu', np.arange(0, 10, 1 / 500), 200.0)
    assert len(notes) == 1 and 'samples at 500 Hz, the body IMUs at 200 Hz' in notes[0]
    assert _timing_notes('bag', 'x', np.arange(0, 10, 1 / 200), 200.0) == []
