"""Library errors name their own arguments; the CLI prints its flags for them.

The expected lines are written out as the CLI printed them when the libraries still named the
flags themselves: the rendering through ``ArgumentError.arguments`` and the parser's flags must
give them character for character. Runs ``ridecomfort.cli.main`` in this process (no ROS).
"""

from __future__ import annotations

import numpy as np
import pytest

from ride_bag import BagWriter, qos
from ridecomfort.cli import main, with_flags

IMU_TYPE = 'sensor_msgs/msg/Imu'


def error_line(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def write_imu_bag(path, topics, stamped=True, n=400):
    from sensor_msgs.msg import Imu

    from ridecomfort_ros.messages import write_message
    with BagWriter(path) as w:
        for topic in topics:
            w.add_topic(topic, IMU_TYPE, offered_qos=[qos.default_offer()])
        for i in range(n):
            t = 1_700_000_000_000_000_000 + i * 5_000_000
            for topic in topics:
                m = Imu()
                if stamped:
                    m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
                m.orientation_covariance[0] = -1.0
                m.linear_acceleration.z = 9.81 + 0.1 * np.sin(i / 7)
                write_message(w, topic, m, t)
    return path


@pytest.fixture(scope='module')
def csv_files(tmp_path_factory):
    d = tmp_path_factory.mktemp('flags')
    t = np.arange(0, 10, 0.005)
    a = 0.3 * np.sin(2 * np.pi * 4 * t)
    files = {'one': d / 'one.csv', 'xyz': d / 'xyz.csv'}
    np.savetxt(files['one'], np.column_stack([t, a]), delimiter=',', header='time_s,accel_m_s2', comments='')
    np.savetxt(files['xyz'], np.column_stack([t, a, a, 9.81 + a]), delimiter=',', header='time_s,ax,ay,az',
               comments='')
    return files


def test_evaluate_errors_name_the_flags(capsys, csv_files):
    one, xyz = str(csv_files['one']), str(csv_files['xyz'])
    cases = {
        ('--column', 'accel_m_s2', '--columns', 'time_s,accel_m_s2'): 'give --column or --columns, not both',
        ('--column', 'nope'): f'{one}: no column nope (found: time_s, accel_m_s2); name one with --column, '
                              'or give x/y/z columns',
        ('--axis-factors', '1,1,1'): '--axis-factors applies to x/y/z records (the vibration total value), '
                                     'not to one column',
        ('--vertical', 'z'): '--vertical and --mounting-rpy apply to x/y/z records, not to one column',
    }
    for extra, line in cases.items():
        assert error_line(capsys, ['evaluate', one, *extra]) == f'ridecomfort evaluate: error: {line}'
    assert error_line(capsys, ['evaluate', xyz, '--weighting', 'Wd']) == (
        'ridecomfort evaluate: error: --weighting applies to one column; x/y/z records use Wd, Wd, Wk')


def test_bag_analyze_errors_name_the_flags(capsys, tmp_path):
    two = str(write_imu_bag(tmp_path / 'two', ['/a/imu', '/b/imu']))
    assert error_line(capsys, ['bag', 'analyze', two]) == (
        'ridecomfort bag: error: the bag has 2 sensor_msgs/msg/Imu topics (/a/imu, /b/imu): choose one '
        'with --imu-topic')
    bare = str(write_imu_bag(tmp_path / 'unstamped', ['/vehicle/seat/imu'], stamped=False))
    assert error_line(capsys, ['bag', 'analyze', bare, '--timing', 'header']) == (
        'ridecomfort bag: error: /vehicle/seat/imu: the messages have no header stamps (all zero): use '
        '--timing log')
    assert error_line(capsys, ['bag', 'analyze', bare, '--use-orientation']) == (
        'ridecomfort bag: error: /vehicle/seat/imu: --use-orientation, but no message carries an '
        'orientation (orientation_covariance[0] = -1 or a quaternion not of unit length): use '
        '--vertical auto')


def test_road_fit_implausible_profile_names_force(capsys, tmp_path):
    road = tmp_path / 'road.csv'
    assert main(['road', 'generate', '--road', 'iso:C', '--length-m', '200', '--out', str(road)]) == 0
    capsys.readouterr()
    d = np.loadtxt(road, delimiter=',', skiprows=1)
    path = tmp_path / 'mm_as_m.csv'           # elevations in mm, read as m
    np.savetxt(path, np.column_stack([d[:, 0], 1000 * d[:, 1]]), delimiter=',', header='distance_m,elevation_m',
               comments='')
    line = error_line(capsys, ['road', 'fit', str(path)])
    assert line.startswith(f'ridecomfort road: error: {path}: ') and line.endswith('; --force to go on')


def test_with_flags_leaves_paths_and_longer_words_alone():
    flags = {'force': '--force', 'column': '--column'}
    assert with_flags('/data/force/x.csv: force to go on', ('force',), flags) == '/data/force/x.csv: --force to go on'
    assert with_flags('force.csv and forced, column or columns', ('force', 'column'), flags) == \
        'force.csv and forced, --column or columns'
    assert with_flags('no flag for timing', ('timing',), flags) == 'no flag for timing'


def test_every_optimizer_setting_but_the_road_class_has_an_option():
    from ridecomfort.arguments import SETTING_OPTIONS
    from suspension_optimizer.problem import SETTING_BY_NAME
    assert set(SETTING_OPTIONS) == set(SETTING_BY_NAME) - {'road_class'}
    flags = [flag for flag, _ in SETTING_OPTIONS.values()]
    assert len(set(flags)) == len(flags) and all(f.startswith('--') for f in flags)


@pytest.mark.parametrize('argv, dest, value', [
    (['--vertical', '-z'], 'vertical', '-z'),
    (['--vertical', '-y'], 'vertical', '-y'),
    (['--mounting-rpy', '-1,0.5,0'], 'mounting_rpy', (-1.0, 0.5, 0.0)),
    (['--mounting-rpy', '-.5,0,0'], 'mounting_rpy', (-0.5, 0.0, 0.0)),
])
def test_a_value_that_begins_with_a_minus_sign_is_a_value(argv, dest, value):
    """``--vertical -z`` is the value -z, as ``--vertical=-z`` is (argparse alone refuses it)."""
    from ridecomfort.cli import build_parser
    parser = build_parser(only='bag')
    spaced = vars(parser.parse_args(['bag', 'analyze', 'some_bag', *argv]))[dest]
    joined = vars(parser.parse_args(['bag', 'analyze', 'some_bag', f'{argv[0]}={argv[1]}']))[dest]
    assert spaced == joined
    assert (tuple(spaced) if isinstance(value, tuple) else spaced) == value


def test_an_unknown_option_is_still_refused(capsys):
    with pytest.raises(SystemExit) as exc:
        main(['bag', 'analyze', 'some_bag', '--vertcal', 'z'])
    assert exc.value.code == 2
    assert 'unrecognized arguments: --vertcal' in capsys.readouterr().err
