"""Time-domain simulation: exactness of the discretisation, block-wise equals one-shot, and
agreement with the frequency domain on a long random road."""

import numpy as np
import pytest
import scipy.signal

from halfcar_model import frequency, matrices
import halfcar_model.simulate as simulate_module
from halfcar_model.simulate import HalfCarSimulator, Simulator, discretize_foh, simulate
from halfcar_model.state_space import state_space
from halfcar_model.vehicle import load_vehicle
from road_profile.iso8608 import RoadSpectrum
from road_profile.wheel_inputs import TransportDelay, delay_samples, wheel_input_pair


def assert_columns_close(actual, desired, rel):
    """Each column equal to ``rel`` of that column's largest magnitude."""
    scale = np.abs(desired).max(axis=0)
    worst = (np.abs(actual - desired).max(axis=0) / np.where(scale > 0, scale, 1.0)).max()
    assert worst <= rel, f'largest column-relative difference {worst:.3g} > {rel:g}'


def random_road(fs, duration, spectrum, speed, band, seed=0):
    """Road under the front wheel with the one-sided temporal PSD G_q over ``band``: random
    phases on the FFT lines of a periodic record (built here, independent of road_profile)."""
    n = int(duration * fs)
    f = np.fft.rfftfreq(n, 1 / fs)
    amp = np.zeros_like(f)
    inside = (f >= band[0]) & (f <= band[1])
    amp[inside] = np.sqrt(spectrum.temporal(f[inside], speed) * (fs / n) / 2) * n
    phase = np.random.default_rng(seed).uniform(0, 2 * np.pi, f.size)
    return np.fft.irfft(amp * np.exp(1j * phase), n)


def test_time_domain_rms_agrees_with_frequency_domain():
    v = load_vehicle()
    speed, fs, band = 30 / 3.6, 1000.0, (0.5, 40.0)
    road = RoadSpectrum.from_class('C')
    q = random_road(fs, 400.0, road, speed, band)
    ride = simulate(v, q, fs, speed)
    settled = ride.t > 5.0                       # past the run-in transient
    fd = frequency.response_rms(v, speed, road, band=band, lines=2048)
    for name in matrices.OUTPUT_NAMES:
        td = np.sqrt(np.mean(ride.outputs[name][settled] ** 2))
        assert td == pytest.approx(fd[name], rel=0.02), name


def test_block_wise_equals_one_shot():
    v = load_vehicle().replace(front_tire_damping=100.0, rear_tire_damping=100.0)
    rng = np.random.default_rng(7)
    u = np.cumsum(rng.normal(size=(50_000, 2)), axis=0) * 1e-4
    one = HalfCarSimulator(v, 1000.0).step(u)
    sim = HalfCarSimulator(v, 1000.0)
    edges = [0, 1, 2, 9, 1000, 1001, 20_000, 37_123, 50_000]
    blocks = [sim.step(u[a:b]) for a, b in zip(edges[:-1], edges[1:])]
    assert_columns_close(np.vstack(blocks), one, 1e-12)


def test_first_order_hold_is_exact_for_a_piecewise_linear_road():
    """The same piecewise-linear road simulated at 100 Hz and at 100 x 64 Hz (the fine road is
    the coarse one linearly interpolated): the states agree at the coarse samples."""
    v = load_vehicle()
    rng = np.random.default_rng(11)
    coarse = rng.normal(size=(400, 2)) * 0.01
    up = 64
    t_c = np.arange(400)
    t_f = np.arange((400 - 1) * up + 1) / up
    fine = np.column_stack([np.interp(t_f, t_c, coarse[:, i]) for i in range(2)])
    yc, xc = HalfCarSimulator(v, 100.0).step(coarse, return_states=True)
    yf, xf = HalfCarSimulator(v, 100.0 * up).step(fine, return_states=True)
    assert_columns_close(xf[::up], xc, 1e-9)
    assert_columns_close(yf[::up], yc, 1e-9)


def test_modal_recursion_equals_scipy_dlsim():
    """Our vectorised recursion against scipy's per-sample discrete simulation of the same
    first-order-hold model (scipy.signal.cont2discrete 'foh')."""
    v = load_vehicle()
    ss = state_space(v)
    fs = 500.0
    u = np.cumsum(np.random.default_rng(2).normal(size=(3000, 2)), axis=0) * 1e-3
    x0 = np.concatenate([matrices.rigid_placement(v, u[0]), np.zeros(5)])
    Ad, Bd, Cd, Dd, _ = scipy.signal.cont2discrete((ss.A, ss.B, ss.C, ss.D), 1 / fs, method='foh')
    # cont2discrete's FOH realisation has the state x - Gamma1 u
    _, _, G1 = discretize_foh(ss.A, ss.B, 1 / fs)
    _, y_ref, _ = scipy.signal.dlsim((Ad, Bd, Cd, Dd, 1 / fs), u, x0=x0 - G1 @ u[0])
    y = HalfCarSimulator(v, fs).step(u)
    assert_columns_close(y, y_ref, 1e-9)


def test_starts_at_rest_in_static_equilibrium():
    v = load_vehicle()
    u = np.full((200, 2), [0.02, -0.01])
    y = HalfCarSimulator(v, 1000.0).step(u)
    np.testing.assert_allclose(y, 0.0, atol=1e-10)


def test_near_defective_fallback_matches_modal_path(monkeypatch):
    ss = state_space(load_vehicle())
    u = np.random.default_rng(4).normal(size=(500, 2)) * 0.01
    modal = Simulator(ss, 200.0)
    monkeypatch.setattr(simulate_module, 'MAX_EIGENVECTOR_CONDITION', 0.0)
    physical = Simulator(ss, 200.0)
    assert modal.modal and not physical.modal
    np.testing.assert_allclose(physical.step(u), modal.step(u), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('wheelbase, speed, fs, D', [
    (1.5, 30 / 3.6, 1000.0, 180.0),        # 180.00000000000003 in floating point: snapped
    (1.5, 7.0, 100.0, 1.5 * 100 / 7),      # fractional delay
    (0.75, 10.0, 40.0, 3.0),
])
def test_transport_delay_streaming_equals_interpolation(wheelbase, speed, fs, D):
    assert delay_samples(wheelbase, speed, fs) == pytest.approx(D, rel=1e-15)
    q = np.random.default_rng(1).normal(size=1000)
    k = np.arange(q.size)
    k0 = int(np.ceil(D))
    ref_q2 = np.interp(k[k0:] - D, k, q)           # q_2(t) = q_1(t - L/v)
    td = TransportDelay(delay_samples(wheelbase, speed, fs))
    pieces = [td.push(q[a:b]) for a, b in [(0, 1), (1, 2), (2, 500), (500, 1000)]]
    q1 = np.concatenate([p[0] for p in pieces])
    q2 = np.concatenate([p[1] for p in pieces])
    np.testing.assert_array_equal(q1, q[k0:])
    np.testing.assert_allclose(q2, ref_q2, rtol=0, atol=1e-13)
    b1, b2 = wheel_input_pair(q, fs, wheelbase, speed)
    np.testing.assert_array_equal(b1, q1)
    np.testing.assert_array_equal(b2, q2)
