"""Library warnings name their own arguments; the CLI prints its flags for them.

The expected warnings are written out as the CLI printed them when the libraries still named
the flags themselves: rendering the notes' marked arguments with the verb's flags must give them
character for character (but one: the note on a record in g no longer adds "(node: units g)",
which the node now says in its own words). Runs ``ridecomfort.cli.main`` in this process (no ROS).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from ride_bag import BagWriter, qos
from ride_common.argument_error import ArgumentNote, prefixed
from ridecomfort.cli import main

FLAG = re.compile(r'(?<![\w-])--[a-z]')
T = np.arange(0, 10, 0.005)
A = 0.3 * np.sin(2 * np.pi * 4 * T)

#: name -> (header, columns, extra arguments, the warnings `evaluate --json` printed).
CSV_CASES = {
    'time_without_unit': ('time,accel_m_s2', [T * 1000, A], ['--column', 'accel_m_s2'], [
        '{f}: the time column time names no unit; its steps (median 5) make 200 Hz in ms: read as ms '
        '(--time-unit says)']),
    'header_in_g': ('time_s,ax_g,ay_g,az_g', [T, A / 9.81, A / 9.81, 1 + A / 9.81], [], [
        '{f}: the header says the accelerations are in g: converted with 9.80665 m/s^2 (--units m/s2 to read '
        'them as m/s^2)']),
    'looks_like_g': ('time_s,ax,ay,az', [T, A / 9.81, A / 9.81, 1 + A / 9.81], [], [
        '{f}: the specific force is 1 m/s^2 (median magnitude), about 1: the record looks like it is in g, not '
        'm/s^2 (evaluated as m/s^2: 9.807 times too low); give --units g']),
    'no_gravity': ('time_s,ax,ay,az', [T, A, A, A], [], [
        '{f}: no gravity in the record (median |specific force| 0.356 m/s^2): linear acceleration with gravity '
        'removed? The vertical cannot be found from it',
        "{f}: the sensor's z is taken as vertical (give --vertical AXIS or --mounting-rpy)"]),
    'given_axis': ('time_s,ax,ay,az', [T, 3 + A, A, 9.3 + A], ['--vertical', 'x'], [
        "{f}: the given vertical +x carries 30.7 % of gravity (72.1 deg from the record's gravity, which is "
        'nearest +z): is it the vertical? (--vertical auto finds it from the record)']),
    'mounting': ('time_s,ax,ay,az', [T, A, A, 9.81 + A], ['--mounting-rpy', '0.5,0,0'], [
        "{f}: after the mounting rotation gravity is 28.6 deg from the seat's z: check the angles (rad, "
        'f_seat = R f_imu; --vertical auto finds the tilt from the record)']),
    'attitude': ('time_s,ax,ay,az', [T, 9.81 * np.sin(T), A, 9.81 * np.cos(T)], [], [
        '{f}: the mean specific force (1.88 m/s^2) is well below its typical magnitude (9.81 m/s^2): the '
        "sensor's attitude changes during the record; the vertical from the mean direction is an average "
        "(the record has no orientation to level each sample with: a bag of the IMU's messages with their "
        'orientation has)',
        "{f}: gravity is 16.3 deg from the sensor's +x: rotated so that it is the seat's z (tilt compensated "
        "from the mean direction; the heading is the sensor's x, projected)"]),
}


def run(capsys, argv):
    status = main([*argv, '--json'])
    out, err = capsys.readouterr()
    assert status == 0 and not err, err
    return json.loads(out)


def error_line(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.fixture(scope='module')
def csv_files(tmp_path_factory):
    d = tmp_path_factory.mktemp('notes')
    files = {}
    for name, (header, columns, _, _) in CSV_CASES.items():
        files[name] = d / f'{name}.csv'
        np.savetxt(files[name], np.column_stack(columns), delimiter=',', header=header, comments='')
    return files


@pytest.mark.parametrize('case', CSV_CASES)
def test_evaluate_warnings_name_the_flags(capsys, csv_files, case):
    f = str(csv_files[case])
    extra, expected = CSV_CASES[case][2:]
    assert run(capsys, ['evaluate', f, *extra])['warnings'] == [w.format(f=f) for w in expected]
    assert main(['evaluate', f, *extra]) == 0      # the table shows the same lines
    table = capsys.readouterr().out
    assert all(f'warning: {w.format(f=f)}' in table for w in expected)


def test_evaluate_without_time_column_names_the_flags(capsys, tmp_path):
    path = tmp_path / 'no_time.csv'
    np.savetxt(path, np.column_stack([A, A]), delimiter=',', header='accel_m_s2,b', comments='')
    assert error_line(capsys, ['evaluate', str(path), '--column', 'accel_m_s2']) == (
        f'ridecomfort evaluate: error: {path}:1: the header has no time_s column or other time column (found: '
        'accel_m_s2, b); name it with --columns TIME,... or give --sample-rate')


def write_seat_bag(path, stamp_step_ns: int = 1, gravity_axis: str = 'z', n: int = 2000):
    from sensor_msgs.msg import Imu

    from ridecomfort_ros.messages import write_message
    with BagWriter(path) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        for i in range(n):
            t = 1_700_000_000_000_000_000 + i * 5_000_000
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t - t % stamp_step_ns, 10**9)
            m.orientation_covariance[0] = -1.0
            a = 0.3 * np.sin(2 * np.pi * 4 * i * 0.005)
            setattr(m.linear_acceleration, gravity_axis, 9.81 + a)
            m.linear_acceleration.z += a
            write_message(w, '/vehicle/seat/imu', m, t)
    return str(path)


TIMING_NOTE = ('/vehicle/seat/imu: only 100 distinct header stamps in 2000 messages: the log times are used '
               '(give --timing header to use the stamps)')


def test_bag_analyze_warnings_name_the_flags(capsys, tmp_path):
    few = write_seat_bag(tmp_path / 'few', stamp_step_ns=100_000_000)
    assert run(capsys, ['bag', 'analyze', few])['warnings'] == [TIMING_NOTE]
    x_up = write_seat_bag(tmp_path / 'x_up', gravity_axis='x')
    assert run(capsys, ['bag', 'analyze', x_up, '--axis', 'x'])['warnings'] == [
        "/vehicle/seat/imu: gravity is on the sensor's +x (0 deg from it): that axis is the seat's z (rotated "
        "onto it; the horizontal axes keep the sensor's handedness)",
        "--axis x is the seat's x (horizontal); the sensor's +x carries gravity and is the seat's z here: the "
        'vertical is --axis z (the default)']
    out = tmp_path / 'fleet'
    run(capsys, ['bag', 'analyze-many', few, '--out', str(out), '--scheduler', 'none'])
    assert json.loads((out / 'fleet.json').read_text())['rows'][0]['warnings'] == TIMING_NOTE
    assert TIMING_NOTE in (out / 'fleet.csv').read_text()


def test_bag_repair_in_place_of_a_file_names_the_flags(capsys, tmp_path):
    bag = write_seat_bag(tmp_path / 'bag', n=10)
    mcap = next((tmp_path / 'bag').glob('*.mcap'))
    assert bag and error_line(capsys, ['bag', 'repair', str(mcap), '--in-place']) == (
        f'ridecomfort bag: error: {mcap}: --in-place repairs a bag directory; a bare .mcap file is repaired '
        'into a new bag directory (--out DIR)')


def test_library_notes_name_the_arguments_and_no_flag(csv_files):
    """The library's own text: the arguments where the CLI shows its flags, and the node (whose
    parameters are those arguments) shows it as it is."""
    from comfort_eval.comfort_eval_node import PARAMETER_NAMES
    from comfort_eval.csv_evaluation import evaluate_csv
    from ride_common.argument_error import spelled
    expected = {
        'time_without_unit': ['time_unit'], 'header_in_g': ['units'], 'looks_like_g': ['units'],
        'no_gravity': ['vertical', 'mounting_rpy'], 'given_axis': ['vertical'], 'mounting': ['vertical'],
        'attitude': [],
    }
    for case, arguments in expected.items():
        extra = CSV_CASES[case][2]
        kwargs = {'accel_column': extra[1]} if extra[:1] == ['--column'] else \
            {'vertical': extra[1]} if extra[:1] == ['--vertical'] else \
            {'vertical': 'mounting', 'mounting_rpy': tuple(map(float, extra[1].split(',')))} if extra else {}
        notes = [w for w in evaluate_csv(str(csv_files[case]), **kwargs)['warnings']
                 if isinstance(w, ArgumentNote)]
        assert [name for w in notes for _, name in w.mentions] == arguments, case
        assert not any(FLAG.search(w) for w in notes), notes
        for w in notes:
            assert all(w[at:at + len(name)] == name for at, name in w.mentions)
        assert spelled(notes, PARAMETER_NAMES) == [str(w) for w in notes]


def test_a_note_pickles_with_its_mentions_and_is_plain_json():
    import pickle
    note = ArgumentNote("z is taken as vertical (give ", 'vertical', ' AXIS or ', 'mounting_rpy', ')')
    assert note == "z is taken as vertical (give vertical AXIS or mounting_rpy)"
    assert pickle.loads(pickle.dumps(note)).mentions == note.mentions == ((29, 'vertical'), (46, 'mounting_rpy'))
    assert json.dumps([note]) == json.dumps([str(note)])
    assert note.spelled({'vertical': '--vertical'}) == 'z is taken as vertical (give --vertical AXIS or mounting_rpy)'
    assert ArgumentNote(*note.parts) == note and ArgumentNote(*note.parts).mentions == note.mentions
    # a prefix (fleet health names each drive's bag) keeps the marks where they are in the text
    bag = prefixed('/bags/vertical/b: ', note)
    assert bag.spelled({'vertical': '--vertical', 'mounting_rpy': '--mounting-rpy'}) == \
        '/bags/vertical/b: z is taken as vertical (give --vertical AXIS or --mounting-rpy)'
    assert prefixed('a: ', 'plain') == 'a: plain' and not isinstance(prefixed('a: ', 'plain'), ArgumentNote)


def test_errors_that_mark_their_arguments(capsys, tmp_path):
    from ride_analysis.measured_drive import load_road
    from ride_bag.repair import repair_bag
    from road_profile.roads import parse_road
    missing = tmp_path / 'road' / 'no road.csv'
    with pytest.raises(ValueError) as exc:
        load_road(parse_road(str(missing)))
    assert exc.value.args[0] == f'road {missing}: no such file' and exc.value.args[0].mentions == ((0, 'road'),)
    with pytest.raises(ValueError) as exc:
        repair_bag(tmp_path, out=tmp_path / 'x', in_place=True)
    assert exc.value.args[0] == 'in_place and out exclude each other'


@pytest.mark.parametrize('verb', ['validate', 'identify'])
def test_a_missing_road_file_names_the_flag(capsys, tmp_path, verb):
    bag = write_seat_bag(tmp_path / 'bag', n=10)
    road = tmp_path / 'no road' / 'road.csv'
    assert error_line(capsys, [verb, '--bag', bag, '--road', str(road)]) == (
        f'ridecomfort {verb}: error: --road {road}: no such file')


def test_optimize_check_limit_names_the_flag(capsys):
    from pathlib import Path
    vehicle = Path(__file__).resolve().parents[3] / 'config' / 'emorv_nonlinear.yaml'
    r = run(capsys, ['optimize', '--vehicle', str(vehicle), '--check', 'nonlinear', '--road', 'iso:E',
                     '--speed-kmh', '40', '--grid', '4', '--travel', '0.3', '--rdl-3sigma', '5',
                     '--check-designs', '1', '--check-duration-s', '10', '--constrain', 'lift-off,stops',
                     '--check-limit', '1'])
    assert r['constrained']['infeasible'] == (
        'every one of the 1 best designs that satisfy the frequency-domain constraints lifts off or touches a '
        'stop on iso:E at 40 km/h (the search stopped at --check-limit 1 of 257 candidates)')


def test_identify_on_a_road_class_names_the_road_flag(capsys, tmp_path):
    from halfcar_model.vehicle import default_vehicle
    from ride_analysis.drive_bags import simulated_drive, write_drive_bag
    bag = write_drive_bag(tmp_path / 'drive', simulated_drive(default_vehicle(), 'C', 30.0, 200.0, 20.0, seed=5))
    r = run(capsys, ['identify', '--bag', str(bag), '--road', 'iso:C'])
    assert r['warnings'][-1] == (
        'only the road class is known: the parameters come from a fit of response PSD magnitudes with a free '
        'road level, less accurate than a fit over the measured road (give --road FILE, the profile driven, '
        'when you have it)')
