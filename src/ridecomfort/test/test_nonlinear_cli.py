"""The nonlinear model through the CLI: ``simulate --model`` and its ``safety`` block, the same
event statistics in ``evaluate`` (tyre-load columns) and ``bag analyze`` (``/vehicle/axles``).

References: the study's claim (no lift-off on the class C, 30 km/h default case) and a rough
case that lifts off (class E, 40 km/h); for evaluate and the bag, signals whose lift-off and
stop-contact times are known in closed form (a sinusoidal tyre load and deflection), counted
by an arcsine, not by the code under test.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from clitest import assert_one_line_error, run, run_json
import numpy as np
import pytest

from halfcar_model.vehicle import load_vehicle_model

ROOT = Path(__file__).resolve().parents[3]
NONLINEAR_FILE = ROOT / 'config' / 'emorv_nonlinear.yaml'
def in_process(*argv) -> tuple[dict, str]:
    """(the ``--json`` document, the human table) of a verb run in this process: the parser,
    handler and renderer the console script runs, without starting an interpreter each time
    (the exit status and one-line errors are the subprocess tests' business)."""
    from ride_common.jsonable import to_jsonable
    from ridecomfort.cli import build_parser
    args = build_parser().parse_args([str(a) for a in argv])
    plain = to_jsonable(args.func(args))
    return json.loads(json.dumps(plain)), args.render(plain)


#: The contract of ``simulate --json``: these keys per axle under safety.front / safety.rear.
CONTRACT = ('lift_off_fraction', 'lift_off_events', 'min_tire_load_N', 'bump_stop_fraction',
            'max_stop_force_N', 'rdl_rms', 'rdl_rms_linear')


def test_class_c_at_30_kmh_no_lift_off_class_e_at_40_kmh_lifts_off():
    from concurrent.futures import ThreadPoolExecutor
    with ThreadPoolExecutor(2) as pool:             # two processes, one per core
        c, e = pool.map(lambda case: run_json('simulate', '--vehicle', NONLINEAR_FILE, '--road',
                                              case[0], '--speed-kmh', case[1]),
                        [('iso:C', 30), ('iso:E', 40)])
    for result in (c, e):
        s = result['safety']
        assert s['model'] == 'nonlinear'
        assert s['elements']['front'] == ['tire_lift_off', 'bump_stop', 'rebound_stop',
                                          'damper_table']
        for axle in ('front', 'rear'):
            assert all(s[axle][key] is not None for key in CONTRACT), s[axle]
            assert s[axle]['samples'] == result['samples'] == 60000
    for axle in ('front', 'rear'):
        quiet, rough = c['safety'][axle], e['safety'][axle]
        # the study's claim: the default case keeps every wheel on the ground, off every stop
        assert quiet['lift_off_fraction'] == 0 and quiet['lift_off_events'] == 0
        assert quiet['min_tire_load_N'] > 0 and quiet['bump_stop_fraction'] == 0
        assert quiet['max_stop_force_N'] == 0 and quiet['lift_off_fraction_linear'] == 0
        # the rough case lifts off, often, and meets the bump stops; the tyre never pulls
        print(f'class E, 40 km/h, {axle}: lift-off {rough["lift_off_fraction"]:.4f} of the time '
              f'in {rough["lift_off_events"]} events (linear RDL <= -1: '
              f'{rough["lift_off_fraction_linear"]:.4f}), bump stop '
              f'{rough["bump_stop_fraction"]:.4f}, max stop force '
              f'{rough["max_stop_force_N"]:.0f} N')
        assert 0.05 < rough['lift_off_fraction'] < 0.5 and rough['lift_off_events'] > 50
        assert rough['min_tire_load_N'] == 0.0 and rough['rdl_min'] == -1.0
        assert rough['bump_stop_fraction'] > 0 and rough['max_stop_force_N'] > 1000
        assert rough['rdl_min_linear'] < -1.0            # the linear tyre pulls on the road
        # the ride's RDL statistics are the nonlinear model's
        assert e['rdl'][axle]['rms'] == rough['rdl_rms']
        assert e['rdl'][axle]['lift_off_fraction'] == rough['lift_off_fraction']


def test_model_override_and_the_linear_path(tmp_path):
    args = ('simulate', '--road', 'iso:C', '--speed-kmh', 30, '--duration-s', 5, '--fs', 500)
    # config/emorv_nonlinear.yaml has the 18 values of the default vehicle, and elements
    default, table = in_process(*args, '--vehicle', NONLINEAR_FILE, '--model', 'linear')
    assert default['safety']['model'] == 'linear' and 'linear model' in table
    for axle in ('front', 'rear'):
        s = default['safety'][axle]
        assert s['rdl_rms'] == s['rdl_rms_linear'] == default['rdl'][axle]['rms']
        assert s['bump_stop_fraction'] == 0 and s['max_stop_force_N'] == 0
    # elements present that never engage on this road (tyres that could lift off, stops 0.5 m
    # away): the linear model to 1e-9; --out has the event signals
    from halfcar_model.elements import AxleElements, NonlinearElements
    from halfcar_model.vehicle import load_vehicle, vehicle_yaml
    far = AxleElements(tire_lift_off=True, bump_stop_travel=0.5, bump_stop_stiffness=50000.0,
                       rebound_stop_travel=0.5, rebound_stop_stiffness=150000.0)
    path = tmp_path / 'far.yaml'
    path.write_text(vehicle_yaml(load_vehicle(), elements=NonlinearElements(far, far)),
                    encoding='utf-8')
    out = tmp_path / 'ride'
    quiet, table = in_process(*args, '--vehicle', path, '--out', out)
    assert quiet['safety']['model'] == 'nonlinear' and 'front lift-off: time / events' in table
    assert quiet['safety']['elements']['rear'] == ['tire_lift_off', 'bump_stop', 'rebound_stop']
    compared = [k for k in default if k.endswith(('_rms', '_max'))]
    compared += ['seat_aw', 'seat_mtvv', 'seat_vdv']
    assert len(compared) > 15
    for key in compared:
        assert quiet[key] == pytest.approx(default[key], rel=1e-9, abs=1e-300), key
    for axle in ('front', 'rear'):
        e = quiet['safety'][axle]
        assert e['lift_off_events'] == e['stop_events'] == 0
        assert e['rdl_rms'] == pytest.approx(e['rdl_rms_linear'], rel=1e-9)
    header = (out / 'ride.csv').read_text(encoding='utf-8').splitlines()[0].split(',')
    assert {'front_tire_force_N', 'rear_stop_force_N', 'front_tire_contact'} <= set(header)
    # --model: linear drops the file's elements; asked for the nonlinear model, a file without
    # elements gives tyres that cannot pull
    from argparse import Namespace

    from ridecomfort.arguments import vehicle_model_from_args
    files = Namespace(vehicle=[str(NONLINEAR_FILE)], node='halfcar_model')
    forced = vehicle_model_from_args(files, 'linear')
    assert forced.elements is None and forced.vehicle == load_vehicle()
    tires = vehicle_model_from_args(Namespace(vehicle=None, node='halfcar_model'), 'nonlinear')
    assert tires.elements.front.present == ('tire_lift_off',) == tires.elements.rear.present
    proc = run(*args, '--model', 'quadratic')
    assert_one_line_error(proc, '--model')


# -- closed-form signals for evaluate and bag analyze ---------------------------------------------

FS, F, PERIODS = 200.0, 0.5, 6            # 400 samples per period
G = {'front': 2900.0, 'rear': 3300.0}
#: tyre load G (1 + A sin): off the ground where sin <= -1/A
AMPLITUDE = {'front': 1.5, 'rear': 2.5}
#: deflection -D sin, m: past the file's 60 mm bump and 70 mm rebound stops
DEFLECTION = 0.08


def sine_signals():
    n = int(PERIODS * FS / F)
    t = np.arange(n) / FS
    theta = 2 * np.pi * F * t
    load = {a: np.maximum(0.0, G[a] * (1 + AMPLITUDE[a] * np.sin(theta))) for a in G}
    deflection = -DEFLECTION * np.sin(theta)
    return t, theta, load, deflection


def time_fraction_beyond(ratio: float) -> float:
    """Fraction of a period with sin > ratio (0 < ratio < 1)."""
    return 0.5 - math.asin(ratio) / math.pi


def assert_closed_form(s: dict, stops: bool):
    for axle in ('front', 'rear'):
        a = s[axle]
        expected = time_fraction_beyond(1 / AMPLITUDE[axle])
        assert a['lift_off_fraction'] == pytest.approx(expected, abs=1.5 / (FS / F))
        assert a['lift_off_events'] == PERIODS
        assert a['longest_lift_off_s'] == pytest.approx(expected / F, abs=1.5 / FS)
        assert a['min_tire_load_N'] == 0.0
        if stops:        # bump stop at 60 mm: 1.6 kN at the 80 mm peak; rebound stop at 70 mm
            bump, rebound = (time_fraction_beyond(x / DEFLECTION) for x in (0.06, 0.07))
            assert a['bump_stop_fraction'] == pytest.approx(bump, abs=1.5 / (FS / F))
            assert a['rebound_stop_fraction'] == pytest.approx(rebound, abs=1.5 / (FS / F))
            assert a['stop_events'] == 2 * PERIODS
            assert a['max_stop_force_N'] == pytest.approx(1600.0, rel=1e-9)
        else:
            assert a['bump_stop_fraction'] is None and a['max_stop_force_N'] is None


def test_evaluate_counts_the_events_of_tire_load_columns(tmp_path):
    t, theta, load, deflection = sine_signals()
    pen = np.maximum(-deflection - 0.06, 0.0)           # the file's bump stop, written out
    bump = -(50000.0 + 1.5e6 * pen) * pen
    pen = np.maximum(deflection - 0.07, 0.0)
    stop = bump + 150000.0 * pen
    columns = {'time_s': t, 'accel_m_s2': 0.3 * np.sin(2 * np.pi * 4 * t),
               'front_tire_force_N': load['front'], 'front_stop_force_N': stop,
               'rear_tire_force_N': load['rear'], 'rear_stop_force_N': stop}
    path = tmp_path / 'record.csv'
    np.savetxt(path, np.column_stack(list(columns.values())), delimiter=',',
               header=','.join(columns), comments='', fmt='%.12g')
    r, table = in_process('evaluate', path)
    assert 'rear min tyre load' in table
    assert r['safety']['columns']['front_tire_force'] == 'front_tire_force_N'
    assert_closed_form(r['safety'], stops=True)
    assert r['aw'] > 0                       # the ISO 2631-1 part is still there


def write_bag(path):
    from sensor_msgs.msg import Imu, JointState

    from ride_bag import BagWriter
    from ride_common.constants import GRAVITY
    from ridecomfort_ros.messages import write_message
    t, theta, load, deflection = sine_signals()
    t0 = 1_800_000_000_000_000_000
    with BagWriter(path) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        for topic in ('/vehicle/axles', '/vehicle/static_tire_load'):
            w.add_topic(topic, 'sensor_msgs/msg/JointState')
        static = JointState(name=['front_tire', 'rear_tire'], effort=[G['front'], G['rear']])
        write_message(w, '/vehicle/static_tire_load', static, t0)
        imu, axles = Imu(), JointState()
        axles.name = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']
        for i in range(t.size):
            ns = int(round(t[i] * 1e9))
            for msg in (imu, axles):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            imu.linear_acceleration.z = float(GRAVITY + 0.3 * math.sin(8 * math.pi * t[i]))
            axles.position = [float(deflection[i]), float(deflection[i]), 0.0, 0.0]
            axles.effort = [0.0, 0.0, float(load['front'][i]), float(load['rear'][i])]
            write_message(w, '/vehicle/seat/imu', imu, t0 + ns + 1000)
            write_message(w, '/vehicle/axles', axles, t0 + ns + 2000)
    return path


def test_bag_analyze_counts_the_events_of_the_recorded_axles(tmp_path):
    from comfort_eval.bag_analysis import analyze_bag
    bag = write_bag(tmp_path / 'drive')
    r, table = in_process('bag', 'analyze', bag, '--vehicle', NONLINEAR_FILE)
    assert 'front lift-off' in table and 'max stop force 1600.0 N' in table
    assert_closed_form(r['safety'], stops=True)
    for axle in ('front', 'rear'):      # RDL from the recorded static loads: -1 off the ground
        assert r['safety'][axle]['rdl_min'] == -1.0
        assert r['safety'][axle]['rdl_rms_linear'] is None
    # without the vehicle file the bag does not say where the stops are
    assert_closed_form(analyze_bag(bag).safety, stops=False)


# -- optimize --check nonlinear -------------------------------------------------------------------

def test_optimize_check_nonlinear_cli(tmp_path):
    out = tmp_path / 'best.yaml'
    r, table = in_process('optimize', '--vehicle', NONLINEAR_FILE, '--check', 'nonlinear',
                 '--road', 'iso:E', '--speed-kmh', 40, '--grid', 4, '--travel', 0.3,
                 '--rdl-3sigma', 5, '--check-designs', 1, '--check-duration-s', 10,
                 '--constrain', 'lift-off,stops', '--check-limit', 2, '--write-vehicle', out)
    assert 'Nonlinear time-domain check' in table and 'CONSTRAINED' in table
    c = r['nonlinear_check']
    assert c['road'] == 'iso:E' and c['speed_kmh'] == 40
    assert c['elements_from'] == 'the vehicle file'
    assert set(c['designs']) == {'reference', 'quarter_car', 'optimum', 'grid_1'}
    for name, d in c['designs'].items():
        for axle in ('front', 'rear'):
            assert 0.02 < d[axle]['lift_off_fraction'] < 0.5, (name, axle)
            assert d[axle]['min_tire_load_N'] == 0.0 and d[axle]['max_stop_force_N'] > 0
        assert d['lift_off'] and not d['passes']
    assert c['lifting_off'] == list(c['designs'])
    k = r['constrained']
    assert k['design'] is None and k['checked'] == 2
    assert 'lifts off or touches a stop' in k['infeasible']
    # the optimum is written with the file's elements (its damper curves scaled to it)
    written = load_vehicle_model(out)
    assert written.elements.front.bump_stop_travel == 0.06
    c_ratio = r['optimum']['parameters']['front_suspension_damping'] / 1800.0
    assert written.elements.front.damper_force[0] == pytest.approx(-610.0 * c_ratio, rel=1e-12)
    proc = run('optimize', '--constrain', 'lift-off,bumps')
    assert_one_line_error(proc, '--constrain')
