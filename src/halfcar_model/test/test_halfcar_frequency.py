"""Frequency-domain half-car and quarter car against second methods: a direct solve of the
Lagrange matrices, the state-space transfer matrix, and the Lyapunov stationary covariance."""

import numpy as np
import pytest
import scipy.linalg

from halfcar_model import frequency, matrices
from halfcar_model.quarter_car import QuarterCar
from halfcar_model.state_space import state_space
from halfcar_model.vehicle import load_vehicle
from ride_common.constants import GRAVITY
from road_profile.iso8608 import RoadSpectrum


def direct_response(v, f, u):
    """Outputs per road amplitude u (2,) by solving (K - w^2 M + j w C) q = (K_u + j w C_u) u."""
    M = matrices.mass_matrix(v)
    K, Ku = matrices.stiffness_matrices(v)
    C, Cu = matrices.damping_matrices(v)
    Cq, Cv, Ca, Du, Dv = matrices.output_matrices(v)
    out = []
    for w in 2 * np.pi * np.asarray(f):
        q = np.linalg.solve(K - w ** 2 * M + 1j * w * C, (Ku + 1j * w * Cu) @ u)
        out.append((Cq + 1j * w * Cv - w ** 2 * Ca) @ q + (Du + 1j * w * Dv) @ u)
    return np.array(out)


@pytest.mark.parametrize('tire_damping', [0.0, 200.0])
def test_condensed_response_equals_direct_solve(tire_damping):
    v = load_vehicle().replace(front_tire_damping=tire_damping, rear_tire_damping=tire_damping)
    f = np.geomspace(0.05, 100, 97)
    u = np.array([1.0, 0.4 - 0.7j])
    H = frequency.frequency_response(v, f, inputs=tuple(u))
    ref = direct_response(v, f, u)
    for j, name in enumerate(matrices.OUTPUT_NAMES):
        np.testing.assert_allclose(H[name], ref[:, j], rtol=1e-9, atol=1e-12 * np.abs(ref[:, j]).max())


def test_condensed_response_equals_state_space_transfer_matrix():
    v = load_vehicle().replace(front_tire_damping=80.0, rear_tire_damping=80.0)
    f = np.geomspace(0.1, 80, 64)
    speed = 30 / 3.6
    H = frequency.frequency_response(v, f, speed=speed)
    G = state_space(v).frequency_response(f)                # (nf, outputs, 2)
    u = np.stack([np.ones_like(f), np.exp(-2j * np.pi * f * v.wheelbase / speed)], axis=-1)
    ref = np.einsum('foi,fi->fo', G, u)
    for j, name in enumerate(matrices.OUTPUT_NAMES):
        np.testing.assert_allclose(H[name], ref[:, j], rtol=1e-8, atol=1e-12 * np.abs(ref[:, j]).max())


def test_response_broadcasts_over_candidate_designs():
    v = load_vehicle()
    k = np.array([30e3, 38e3, 50e3])[:, None]
    batch = v.replace(front_suspension_stiffness=k)
    f = np.geomspace(0.5, 50, 40)
    H = frequency.frequency_response(batch, f, speed=8.0)
    assert H['seat_accel'].shape == (3, 40)
    one = frequency.frequency_response(v.replace(front_suspension_stiffness=50e3), f, speed=8.0)
    np.testing.assert_allclose(H['seat_accel'][2], one['seat_accel'], rtol=1e-14)


def test_low_frequency_limits():
    """At f -> 0 the vehicle follows the road: deflections and dynamic loads vanish, and the
    seat follows the road displacement (acceleration -w^2 per metre)."""
    v = load_vehicle()
    f = np.array([1e-4])
    H = frequency.frequency_response(v, f, inputs=(1.0, 1.0))
    w2 = (2 * np.pi * f) ** 2
    assert abs(H['seat_accel'][0] / -w2[0]) == pytest.approx(1.0, rel=1e-5)
    assert abs(H['front_deflection'][0]) < 1e-6
    assert abs(H['rear_rdl'][0]) < 1e-6


def test_rear_delay_of_one_wheelbase():
    """At a frequency where L/v is a whole period the rear input equals the front one."""
    v = load_vehicle()
    speed = 10.0
    f_same = speed / v.wheelbase          # delay = 1 period
    H = frequency.frequency_response(v, [f_same], speed=speed)
    ref = frequency.frequency_response(v, [f_same], inputs=(1.0, 1.0))
    for name in matrices.OUTPUT_NAMES:
        np.testing.assert_allclose(H[name], ref[name], rtol=1e-12)


def lyapunov_rms(qc: QuarterCar, velocity_psd_one_sided: float):
    """Stationary RMS of body acceleration, deflection and tyre load under white road velocity.

    States x = [z - z_u, zdot, z_u - q, z_udot], input w = qdot with E[w(t) w(s)] = W delta,
    W = G/2 for a one-sided PSD G per Hz.
    """
    m, mu, k, c, kt = qc.sprung_mass, qc.unsprung_mass, qc.stiffness, qc.damping, qc.tire_stiffness
    A = np.array([[0, 1, 0, -1],
                  [-k / m, -c / m, 0, c / m],
                  [0, 0, 0, 1],
                  [k / mu, c / mu, -kt / mu, -c / mu]])
    B = np.array([[0], [0], [-1], [0]])
    W = velocity_psd_one_sided / 2
    P = scipy.linalg.solve_continuous_lyapunov(A, -B @ B.T * W)
    accel = np.array([[-k / m, -c / m, 0, c / m]])
    load = np.array([[0, 0, -kt, 0]])
    defl = np.array([[1, 0, 0, 0]])
    return {name: float(np.sqrt((Cr @ P @ Cr.T)[0, 0])) for name, Cr in
            (('body_accel', accel), ('deflection', defl), ('tire_load', load))}


@pytest.mark.parametrize('axle', ['front', 'rear'])
def test_quarter_car_rms_equals_lyapunov_covariance(axle):
    v = load_vehicle()
    qc = QuarterCar.of_axle(v, axle)
    road, speed = RoadSpectrum.from_class('C'), 30 / 3.6
    # w = 2 makes the road velocity white: (2 pi f)^2 G_q(f) = 4 pi^2 G_d(n0) n0^2 v
    white = 4 * np.pi ** 2 * road.gd_n0 * road.n0 ** 2 * speed
    ref = lyapunov_rms(qc, white)
    got = qc.response_rms(speed, road, band=(1e-3, 1e4), lines=20000)
    for name, value in ref.items():
        assert got[name] == pytest.approx(value, rel=0.01), name
    assert got['rdl'] == pytest.approx(ref['tire_load'] / (GRAVITY * (qc.sprung_mass + qc.unsprung_mass)), rel=0.01)


def test_default_grid_integration_is_converged():
    """256 log-spaced lines give the RMS within 0.2% of a 16x finer grid."""
    v = load_vehicle()
    road, speed = RoadSpectrum.from_class('C'), 30 / 3.6
    coarse = frequency.response_rms(v, speed, road)
    fine = frequency.response_rms(v, speed, road, lines=4096)
    for name in matrices.OUTPUT_NAMES:
        assert coarse[name] == pytest.approx(fine[name], rel=2e-3), name


def test_response_psd_units_and_scaling():
    """Doubling G_d(n0) doubles every PSD; the RMS is the root of the integrated PSD."""
    v = load_vehicle()
    f = frequency.frequency_grid()
    speed = 20 / 3.6
    one = frequency.response_psd(v, speed, RoadSpectrum(1e-4), f)
    two = frequency.response_psd(v, speed, RoadSpectrum(2e-4), f)
    np.testing.assert_allclose(two['seat_accel'], 2 * one['seat_accel'], rtol=1e-14)
    rms = frequency.response_rms(v, speed, RoadSpectrum(1e-4))
    assert rms['seat_accel'] == pytest.approx(np.sqrt(np.trapezoid(one['seat_accel'], f)), rel=5e-3)


def test_body_accelerations_above_the_axles_are_the_rigid_body_kinematics():
    """The body point above each axle accelerates as z_b'' + x theta'' (x = +a, -b): checked in
    the frequency domain and in the time domain against the body and pitch outputs."""
    from halfcar_model.simulate import simulate
    v = load_vehicle()
    f = np.geomspace(0.2, 60, 50)
    H = frequency.frequency_response(v, f, speed=30 / 3.6)
    a, b = v.cg_to_front_axle, v.cg_to_rear_axle
    np.testing.assert_allclose(H['front_body_accel'], H['body_accel'] + a * H['pitch_accel'], rtol=1e-12)
    np.testing.assert_allclose(H['rear_body_accel'], H['body_accel'] - b * H['pitch_accel'], rtol=1e-12)
    road = 0.01 * np.sin(2 * np.pi * np.arange(3000) / 173.0)
    y = simulate(v, road, 500.0, 30 / 3.6).outputs
    scale = np.abs(y['front_body_accel']).max()
    np.testing.assert_allclose(y['front_body_accel'], y['body_accel'] + a * y['pitch_accel'], atol=1e-9 * scale)
    np.testing.assert_allclose(y['rear_body_accel'], y['body_accel'] - b * y['pitch_accel'], atol=1e-9 * scale)


@pytest.mark.parametrize('sensors', [('imu', 'imu'), ('travel', 'travel'), ('imu', 'travel')])
def test_body_response_to_the_wheels_equals_the_whole_vehicle(sensors):
    """The body's response to the measured axle motion (hub acceleration or suspension travel)
    against the whole 5-DOF vehicle solved directly (M, C, K): over two independent road inputs
    the body channels are that response times the wheel channels, whatever the tyres."""
    v = load_vehicle().replace(front_tire_damping=150.0, rear_tire_damping=90.0)
    f = np.geomspace(0.3, 60, 41)
    col = {name: j for j, name in enumerate(matrices.OUTPUT_NAMES)}
    responses = [direct_response(v, f, np.array(u)) for u in ((1.0, 0.0), (0.0, 1.0))]
    wheel = {'imu': '{}_unsprung_accel', 'travel': '{}_deflection'}
    U = np.stack([np.stack([r[:, col[wheel[s].format(axle)]] for r in responses], axis=-1)
                  for s, axle in zip(sensors, ('front', 'rear'))], axis=1)         # (f, 2, roads)
    H = frequency.body_response(v, f, sensors)
    for name in frequency.BODY_OUTPUTS:
        Y = np.stack([r[:, col[name]] for r in responses], axis=-1)             # (f, roads)
        expected = np.einsum('fr,frw->fw', Y, np.linalg.inv(U))               # per wheel channel
        got = np.stack(H[name], axis=-1)
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # tyres and unsprung masses drop out
    other = v.replace(front_tire_stiffness=2 * v.front_tire_stiffness, rear_unsprung_mass=90.0)
    for name, h in frequency.body_response(other, f, sensors).items():
        np.testing.assert_array_equal(np.stack(h), np.stack(H[name]))
