"""``ridecomfort validate`` and ``identify`` on "measured" drives made here (issue 14).

The drives: a perturbed vehicle (front suspension stiffness -15 %, rear damping +20 %) driven
by the time-domain simulation over the shipped measured road at 20, 30 and 40 km/h; the seat
and body accelerations written as sensor_msgs/Imu (gravity included) with /vehicle/state
(the road_travel velocity), once with the project's writer after adding sensor noise
(0.05 m/s^2 RMS, white) and a 1 % gain error per sensor, once noise-free with rosbags (an
independent writer and serialiser); 30 s at 200 Hz (noise-free: 20 s). The references are
the perturbed vehicle's true values: identify recovers them within 5 % (stiffness) / 10 %
(damping) from the noisy drives and 0.5 % from the noise-free ones; validate of the
unperturbed vehicle over the measured road gives MR a_w within 2 % of the test and SR
further off.
"""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest

from halfcar_model.ride import drive
from halfcar_model.vehicle import SUSPENSION_NAMES, default_vehicle, load_vehicle
from ride_common.constants import GRAVITY
from road_profile.measured import default_measured_road
from road_profile.roads import Road, parse_road
from road_profile.roads import profile_road as _profile_road

FS = 200.0
SPEEDS_KMH = (20.0, 30.0, 40.0)
DURATION_S = 30.0
CLEAN_S = 20.0  # the noise-free drives: enough for the exact fit
NOISE = 0.05  # m/s^2 RMS, white: a MEMS accelerometer at 200 Hz
GAINS = {'seat': 1.01, 'front_body': 0.99, 'rear_body': 1.01}
T0_NS = 1_750_000_000 * 10**9
TOPICS = {
    'seat': '/vehicle/seat/imu',
    'front_body': '/vehicle/body/front/imu',
    'rear_body': '/vehicle/body/rear/imu',
}
FRAMES = {'seat': 'seat', 'front_body': 'front_axle', 'rear_body': 'rear_axle'}
OUTPUTS = {'seat': 'seat_accel', 'front_body': 'front_body_accel', 'rear_body': 'rear_body_accel'}
STATE_JOINTS = [
    'seat',
    'body_bounce',
    'body_pitch',
    'front_unsprung',
    'rear_unsprung',
    'road_travel',
]
ROAD = str(default_measured_road())
profile_road = functools.cache(_profile_road)


def perturbed():
    v = default_vehicle()
    return v.replace(
        front_suspension_stiffness=0.85 * v.front_suspension_stiffness,
        rear_suspension_damping=1.2 * v.rear_suspension_damping,
    )


def accelerations(vehicle, speed_kmh, noise=0.0, seed=0, duration=DURATION_S):
    ride = drive(vehicle, profile_road(), speed_kmh / 3.6, FS, duration).ride
    rng = np.random.default_rng(seed)
    if not noise:
        return {name: ride.outputs[out] for name, out in OUTPUTS.items()}
    return {
        name: GAINS[name] * ride.outputs[out] + noise * rng.standard_normal(ride.t.size)
        for name, out in OUTPUTS.items()
    }


def stamps(n, fs=FS):
    return T0_NS + np.rint(np.arange(n) / fs * 1e9).astype(np.int64)


def write_bag(path, accel, speed_kmh, state=True, channels=tuple(TOPICS)):
    """With the project's writer and CDR encoder, as the vehicle node and recorder store it."""
    from ride_bag import BagWriter
    from ride_bag.cdr.encode import imu_messages, joint_state_messages

    n = accel['seat'].size
    ns = stamps(n)
    messages = {}
    for name in channels:
        force = np.zeros((n, 3))
        force[:, 2] = accel[name] + GRAVITY
        messages[name] = imu_messages(ns, force, frame_id=FRAMES[name])
    every = int(FS / 50)
    states = joint_state_messages(
        ns[::every],
        STATE_JOINTS,
        position=np.zeros((ns[::every].size, 6)),
        velocity=np.column_stack(
            [np.zeros((ns[::every].size, 5)), np.full(ns[::every].size, speed_kmh / 3.6)]
        ),
    )
    with BagWriter(path) as w:
        for name in channels:
            w.add_topic(TOPICS[name], 'sensor_msgs/msg/Imu')
        if state:
            w.add_topic('/vehicle/state', 'sensor_msgs/msg/JointState')
        for i in range(n):
            for name in channels:
                w.write(TOPICS[name], messages[name][i], int(ns[i]) + 20_000)
            if state and i % every == 0:
                w.write('/vehicle/state', states[i // every], int(ns[i]) + 30_000)
    return path


def write_rosbags_bag(path, accel, speed_kmh):
    """The same drive written and serialised by rosbags (standing in for ros2 bag record)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Imu, JointState = T['sensor_msgs/msg/Imu'], T['sensor_msgs/msg/JointState']
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Vec, Quat = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    n = accel['seat'].size
    ns = stamps(n)
    z9 = np.zeros(9)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = {
            name: w.add_connection(TOPICS[name], 'sensor_msgs/msg/Imu', typestore=store)
            for name in TOPICS
        }
        state = w.add_connection('/vehicle/state', 'sensor_msgs/msg/JointState', typestore=store)
        for i in range(n):
            stamp = Time(sec=int(ns[i]) // 10**9, nanosec=int(ns[i]) % 10**9)
            for name in TOPICS:
                msg = Imu(
                    header=Header(stamp=stamp, frame_id=FRAMES[name]),
                    orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                    orientation_covariance=z9,
                    angular_velocity=Vec(x=0.0, y=0.0, z=0.0),
                    angular_velocity_covariance=z9,
                    linear_acceleration=Vec(x=0.0, y=0.0, z=float(accel[name][i] + GRAVITY)),
                    linear_acceleration_covariance=z9,
                )
                w.write(
                    conns[name],
                    int(ns[i]) + 20_000,
                    store.serialize_cdr(msg, 'sensor_msgs/msg/Imu'),
                )
            if i % 4 == 0:
                js = JointState(
                    header=Header(stamp=stamp, frame_id=''),
                    name=STATE_JOINTS,
                    position=np.zeros(6),
                    velocity=np.array([0.0] * 5 + [speed_kmh / 3.6]),
                    effort=np.zeros(0),
                )
                w.write(
                    state,
                    int(ns[i]) + 30_000,
                    store.serialize_cdr(js, 'sensor_msgs/msg/JointState'),
                )
    return path


def cli(*args):
    """``ridecomfort`` in this process (main's error handling included): status, stdout, stderr."""
    import contextlib
    import io

    from ridecomfort.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([str(a) for a in args])
    return status, out.getvalue(), err.getvalue()


def cli_json(*args):
    status, out, err = cli(*args, '--json')
    assert status == 0, err
    return json.loads(out)


def assert_one_line_error(result, *fragments):
    status, _, err = result
    assert status == 2, err
    assert 'Traceback' not in err
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1 and 'error:' in lines[0], err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    """Noisy drives (project writer), noise-free drives (rosbags) of the perturbed vehicle, and a
    noisy drive of the unperturbed one."""
    root = tmp_path_factory.mktemp('drives')
    truth = perturbed()
    noisy = [
        write_bag(root / f'noisy_{v:g}', accelerations(truth, v, NOISE, seed=i), v)
        for i, v in enumerate(SPEEDS_KMH)
    ]
    clean = [
        write_rosbags_bag(root / f'clean_{v:g}', accelerations(truth, v, duration=CLEAN_S), v)
        for v in SPEEDS_KMH
    ]
    reference = write_bag(
        root / 'reference_30', accelerations(default_vehicle(), 30.0, NOISE, seed=7), 30.0
    )
    return {'root': root, 'noisy': noisy, 'clean': clean, 'reference': reference, 'truth': truth}


def errors(result, truth):
    return {n: result['identified'][n] / getattr(truth, n) - 1.0 for n in SUSPENSION_NAMES}


def test_identify_recovers_the_perturbed_vehicle_from_noisy_drives(bags):
    out = bags['root'] / 'identified.yaml'
    r = cli_json('identify', '--bags', *bags['noisy'], '--road', ROAD, '--write-vehicle', out)
    e = errors(r, bags['truth'])
    for name in ('front_suspension_stiffness', 'rear_suspension_stiffness'):
        assert abs(e[name]) < 0.05, e
    for name in ('front_suspension_damping', 'rear_suspension_damping'):
        assert abs(e[name]) < 0.10, e
    # the contract: estimates, intervals around them, a residual per channel, the seat a_w
    assert set(r['identified']) == set(SUSPENSION_NAMES) == set(r['interval_95'])
    for name, (lo, hi) in r['interval_95'].items():
        assert lo < r['identified'][name] < hi
    assert set(r['residual']) == {'seat', 'front_body', 'rear_body'}
    assert all(0 < x < 0.3 for x in r['residual'].values())
    assert (
        set(r['seat_aw']) == {'test', 'identified', 'initial'} and len(r['seat_aw']['test']) == 3
    )
    assert not r['less_accurate'] and [d['speed_source'] for d in r['drives']] == ['bag'] * 3
    # the drives start with the rear wheel on the profile's first point
    assert all(abs(d['start']['start_offset_m']) < 0.01 for d in r['drives'])
    # the identified vehicle file loads as the estimate
    written = load_vehicle(out)
    for name, value in r['identified'].items():
        assert getattr(written, name) == pytest.approx(value, rel=1e-12)


def test_identify_noise_free_rosbags_drives_within_half_a_percent(bags):
    """The library call the verb makes: a typed result whose identified vehicle is the
    perturbed one (and holds the reported values); the vehicle is not in the document."""
    from ride_analysis.identification import RoadIdentification
    from ride_analysis.identify_drives import identify_drives

    r = identify_drives(default_vehicle(), [(b, None) for b in bags['clean']], parse_road(ROAD))
    assert isinstance(r, RoadIdentification) and r.method == 'road' and not r.less_accurate
    found = {n: getattr(r.identified_vehicle, n) for n in SUSPENSION_NAMES}
    assert found == r.identified
    e = {n: found[n] / getattr(bags['truth'], n) - 1.0 for n in SUSPENSION_NAMES}
    assert max(abs(x) for x in e.values()) < 0.005, e
    assert r.identified_vehicle.body_mass == default_vehicle().body_mass
    assert 'identified_vehicle' not in r.as_dict() and list(r.as_dict())[-1] == 'warnings'
    # the identified vehicle reproduces the test's seat a_w, the initial one does not
    for test, identified, initial in zip(
        r.seat_aw['test'], r.seat_aw['identified'], r.seat_aw['initial']
    ):
        assert identified == pytest.approx(test, rel=1e-3)
        assert abs(initial / test - 1) > 3e-3


def test_identify_one_drive_with_an_offset_start_and_seat_stiffness(bags, tmp_path):
    """A recording that starts mid-drive, 123.86 m into the profile (a fraction of a sample off
    the profile's grid at this speed), and a seat parameter among the identified: the start is
    found and the values recovered."""
    truth = bags['truth'].replace(seat_stiffness=33000.0)
    road = profile_road()
    cut = Road(road.distance[51:], road.elevation[51:], road.info)
    ride = drive(truth, cut, 40 / 3.6, FS, 40.0).ride
    later = int(10 * FS)  # the recording starts 10 s into the drive
    bag = write_bag(
        tmp_path / 'offset',
        {n: ride.outputs[o][later:] for n, o in OUTPUTS.items()},
        40.0,
        state=False,
    )
    r = cli_json(
        'identify',
        '--bag',
        bag,
        '--speed-kmh',
        40,
        '--road',
        ROAD,
        '--parameters',
        'front_suspension_stiffness,rear_suspension_damping,seat_stiffness',
    )
    expected = 51 * 0.25 + later * (40 / 3.6) / FS
    assert r['drives'][0]['start']['start_offset_m'] == pytest.approx(expected, abs=0.002)
    for name in r['parameters']:
        assert r['identified'][name] == pytest.approx(getattr(truth, name), rel=0.005)


def test_validate_mr_close_to_the_test_sr_further_off(bags):
    r = cli_json('validate', '--bag', bags['reference'], '--road', ROAD)
    d = r['drives'][0]
    assert d['speed_kmh'] == pytest.approx(30.0) and d['speed_source'] == 'bag'
    for name in ('seat', 'front_body', 'rear_body'):
        c = d['channels'][name]
        assert abs(c['mr']['aw_error']) < 0.02, (name, c['mr'])
        assert abs(c['sr']['aw_error']) > abs(c['mr']['aw_error']), (name, c['sr'], c['mr'])
        psd = c['psd']
        assert psd['freq_hz'][0] >= 0.5 and psd['freq_hz'][-1] <= 80.0
        assert len(psd['test']) == len(psd['mr']) == len(psd['sr']) == len(psd['freq_hz'])
        low = np.asarray(psd['freq_hz']) < 10.0
        assert np.median(np.asarray(psd['coherence_mr'])[low]) > 0.9
    assert d['sr_road']['iso_class'] == 'B'  # the class of the measured road's fit
    assert abs(d['start']['start_offset_m']) < 0.01


def test_validate_several_bags_give_the_speed_table(bags):
    r = cli_json('validate', '--bags', *bags['noisy'][::-1], '--road', ROAD)
    table = r['speed_table']
    assert table['speeds_kmh'] == pytest.approx(list(SPEEDS_KMH))
    assert len(table['test']) == len(table['mr']) == len(table['sr']) == 3
    # the perturbed vehicle's drives against the unperturbed model: the seat a_w differs
    assert all(abs(x) > 0.005 for x in table['mr_error'])


def test_validate_the_vehicle_that_made_the_drives_reproduces_them(bags):
    """The library call of the verb, with the vehicle that made the noise-free drives: over
    the measured road (MR) its model gives the drives' own a_w and RMS on every channel."""
    from ride_analysis.measured_drive import read_drive
    from ride_analysis.validation import ValidationResult, validate

    r = validate(bags['truth'], parse_road(ROAD), [read_drive(b) for b in bags['clean']])
    assert isinstance(r, ValidationResult) and r.road['source'] == ROAD
    assert r.speed_table['speeds_kmh'] == pytest.approx(list(SPEEDS_KMH))
    for d in r.drives:
        for name, c in d['channels'].items():
            assert abs(c['mr']['aw_error']) < 2e-3 and abs(c['mr']['rms_error']) < 2e-3, (name, c['mr'])
    assert r.as_dict()['warnings'] is r.warnings and list(r.as_dict()) == [
        'road', 'band_hz', 'tolerance_db', 'drives', 'speed_table', 'warnings']


def test_rosbags_and_project_bags_read_alike(bags, tmp_path):
    from ride_analysis.measured_drive import read_drive

    accel = accelerations(bags['truth'], 30.0, duration=5.0)
    ours = read_drive(write_bag(tmp_path / 'ours', accel, 30.0))
    theirs = read_drive(write_rosbags_bag(tmp_path / 'theirs', accel, 30.0))
    assert ours.fs == theirs.fs == FS and ours.speed == theirs.speed == pytest.approx(30 / 3.6)
    for name in TOPICS:
        np.testing.assert_allclose(ours.accel[name], accel[name] - accel[name].mean(), atol=1e-12)
        np.testing.assert_array_equal(ours.accel[name], theirs.accel[name])


def test_class_only_identification_says_it_is_less_accurate(bags):
    r = cli_json('identify', '--bag', bags['noisy'][1], '--road', 'iso:B')
    assert r['less_accurate'] is True and 'less accurate' in r['method_description']
    assert r['method'] == 'road'
    assert any('less accurate' in w for w in r['warnings'])
    assert set(r['identified']) == set(SUSPENSION_NAMES) and 'road_level_factor' in r


def test_bad_input_is_one_line_and_exit_2(bags, tmp_path):
    noisy = bags['noisy'][0]
    short = write_bag(
        tmp_path / 'short', accelerations(default_vehicle(), 30.0, duration=10.0), 30.0
    )
    no_seat = write_bag(
        tmp_path / 'no_seat',
        accelerations(default_vehicle(), 30.0, duration=2.0),
        30.0,
        channels=('front_body',),
    )
    no_speed = write_bag(
        tmp_path / 'no_speed',
        accelerations(default_vehicle(), 20.0, duration=20.0),
        20.0,
        state=False,
    )
    short_road = tmp_path / 'short_road.csv'
    d, z = profile_road().distance[:400], profile_road().elevation[:400]
    short_road.write_text(
        'distance_m,elevation_m\n' + ''.join(f'{float(a)!r},{float(b)!r}\n' for a, b in zip(d, z))
    )
    assert_one_line_error(cli('identify', '--bag', no_seat, '--road', ROAD), 'no seat IMU')
    assert_one_line_error(cli('validate', '--bag', short, '--road', ROAD), 'needs at least')
    assert_one_line_error(
        cli('identify', '--bag', no_speed, '--road', ROAD), 'speed cannot be found',
        'give it with --speed-kmh (--speeds-kmh for several bags)'
    )
    from halfcar_model.ride import RideArgumentError
    from ride_analysis.measured_drive import read_drive
    with pytest.raises(RideArgumentError, match=r'give it with speed_kmh \(speeds_kmh ') as error:
        read_drive(no_speed)      # the library names its arguments, the command line its flags
    assert error.value.arguments == ('speed_kmh', 'speeds_kmh')
    assert_one_line_error(
        cli('identify', '--bag', noisy, '--road', short_road), 'shorter than the drive'
    )
    assert_one_line_error(
        cli('identify', '--bag', noisy, '--road', ROAD, '--parameters', 'spring_rate'),
        'spring_rate',
        'not in the vehicle table',
    )
    assert_one_line_error(
        cli('identify', '--bag', noisy, '--road', ROAD, '--parameters', 'seat_position'),
        'geometry',
    )
    assert_one_line_error(
        cli('validate', '--bags', noisy, short, '--speeds-kmh', '20', '--road', ROAD),
        '1 speeds for 2 drives',
    )
    assert_one_line_error(
        cli('validate', '--bag', tmp_path / 'missing', '--road', ROAD), 'missing'
    )


def test_report_section_figures_and_command_line(bags, tmp_path):
    """The report's validation section (``report --validate-bag``): the numbers are validate's, a
    PSD figure per channel and the speed curve are real PNGs, the table and the command that
    reproduces it are in the document. (The whole report is made in test_report; here its
    validation stage, drawing and section run on their own.)"""
    import argparse
    import types

    from ridecomfort.commands.report import register
    from ridecomfort.report import drive_validation as section
    from ridecomfort.report.build import canonical_argv
    from ridecomfort.report.compute import command_line
    from ridecomfort.report.document import Document
    from ridecomfort.report.figures import STYLE, Figures

    sub = argparse.ArgumentParser().add_subparsers()
    register(sub)
    args = sub.choices['report'].parse_args(
        [
            '--road',
            ROAD,
            '--validate-bag',
            str(bags['noisy'][2]),
            '--validate-speeds-kmh',
            '40',
            '--out',
            str(tmp_path),
        ]
    )
    args.bags, args.grid, args.speeds = [], 4, [20.0]
    assert canonical_argv(args)[-6:] == [
        '--validate-bag',
        str(bags['noisy'][2]),
        '--validate-speeds-kmh',
        '40',
        '--out',
        str(tmp_path),
    ]
    run = types.SimpleNamespace(
        args=args,
        kind='file',
        vehicle=default_vehicle(),
        data={'commands': {}},
        arrays={},
        vehicle_argv=lambda design: [],
    )
    run.command = lambda key, argv: run.data['commands'].__setitem__(key, command_line(argv))
    section.compute(run)
    got = run.data['validation']
    assert [d['speed_source'] for d in got['drives']] == ['given']
    assert got['speed_table']['speeds_kmh'] == pytest.approx([40.0])
    figures = Figures(run, tmp_path)
    with figures.matplotlib.rc_context(STYLE):
        section.draw(figures)
    files = {name for name, _ in figures.made.values()}
    assert files == {f'validation_psd_{c}.png' for c in TOPICS} | {'validation_speed.png'}
    for name in files:
        assert (tmp_path / name).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    doc = Document()
    section.section(doc, run, figures.made)
    text = doc.markdown()
    assert 'Validation against recorded drives' in text and 'validation_speed.png' in text
    assert f'{100 * got["drives"][0]["channels"]["seat"]["mr"]["aw_error"]:+.1f} %' in text
    assert run.data['commands']['validate'].startswith('ridecomfort validate --bags ')


def test_the_closed_form_windowed_model_equals_the_time_domain_simulation():
    """The fit's model spectrum (Hann kernel on H Q, frequency domain) against the windowed DFT
    of the time-domain simulation of the same drive (exact state-space recursion), a recording
    of 60 s that starts 10 s into the drive (no start-up transient): 1e-3 (what the closed form
    leaves out, the circular wrap at the window's ends, falls as 1 / duration^2)."""
    from ride_analysis.drive_start import find_start, simulate_over
    from ride_analysis.measured_drive import MeasuredDrive
    from ride_analysis.output_error import DriveFit

    v = perturbed()
    later = int(10 * FS)
    accel = {n: a[later:] for n, a in accelerations(v, 20.0, duration=70.0).items()}
    measured = MeasuredDrive(
        'sim', FS, 0.0, {n: a - a.mean() for n, a in accel.items()}, 20 / 3.6, 'given'
    )
    start = find_start(measured, simulate_over(v, profile_road(), measured).ride.outputs, v)
    assert start.lag == later
    fit = DriveFit(measured, profile_road(), start.front_start_m, (0.5, 30.0), tuple(TOPICS), v)
    model = fit.spectra(v)[0]
    for i, name in enumerate(fit.channels):
        error = np.sqrt(np.mean(np.abs(fit.Y[i] - model[i]) ** 2) / np.mean(np.abs(fit.Y[i]) ** 2))
        assert error < 1e-3, (name, error)
