"""Road-free ``ridecomfort identify`` (issue 24) on bags: drives of a perturbed vehicle with
noise and gain errors written by the project's writer, noise-free ones written by rosbags (an
independent writer); a mixed axle set; missing channels and bad parameters are one line. The
references are the perturbed vehicles' true values (the helpers of the library's tests,
src/ride_analysis/test/test_roadfree.py)."""

from __future__ import annotations

import numpy as np
import pytest
from test_roadfree import DRIVES, assert_accurate, errors, gain_errors, perturbed
from test_validate_identify import assert_one_line_error, cli, cli_json

from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle, load_vehicle
from ride_analysis.drive_bags import IMU_CHANNELS, simulated_drive, write_drive_bag
from ride_common.constants import GRAVITY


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
