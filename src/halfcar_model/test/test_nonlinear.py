"""Nonlinear half-car (tyre lift-off, stops, damper and spring tables) against independent
references: the linear simulator where nothing engages, an energy balance written out here,
and ``solve_ivp`` on Newton's laws written out again (``nonlinear_reference.py``)."""

import array
import dataclasses
from pathlib import Path
import sys

import numpy as np
import pytest

from halfcar_model.elements import NONLINEAR_KEYS, AxleElements, NonlinearElements, elements_from_mapping
from halfcar_model.errors import VehicleFileError
from halfcar_model.matrices import OUTPUT_NAMES
from halfcar_model.nonlinear import EVENT_NAMES, NonlinearHalfCarSimulator, simulate_nonlinear, simulator_for
from halfcar_model.simulate import HalfCarSimulator, simulate
from halfcar_model.vehicle import PARAMETER_NAMES, load_vehicle, load_vehicle_model
from road_profile.iso8608 import RoadSpectrum
from road_profile.synthesis import RoadStream
from road_profile.wheel_inputs import wheel_input_pair

sys.path.insert(0, str(Path(__file__).resolve().parent))
from nonlinear_reference import G_STD, Axle, HalfCarReference, static_loads, step_road, zero_crossings  # noqa: E402

NONLINEAR_FILE = Path(__file__).resolve().parents[3] / 'config' / 'emorv_nonlinear.yaml'
COL = {name: i for i, name in enumerate(OUTPUT_NAMES)}
EV = {name: i for i, name in enumerate(EVENT_NAMES)}


def assert_columns_close(actual, desired, rel):
    """Each column equal to ``rel`` of that column's largest magnitude."""
    scale = np.abs(desired).max(axis=0)
    worst = (np.abs(actual - desired).max(axis=0) / np.where(scale > 0, scale, 1.0)).max()
    assert worst <= rel, f'largest column-relative difference {worst:.3g} > {rel:g}'


def road_inputs(v, road_class, speed_kmh, fs, duration_s, seed=0):
    """(N, 2) wheel inputs of a synthetic ISO 8608 road sampled at v / fs."""
    speed = speed_kmh / 3.6
    stream = RoadStream(RoadSpectrum.from_class(road_class), speed / fs, seed=seed)
    lag = int(np.ceil(v.wheelbase * fs / speed)) + 1
    q1, q2 = wheel_input_pair(stream.next(int(duration_s * fs) + lag), fs, v.wheelbase, speed)
    return np.column_stack([q1, q2])


def file_elements():
    m = load_vehicle_model(NONLINEAR_FILE)
    return m.vehicle, m.elements


# -- nothing engaged: the linear model ---------------------------------------------------------

def test_elements_that_never_engage_give_the_linear_model():
    v = load_vehicle()
    far = AxleElements(tire_lift_off=True, bump_stop_travel=0.5, bump_stop_stiffness=1e6,
                       rebound_stop_travel=0.5, rebound_stop_stiffness=1e6)
    u = road_inputs(v, 'B', 30.0, 500.0, 30.0, seed=4)        # RDL rms ~0.09: no lift-off
    sim = NonlinearHalfCarSimulator(v, NonlinearElements(far, far), 500.0)
    y, x, ev = sim.step(u, return_states=True, return_events=True)
    y_lin, x_lin = HalfCarSimulator(v, 500.0).step(u, return_states=True)
    assert sim.active_samples == 0
    assert_columns_close(y, y_lin, 1e-9)
    assert_columns_close(x, x_lin, 1e-9)
    # the event signals of a linear ride: load = G + dynamic load, k delta + c delta_dot
    G = np.array(static_loads(v))
    np.testing.assert_allclose(ev[:, [EV['front_tire_force'], EV['rear_tire_force']]],
                               G + y_lin[:, [COL['front_tire_load'], COL['rear_tire_load']]],
                               rtol=1e-12)
    a, b = v.cg_to_front_axle, v.cg_to_rear_axle
    rate = np.column_stack([x[:, 6] + a * x[:, 7] - x[:, 8], x[:, 6] - b * x[:, 7] - x[:, 9]])
    defl = y_lin[:, [COL['front_deflection'], COL['rear_deflection']]]
    force = defl * [v.front_suspension_stiffness, v.rear_suspension_stiffness] + \
        rate * [v.front_suspension_damping, v.rear_suspension_damping]
    assert_columns_close(ev[:, [EV['front_suspension_force'], EV['rear_suspension_force']]],
                         force, 1e-9)
    assert not ev[:, [EV['front_stop_force'], EV['rear_stop_force']]].any()
    assert ev[:, [EV['front_tire_contact'], EV['rear_tire_contact']]].all()


@pytest.mark.parametrize('form', ['table', 'coefficients'])
def test_damper_and_spring_tables_equal_to_the_linear_elements_give_the_linear_model(form):
    v = load_vehicle()
    axles = []
    for axle in ('front', 'rear'):
        k = getattr(v, f'{axle}_suspension_stiffness')
        c = getattr(v, f'{axle}_suspension_damping')
        if form == 'table':
            speeds = (-0.4, -0.05, 0.0, 0.1, 0.3)              # also extrapolated beyond the ends
            travel = (-0.02, -0.005, 0.0, 0.01)
            axles.append(AxleElements(damper_velocity=speeds,
                                      damper_force=[c * s for s in speeds],
                                      spring_deflection=travel,
                                      spring_force=[k * d for d in travel]))
        else:
            axles.append(AxleElements(damper_bound=c, damper_rebound=c))
    u = road_inputs(v, 'D', 40.0, 500.0, 30.0, seed=2)
    sim = NonlinearHalfCarSimulator(v, NonlinearElements(*axles), 500.0)
    y, x = sim.step(u, return_states=True)
    y_lin, x_lin = HalfCarSimulator(v, 500.0).step(u, return_states=True)
    assert_columns_close(y, y_lin, 1e-9)
    assert_columns_close(x, x_lin, 1e-9)


def test_no_elements_is_the_linear_simulator_itself():
    v = load_vehicle()
    assert type(simulator_for(v, 500.0)) is HalfCarSimulator
    assert type(simulator_for(v, 500.0, NonlinearElements())) is HalfCarSimulator
    _, el = file_elements()
    assert type(simulator_for(v, 500.0, el)) is NonlinearHalfCarSimulator


# -- block-wise ----------------------------------------------------------------------------------

def test_any_chunking_gives_the_same_ride():
    v, el = file_elements()
    v = v.replace(front_tire_damping=150.0, rear_tire_damping=150.0)
    u = road_inputs(v, 'E', 40.0, 500.0, 20.0, seed=5)
    one = NonlinearHalfCarSimulator(v, el, 500.0).step(u, return_states=True, return_events=True)
    assert (one[2][:, EV['front_tire_contact']] == 0).any()           # it does lift off
    rng = np.random.default_rng(3)
    edges = np.unique(np.concatenate([[0, 1, 2, 9, 10, 1000, 1001, len(u)],
                                      rng.integers(0, len(u), 30)]))
    sim = NonlinearHalfCarSimulator(v, el, 500.0)
    parts = [sim.step(u[lo:hi], return_states=True, return_events=True)
             for lo, hi in zip(edges[:-1], edges[1:])]
    for whole, pieces in zip(one, zip(*parts)):
        assert_columns_close(np.vstack(pieces), whole, 1e-12)
    # and a ride continued from its last state (as after a parameter change)
    half = len(u) // 2
    first = NonlinearHalfCarSimulator(v, el, 500.0)
    _, x_half = first.step(u[:half], return_states=True)
    second = NonlinearHalfCarSimulator(v, el, 500.0)
    second.resume(first.last_input, x_half[-1])
    assert_columns_close(second.step(u[half:]), one[0][half:], 1e-9)


# -- energy: a vehicle dropped onto its tyres -----------------------------------------------

def mechanical_energy(v, el, x, u):
    """Kinetic plus potential energy (J) along a ride from physical states x (N, 10) on road u:
    gravity, the static preloads and every spring written out (tyres only in compression)."""
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    zs, zb, th, z1, z2 = x[:, :5].T
    ms, mb, m1, m2 = v.seat_mass, v.body_mass, v.front_unsprung_mass, v.rear_unsprung_mass
    T = 0.5 * (ms * x[:, 5] ** 2 + mb * x[:, 6] ** 2 + v.pitch_inertia * x[:, 7] ** 2
               + m1 * x[:, 8] ** 2 + m2 * x[:, 9] ** 2)
    V = G_STD * (ms * zs + mb * zb + m1 * z1 + m2 * z2)
    seat = zs - zb - ls * th
    V = V + 0.5 * v.seat_stiffness * seat ** 2 - ms * G_STD * seat
    for axle, d, z, q, G, mu in (('front', zb + a * th - z1, z1, u[:, 0], static_loads(v)[0], m1),
                                 ('rear', zb - b * th - z2, z2, u[:, 1], static_loads(v)[1], m2)):
        e = el.axle(axle)
        k, kt = getattr(v, f'{axle}_suspension_stiffness'), getattr(v, f'{axle}_tire_stiffness')
        V = V + 0.5 * k * d ** 2 - (G - mu * G_STD) * d        # the spring carries G - m_u g
        if e.has_bump_stop:
            p = np.maximum(-d - e.bump_stop_travel, 0.0)
            V = V + 0.5 * e.bump_stop_stiffness * p ** 2 + e.bump_stop_progression * p ** 3 / 3
        if e.has_rebound_stop:
            p = np.maximum(d - e.rebound_stop_travel, 0.0)
            V = V + 0.5 * e.rebound_stop_stiffness * p ** 2 \
                + e.rebound_stop_progression * p ** 3 / 3
        s = G / kt + q - z                                       # total tyre compression
        V = V + 0.5 * kt * np.maximum(s, 0.0) ** 2
    return T + V


def drop(v, el, fs, height, duration):
    """The vehicle at rest, every body ``height`` above its static position on a flat road."""
    u = np.zeros((int(duration * fs), 2))
    x0 = np.zeros(10)
    x0[[0, 1, 3, 4]] = height
    sim = NonlinearHalfCarSimulator(v, el, fs)
    sim.start(u[0], x0)
    y, x, ev = sim.step(u, return_states=True, return_events=True)
    return u, y, x, ev


def test_a_dropped_vehicle_loses_energy_and_settles_on_its_static_loads():
    v, el = file_elements()
    u, y, x, ev = drop(v, el, 1000.0, 0.3, 5.0)
    loads = ev[:, [EV['front_tire_force'], EV['rear_tire_force']]]
    assert (loads >= 0).all()
    assert (loads[:50] == 0).all() and (y[:50, COL['front_rdl']] == -1.0).all()   # falling
    assert ev[:, EV['front_bump_stop_contact']].any()                               # hard landing
    E = mechanical_energy(v, el, x, u)
    assert np.diff(E).max() <= 1e-12 * E[0]          # dampers only take energy out
    np.testing.assert_allclose(loads[-1], static_loads(v), rtol=1e-3)
    rest = mechanical_energy(v, el, np.zeros((1, 10)), np.zeros((1, 2)))[0]
    assert E[-1] - rest < 1e-6 * (E[0] - rest)


def test_without_damping_the_drop_conserves_energy_to_second_order():
    v, el = file_elements()
    v = v.replace(seat_damping=0.0, front_suspension_damping=0.0, rear_suspension_damping=0.0)
    el = NonlinearElements(*(dataclasses.replace(el.axle(a), damper_velocity=(), damper_force=())
                             for a in ('front', 'rear')))
    drift = []
    for fs in (1000.0, 2000.0):
        u, y, x, ev = drop(v, el, fs, 0.3, 2.0)
        assert ev[:, EV['front_bump_stop_contact']].any()
        assert ev[:, EV['front_rebound_stop_contact']].any()
        assert (ev[:, [EV['front_tire_force'], EV['rear_tire_force']]] >= 0).all()
        E = mechanical_energy(v, el, x, u)
        drift.append(np.abs(E - E[0]).max() / E[0])
    assert drift[0] < 5e-4
    assert drift[1] < drift[0] / 3                   # halving the step: about a quarter


# -- lift-off against solve_ivp -----------------------------------------------------------------

@pytest.mark.parametrize('shape, fs', [('drop', 200.0), ('bump', 1000.0)])
def test_lift_off_on_a_step_road_agrees_with_solve_ivp(shape, fs):
    """A 10 cm drop, or an 8 cm high, 1 m long bump, at 40 km/h with the file's elements
    (lift-off, stops, digressive dampers); the reference integrates the same road (linear
    between the samples) by Radau from kink to kink."""
    v, el = file_elements()
    t, q1, q2 = step_road(v.wheelbase, shape, fs)
    k0 = np.flatnonzero(q1)[0] - 1                     # at rest until then
    ref_x, _ = HalfCarReference(v, el).ride(t[k0:], q1[k0:], q2[k0:], np.zeros(10))
    ref_loads = HalfCarReference(v, el).loads(t[k0:], ref_x, q1[k0:], q2[k0:])
    y, xs, ev = NonlinearHalfCarSimulator(v, el, fs).step(np.column_stack([q1, q2]),
                                                         return_states=True, return_events=True)
    y, xs, ev = y[k0:], xs[k0:], ev[k0:]
    assert_columns_close(xs, ref_x, 3e-3)
    for a, axle in enumerate(('front', 'rear')):
        G, kt = static_loads(v)[a], getattr(v, f'{axle}_tire_stiffness')
        q = (q1, q2)[a][k0:]
        ours = zero_crossings(G / kt + q - xs[:, 3 + a], t[k0:])
        theirs = zero_crossings(G / kt + q - ref_x[:, 3 + a], t[k0:])
        assert ours.size == theirs.size >= 2
        duration, ref_duration = ours[1] - ours[0], theirs[1] - theirs[0]
        assert duration == pytest.approx(ref_duration, rel=2e-3)          # the brief: 1 %
        load = ev[:, EV[f'{axle}_tire_force']]
        assert load.max() == pytest.approx(ref_loads[:, a].max(), rel=2e-3)
        assert (load >= 0).all() and (load == 0).any()
        # the stop force against the reference's law at the reference's states
        law = Axle(v, el, axle)
        b = (v.cg_to_front_axle, -v.cg_to_rear_axle)[a]
        defl = ref_x[:, 1] + b * ref_x[:, 2] - ref_x[:, 3 + a]
        ref_stop = np.array([law.suspension_force(d, 0.0) - law.k * d for d in defl])
        stop = ev[:, EV[f'{axle}_stop_force']]
        assert np.abs(stop - ref_stop).max() <= 0.02 * np.abs(ref_stop).max()
        if shape == 'bump':
            assert (stop < 0).any() and (stop > 0).any()                 # both stops touched
        # the hub's acceleration is Newton's law on the wheel with the actual forces (the tyre
        # off the road, the stops), as a hub accelerometer reads it
        wheel = (load - G + ev[:, EV[f'{axle}_suspension_force']]) / getattr(v, f'{axle}_unsprung_mass')
        accel = y[:, COL[f'{axle}_unsprung_accel']]
        assert np.abs(accel - wheel).max() <= 1e-6 * np.abs(wheel).max()


# -- the default vehicle on ISO roads ------------------------------------------------------

def lift_off_fractions(v, el, road_class, speed_kmh, seed):
    fs = 500.0
    u = road_inputs(v, road_class, speed_kmh, fs, 60.0, seed=seed)
    y, ev = NonlinearHalfCarSimulator(v, el, fs).step(u, return_events=True)
    y_lin = HalfCarSimulator(v, fs).step(u)
    contact = ev[:, [EV['front_tire_contact'], EV['rear_tire_contact']]]
    rdl = y[:, [COL['front_rdl'], COL['rear_rdl']]]
    assert rdl.min() >= -1.0
    assert (ev[:, [EV['front_tire_force'], EV['rear_tire_force']]] >= 0).all()
    np.testing.assert_array_equal(rdl == -1.0, contact == 0)
    linear = (y_lin[:, [COL['front_rdl'], COL['rear_rdl']]] <= -1).mean(axis=0)
    return 1.0 - contact.mean(axis=0), linear


def test_class_c_at_30_kmh_never_lifts_off_class_e_at_40_kmh_does():
    v = load_vehicle()
    lift = AxleElements(tire_lift_off=True)
    el = NonlinearElements(lift, lift)
    c, c_linear = lift_off_fractions(v, el, 'C', 30.0, seed=1)
    assert (c == 0).all() and (c_linear == 0).all()
    e, e_linear = lift_off_fractions(v, el, 'E', 40.0, seed=1)
    print(f'class E, 40 km/h, lift-off fraction front/rear: nonlinear {e[0]:.3f}/{e[1]:.3f}, '
          f'linear RDL <= -1 {e_linear[0]:.3f}/{e_linear[1]:.3f}')
    assert (e > 0.02).all() and (e < 0.5).all()
    assert (e_linear > 0.02).all()
    # with the file's stops and dampers as well
    _, full = file_elements()
    e_full, _ = lift_off_fractions(v, full, 'E', 40.0, seed=1)
    print(f'  with the stops and dampers of {NONLINEAR_FILE.name}: '
          f'{e_full[0]:.3f}/{e_full[1]:.3f}')
    assert (e_full > 0.02).all() and (e_full < 0.5).all()


def test_simulate_nonlinear_is_the_simulator_on_the_wheel_pair():
    v, el = file_elements()
    speed, fs = 40 / 3.6, 500.0
    q = RoadStream(RoadSpectrum.from_class('E'), speed / fs, seed=9).next(5000)
    ride = simulate_nonlinear(v, el, q, fs, speed, states=True)
    linear = simulate(v, q, fs, speed)
    np.testing.assert_array_equal(ride.t, linear.t)
    u = np.column_stack([ride.q_front, ride.q_rear])
    y, x, ev = NonlinearHalfCarSimulator(v, el, fs).step(u, return_states=True, return_events=True)
    for i, name in enumerate(OUTPUT_NAMES):
        np.testing.assert_array_equal(ride.outputs[name], y[:, i])
    for i, name in enumerate(EVENT_NAMES):
        np.testing.assert_array_equal(ride.events[name], ev[:, i])
    np.testing.assert_array_equal(ride.states, x)
    # outputs are the actual forces: load = tyre force - G, RDL = load / G
    for axle, G in zip(('front', 'rear'), static_loads(v)):
        load = ride.outputs[f'{axle}_tire_load']
        np.testing.assert_allclose(load, ride.events[f'{axle}_tire_force'] - G, atol=1e-9 * G)
        np.testing.assert_allclose(ride.outputs[f'{axle}_rdl'] * G, load, atol=1e-9 * G)


# -- the parameter table and the file keys --------------------------------------------------

def test_the_file_loads_and_round_trips():
    v, el = file_elements()
    assert v == load_vehicle()                      # the same 18 keys as config/emorv.yaml
    front = el.front
    assert front.tire_lift_off and front.has_bump_stop and front.has_rebound_stop
    assert front.has_damper_table and not front.has_spring_table
    # digressive, rebound harder than bound
    for e in (el.front, el.rear):
        vel, force = np.array(e.damper_velocity), np.array(e.damper_force)
        slopes = np.diff(force) / np.diff(vel)
        assert (np.diff(slopes[vel[1:] > 0]) < 0).all()        # rebound side flattens outwards
        assert (np.diff(slopes[vel[:-1] < 0]) > 0).all()       # and so does the bound side
        assert (force[vel > 0] > -force[vel < 0][::-1]).all()  # rebound harder than bound
    mapping = el.as_mapping()
    assert set(mapping) == set(NONLINEAR_KEYS)
    assert elements_from_mapping(mapping, 'x') == el
    assert not set(NONLINEAR_KEYS) & set(PARAMETER_NAMES)


def test_model_selects_and_neutral_values_mean_absent():
    assert elements_from_mapping({}, 'f') is None
    assert elements_from_mapping({'model': 'linear', 'front_tire_lift_off': True}, 'f') is None
    el = elements_from_mapping({'model': 'nonlinear'}, 'f')
    assert el == NonlinearElements() and el.is_linear
    neutral = {'model': 'nonlinear', 'front_bump_stop_travel': 0.0,
               'front_bump_stop_stiffness': 0.0, 'front_damper_velocity': [],
               'front_damper_force': [], 'front_damper_bound': 0.0, 'front_tire_lift_off': False}
    assert elements_from_mapping(neutral, 'f').is_linear
    unset = {key: None for key in NONLINEAR_KEYS}             # declared, unset ROS parameters
    assert elements_from_mapping(unset, 'f') is None
    assert elements_from_mapping({**unset, 'model': 'nonlinear'}, 'f').is_linear
    # the vehicle's own keys are not this function's business
    assert elements_from_mapping({'body_mass': 420.0, 'model': 'nonlinear'}, 'f').is_linear
    # ROS hands double arrays over as array('d')
    el = elements_from_mapping({'model': 'nonlinear',
                                'rear_damper_velocity': array.array('d', [-1.0, 0.0, 1.0]),
                                'rear_damper_force': array.array('d', [-500.0, 0.0, 900.0])}, 'f')
    assert el.rear.damper_force == (-500.0, 0.0, 900.0)


@pytest.mark.parametrize('values, key, why', [
    ({'model': 'semi'}, 'model', "must be \"linear\" or \"nonlinear\", got 'semi'"),
    ({'front_tire_lift_off': 'yes'}, 'front_tire_lift_off', "true or false, got 'yes'"),
    ({'front_bump_stop_stiffness': 50000}, 'front_bump_stop_stiffness', '50000 is an integer'),
    ({'rear_bump_stop_progression': '1.5e6'}, 'rear_bump_stop_progression', 'write 1500000.0'),
    ({'front_bump_stop_stiffness': -1.0}, 'front_bump_stop_stiffness', 'must be >= 0, got -1.0'),
    ({'front_rebound_stop_travel': float('nan')}, 'front_rebound_stop_travel', 'finite'),
    ({'front_bump_stop_stiffness': 5e4}, 'front_bump_stop_travel',
     'must be > 0 m with a bump stop'),
    ({'rear_rebound_stop_travel': 0.07}, 'rear_rebound_stop_stiffness',
     'rebound_stop_travel is 0.07'),
    ({'front_damper_velocity': [-1.0, 0.0, 1.0], 'front_damper_force': [-1.0, 0.0]},
     'front_damper_velocity', '3 values but damper_force has 2'),
    ({'front_damper_velocity': [-1.0, 1, 2.0], 'front_damper_force': [-1.0, 0.0, 1.0]},
     'front_damper_velocity', '1 in [-1.0, 1, 2.0] is an integer'),
    ({'front_damper_velocity': [-1.0, 1.0], 'front_damper_force': [-1.0, 1.0]},
     'front_damper_velocity', 'must contain the point 0.0'),
    ({'front_damper_velocity': [-1.0, 0.0, 1.0], 'front_damper_force': [-1.0, 5.0, 9.0]},
     'front_damper_force', 'must be 0.0 where damper_velocity is 0.0'),
    ({'front_damper_velocity': [-1.0, 0.0, 0.0, 1.0], 'front_damper_force': [-1.0, 0.0, 0.0, 1.0]},
     'front_damper_velocity', 'must increase strictly'),
    ({'front_damper_velocity': [-1.0, 0.0, 1.0], 'front_damper_force': [1.0, 0.0, 1.0]},
     'front_damper_force', 'must not decrease'),
    ({'rear_spring_deflection': [-0.1, 0.0, 0.1], 'rear_spring_force': [-10.0, 0.0, 0.0]},
     'rear_spring_force', 'must increase strictly'),
    ({'rear_spring_deflection': 0.1, 'rear_spring_force': [0.0]}, 'rear_spring_deflection',
     'list of numbers'),
    ({'front_damper_velocity': [-1.0, 0.0, 1.0], 'front_damper_force': [-1.0, 0.0, 1.0],
      'front_damper_bound': 1000.0}, 'front_damper_bound', 'not both'),
])
def test_bad_values_give_one_line_naming_file_key_and_value(values, key, why):
    with pytest.raises(VehicleFileError) as info:
        elements_from_mapping({'model': 'nonlinear', **values}, 'cfg.yaml')
    message = str(info.value)
    assert '\n' not in message
    assert message.startswith(f'cfg.yaml: vehicle.{key}: '), message
    assert why in message, message


def test_one_sided_coefficients_keep_the_linear_damping_on_the_other_side():
    v = load_vehicle()
    el = elements_from_mapping({'model': 'nonlinear', 'front_damper_rebound': 2500.0}, 'f')
    law = Axle(v, el, 'front')
    assert law.suspension_force(0.0, -0.1) == pytest.approx(-0.1 * v.front_suspension_damping)
    assert law.suspension_force(0.0, 0.1) == pytest.approx(250.0)
    # and the simulator follows the same law (a short ride on a rough road against solve_ivp
    # would be slow; against the coefficient as a two-point-per-side table instead)
    table = AxleElements(damper_velocity=(-1.0, 0.0, 1.0),
                         damper_force=(-v.front_suspension_damping, 0.0, 2500.0))
    u = road_inputs(v, 'D', 40.0, 500.0, 10.0, seed=8)
    y1 = NonlinearHalfCarSimulator(v, el, 500.0).step(u)
    y2 = NonlinearHalfCarSimulator(v, NonlinearElements(table, AxleElements()), 500.0).step(u)
    assert_columns_close(y1, y2, 1e-9)
