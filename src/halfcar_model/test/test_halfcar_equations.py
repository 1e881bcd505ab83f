"""The half-car's equations of motion against independent references: Newton's laws written
out by hand, static equilibrium under gravity, eigen-solutions, and closed forms."""

import numpy as np
import pytest
import scipy.linalg

from halfcar_model import matrices
from halfcar_model.modal import axles, modes
from halfcar_model.state_space import state_space
from halfcar_model.vehicle import load_vehicle
from ride_common.constants import GRAVITY


@pytest.fixture
def vehicle():
    # tyre damping on, so every term of the equations is exercised
    return load_vehicle().replace(front_tire_damping=150.0, rear_tire_damping=120.0)


def test_mass_and_stiffness_symmetric_positive_definite(vehicle):
    M = matrices.mass_matrix(vehicle)
    K, _ = matrices.stiffness_matrices(vehicle)
    C, _ = matrices.damping_matrices(vehicle)
    for X in (M, K, C):
        np.testing.assert_array_equal(X, X.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert np.all(np.linalg.eigvalsh(K) > 0)
    np.linalg.cholesky(K)


def newton_forces(v, q, qd, u, ud):
    """Net generalised force on each coordinate from free-body diagrams (N, N m)."""
    zs, zb, th, z1, z2 = q
    zsd, zbd, thd, z1d, z2d = qd
    a, b, ls = v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position
    # element forces, positive = tension pulling the upper mass down
    Fs = v.seat_stiffness * (zs - zb - ls * th) + v.seat_damping * (zsd - zbd - ls * thd)
    Ff = v.front_suspension_stiffness * (zb + a * th - z1) + v.front_suspension_damping * (zbd + a * thd - z1d)
    Fr = v.rear_suspension_stiffness * (zb - b * th - z2) + v.rear_suspension_damping * (zbd - b * thd - z2d)
    Ft1 = v.front_tire_stiffness * (z1 - u[0]) + v.front_tire_damping * (z1d - ud[0])
    Ft2 = v.rear_tire_stiffness * (z2 - u[1]) + v.rear_tire_damping * (z2d - ud[1])
    return np.array([
        -Fs,                                  # seat: cushion only
        Fs - Ff - Fr,                         # body bounce
        ls * Fs - a * Ff + b * Fr,            # body pitch: moments about the CG, nose up
        Ff - Ft1,                             # front unsprung
        Fr - Ft2,                             # rear unsprung
    ])


def test_lagrange_matrices_match_newtons_equations(vehicle):
    rng = np.random.default_rng(3)
    M = matrices.mass_matrix(vehicle)
    K, Ku = matrices.stiffness_matrices(vehicle)
    C, Cu = matrices.damping_matrices(vehicle)
    masses = np.array([vehicle.seat_mass, vehicle.body_mass, vehicle.pitch_inertia,
                       vehicle.front_unsprung_mass, vehicle.rear_unsprung_mass])
    np.testing.assert_allclose(np.diag(M), masses)
    for _ in range(20):
        q, qd = rng.normal(size=5) * 0.01, rng.normal(size=5) * 0.1
        u, ud = rng.normal(size=2) * 0.01, rng.normal(size=2) * 0.1
        lagrange = -C @ qd - K @ q + Ku @ u + Cu @ ud
        np.testing.assert_allclose(lagrange, newton_forces(vehicle, q, qd, u, ud), rtol=1e-12, atol=1e-9)


def test_static_equilibrium_under_gravity_gives_the_static_tire_loads(vehicle):
    """K q = gravity forces; the tyre compressions times k_t must equal G_1, G_2 as defined."""
    K, _ = matrices.stiffness_matrices(vehicle)
    weights = -GRAVITY * np.array([vehicle.seat_mass, vehicle.body_mass, 0.0,
                                   vehicle.front_unsprung_mass, vehicle.rear_unsprung_mass])
    q = np.linalg.solve(K, weights)
    front_load = -vehicle.front_tire_stiffness * q[3]
    rear_load = -vehicle.rear_tire_stiffness * q[4]
    v, L = vehicle, vehicle.wheelbase
    G1 = GRAVITY * (v.front_unsprung_mass + v.body_mass * v.cg_to_rear_axle / L
                    + v.seat_mass * (v.cg_to_rear_axle + v.seat_position) / L)
    G2 = GRAVITY * (v.rear_unsprung_mass + v.body_mass * v.cg_to_front_axle / L
                    + v.seat_mass * (v.cg_to_front_axle - v.seat_position) / L)
    np.testing.assert_allclose([front_load, rear_load], [G1, G2], rtol=1e-12)
    np.testing.assert_allclose([v.front_static_load, v.rear_static_load], [G1, G2], rtol=1e-14)
    total = GRAVITY * (v.body_mass + v.seat_mass + v.front_unsprung_mass + v.rear_unsprung_mass)
    assert front_load + rear_load == pytest.approx(total, rel=1e-12)


def test_rigid_placement_is_an_equilibrium(vehicle):
    K, Ku = matrices.stiffness_matrices(vehicle)
    u = np.array([0.031, -0.012])
    q = matrices.rigid_placement(vehicle, u)
    np.testing.assert_allclose(K @ q, Ku @ u, atol=1e-9)


def test_undamped_modes_equal_the_generalised_eigenproblem():
    v = load_vehicle()
    undamped = v.replace(seat_damping=0.0, front_suspension_damping=0.0, rear_suspension_damping=0.0)
    K, _ = matrices.stiffness_matrices(undamped)
    w2 = scipy.linalg.eigh(K, matrices.mass_matrix(undamped), eigvals_only=True)
    found = modes(undamped)
    np.testing.assert_allclose([m['frequency_hz'] for m in found], np.sqrt(w2) / (2 * np.pi), rtol=1e-9)
    assert all(abs(m['damping_ratio']) < 1e-9 for m in found)


def test_damped_modes_solve_the_quadratic_eigenproblem(vehicle):
    M = matrices.mass_matrix(vehicle)
    K, _ = matrices.stiffness_matrices(vehicle)
    C, _ = matrices.damping_matrices(vehicle)
    found = modes(vehicle)
    assert len(found) == 5
    assert [m['frequency_hz'] for m in found] == sorted(m['frequency_hz'] for m in found)
    for m in found:
        wn, zeta = 2 * np.pi * m['frequency_hz'], m['damping_ratio']
        lam = wn * (-zeta + 1j * np.sqrt(1 - zeta ** 2))
        smallest = np.linalg.svd(lam ** 2 * M + lam * C + K, compute_uv=False)[-1]
        assert smallest < 1e-9 * np.linalg.norm(K)


def test_default_vehicle_modes_are_the_expected_kinds():
    kinds = [m['dominant_dof'] for m in modes(load_vehicle())]
    assert sorted(kinds[:2]) == ['body_bounce', 'body_pitch']
    assert kinds[2] == 'seat'
    assert sorted(kinds[3:]) == ['front_unsprung', 'rear_unsprung']


def test_axle_frequency_and_damping_ratio_closed_form():
    v = load_vehicle()
    mf = 420 * 0.7 / 1.5 + 80 * (0.7 + 0.1) / 1.5
    mr = 420 * 0.8 / 1.5 + 80 * (0.8 - 0.1) / 1.5
    got = axles(v)
    assert got['front']['sprung_mass_kg'] == pytest.approx(mf, rel=1e-14)
    assert got['rear']['sprung_mass_kg'] == pytest.approx(mr, rel=1e-14)
    assert got['front']['natural_frequency_hz'] == pytest.approx(np.sqrt(38000 / mf) / (2 * np.pi), rel=1e-14)
    assert got['rear']['natural_frequency_hz'] == pytest.approx(np.sqrt(42000 / mr) / (2 * np.pi), rel=1e-14)
    assert got['front']['damping_ratio'] == pytest.approx(1800 / (2 * np.sqrt(38000 * mf)), rel=1e-14)
    assert got['rear']['damping_ratio'] == pytest.approx(2000 / (2 * np.sqrt(42000 * mr)), rel=1e-14)


def test_state_space_reproduces_the_second_order_equations(vehicle):
    """A, B, C, D, E against M, C, K: at random (q, qdot, u, udot), xdot and y are consistent."""
    ss = state_space(vehicle)
    M = matrices.mass_matrix(vehicle)
    K, Ku = matrices.stiffness_matrices(vehicle)
    C, Cu = matrices.damping_matrices(vehicle)
    Cq, Cv, Ca, Du, Dv = matrices.output_matrices(vehicle)
    rng = np.random.default_rng(5)
    q, qd, u, ud = rng.normal(size=5), rng.normal(size=5), rng.normal(size=2), rng.normal(size=2)
    qdd = np.linalg.solve(M, -C @ qd - K @ q + Ku @ u + Cu @ ud)
    x = np.concatenate([q, qd]) - ss.input_shift @ u
    xdot = ss.A @ x + ss.B @ u
    # d/dt of x = [q, qdot - G u] is [qdot - G u + G u, qddot - G udot]
    G = ss.input_shift[5:]
    np.testing.assert_allclose(xdot[:5], qd, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(xdot[5:], qdd - G @ ud, rtol=1e-10, atol=1e-9)
    y = ss.C @ x + ss.D @ u + ss.E @ ud
    np.testing.assert_allclose(y, Cq @ q + Cv @ qd + Ca @ qdd + Du @ u + Dv @ ud, rtol=1e-10, atol=1e-9)
