"""The compiled simulation kernel against an independent reference: the plain first-order-hold
recursion in physical coordinates, x[k] = Phi x[k-1] + Gamma0 u[k-1] + Gamma1 (u[k] - u[k-1]),
stepped sample by sample in numpy, and scipy.signal.dlsim on the same discretised system.
Agreement is asked to 1e-9 of each output's (and state's) RMS."""

import numpy as np
import pytest
import scipy.signal

from halfcar_model.matrices import rigid_placement
import halfcar_model.simulate as simulate_module
from halfcar_model.simulate import OUTPUT_NAMES, HalfCarSimulator, Simulator, discretize_foh
from halfcar_model.state_space import StateSpace, state_space
from halfcar_model.vehicle import load_vehicle

FS = 1000.0
REL = 1e-9


def reference(ss, fs, u, u_last, x_last, advance_first):
    """Outputs and physical states over u (N, m) continuing from the physical state x_last at
    input u_last; ``advance_first=False``: sample 0 is that state itself (a fresh start)."""
    Phi, G0, G1 = discretize_foh(ss.A, ss.B, 1.0 / fs)
    x = np.asarray(x_last, dtype=float) - ss.input_shift @ u_last     # model state
    u_prev = np.asarray(u_last, dtype=float)
    xs = np.empty((len(u), ss.A.shape[0]))
    du = np.empty_like(u)
    for k, uk in enumerate(u):
        if k or advance_first:
            x = Phi @ x + G0 @ u_prev + G1 @ (uk - u_prev)
        du[k] = uk - u_prev
        u_prev = uk
        xs[k] = x
    y = xs @ ss.C.T + u @ ss.D.T + du * fs @ ss.E.T
    return y, xs + u @ ss.input_shift.T


def assert_close_to_rms(actual, desired, rel=REL):
    """Every column within ``rel`` of that column's RMS."""
    assert actual.shape == desired.shape
    rms = np.sqrt(np.mean(desired ** 2, axis=0))
    worst = (np.abs(actual - desired).max(axis=0) / np.where(rms > 0, rms, 1.0)).max()
    assert worst <= rel, f'largest RMS-relative difference {worst:.3g} > {rel:g}'


def road(n, seed=0, m=2):
    """A rough random-walk road (m) with a few steps: every mode is excited."""
    rng = np.random.default_rng(seed)
    u = np.cumsum(rng.normal(size=(n, m)), axis=0) * 1e-4
    u[n // 3:] += 0.01
    return u


def equilibrium(v, u0):
    return np.concatenate([rigid_placement(v, u0), np.zeros(5)])


def vehicles():
    v = load_vehicle()
    return {'default': v,
            'tyre damping': v.replace(front_tire_damping=150.0, rear_tire_damping=90.0)}


@pytest.mark.parametrize('name', ['default', 'tyre damping'])
def test_one_shot_equals_reference(name):
    v = vehicles()[name]
    ss = state_space(v)
    assert np.any(ss.E) == (name == 'tyre damping')
    u = road(30_000, seed=1)
    y_ref, x_ref = reference(ss, FS, u, u[0], equilibrium(v, u[0]), advance_first=False)
    y, x = HalfCarSimulator(v, FS).step(u, return_states=True)
    assert_close_to_rms(y, y_ref)
    assert_close_to_rms(x, x_ref)
    np.testing.assert_array_equal(HalfCarSimulator(v, FS).step(u), y)


def test_dlsim_on_the_discretised_system():
    """scipy's per-sample loop on (Phi, [Gamma0 - Gamma1, Gamma1]) with inputs [u[k], u[k+1]]
    gives the states; outputs from them."""
    v = vehicles()['tyre damping']
    ss = state_space(v)
    u = road(5000, seed=2)
    Phi, G0, G1 = discretize_foh(ss.A, ss.B, 1.0 / FS)
    n = ss.A.shape[0]
    x0 = equilibrium(v, u[0]) - ss.input_shift @ u[0]
    Bd = np.hstack([G0 - G1, G1])
    pair = np.hstack([u[:-1], u[1:]])                 # x[k+1] = Phi x[k] + Bd [u[k], u[k+1]]
    _, xs, _ = scipy.signal.dlsim((Phi, Bd, np.eye(n), np.zeros((n, 4)), 1.0 / FS), pair, x0=x0)
    x_model = np.vstack([xs, xs[-1:] @ Phi.T + pair[-1:] @ Bd.T])
    du = np.vstack([np.zeros((1, 2)), np.diff(u, axis=0)])
    y_ref = x_model @ ss.C.T + u @ ss.D.T + du * FS @ ss.E.T
    y, x = HalfCarSimulator(v, FS).step(u, return_states=True)
    assert_close_to_rms(y, y_ref)
    assert_close_to_rms(x, x_model + u @ ss.input_shift.T)


@pytest.mark.parametrize('block', [1, 2, 7, 50, Simulator.CHUNK, 16384 + 3])
@pytest.mark.parametrize('states', [False, True])
def test_block_wise_equals_reference(block, states):
    v = vehicles()['tyre damping']
    ss = state_space(v)
    n = 2 * (16384 + 3) + 11 if block > 50 else 3000
    u = road(n, seed=3)
    y_ref, x_ref = reference(ss, FS, u, u[0], equilibrium(v, u[0]), advance_first=False)
    sim = HalfCarSimulator(v, FS)
    parts = [sim.step(u[a:a + block], return_states=states) for a in range(0, n, block)]
    if states:
        assert_close_to_rms(np.vstack([p[1] for p in parts]), x_ref)
        parts = [p[0] for p in parts]
    assert_close_to_rms(np.vstack(parts), y_ref)
    np.testing.assert_array_equal(sim.last_input, u[-1])


def test_irregular_blocks_and_empty_blocks():
    v = vehicles()['tyre damping']
    ss = state_space(v)
    u = road(4000, seed=4)
    y_ref, _ = reference(ss, FS, u, u[0], equilibrium(v, u[0]), advance_first=False)
    sim = HalfCarSimulator(v, FS)
    assert sim.step(np.empty((0, 2))).shape == (0, len(OUTPUT_NAMES)) and not sim.started
    edges = [0, 0, 1, 1, 3, 130, 131, 259, 1000, 1000, 3999, 4000]
    y = np.vstack([sim.step(u[a:b]) for a, b in zip(edges[:-1], edges[1:])])
    assert_close_to_rms(y, y_ref)


def test_start_with_a_given_state():
    v = vehicles()['default']
    ss = state_space(v)
    u = road(2000, seed=5)
    x0 = np.random.default_rng(5).normal(size=10) * 0.01
    x0[5:] = 0.1                                    # off equilibrium and moving
    sim = HalfCarSimulator(v, FS)
    sim.start(u[0], x0)
    y, x = sim.step(u, return_states=True)
    y_ref, x_ref = reference(ss, FS, u, u[0], x0, advance_first=False)
    assert_close_to_rms(y, y_ref)
    assert_close_to_rms(x, x_ref)
    np.testing.assert_allclose(x[0], x0, rtol=0, atol=1e-15)


def test_resume_after_a_parameter_change():
    """Ride on vehicle A, then continue on vehicle B from A's last physical state (what the
    vehicle node does): B's part equals the reference stepped on from that state."""
    a, b = vehicles()['default'], vehicles()['tyre damping']
    u = road(5000, seed=6)
    sim_a = HalfCarSimulator(a, FS)
    _, x_a = sim_a.step(u[:2345], return_states=True)
    u_given = sim_a.last_input
    sim_b = HalfCarSimulator(b, FS)
    sim_b.resume(u_given, x_a[-1])
    u_given[:] = 99.0                               # the simulator keeps its own copy
    assert sim_b.started
    y_b, x_b = sim_b.step(u[2345:], return_states=True)
    y_ref, x_ref = reference(state_space(b), FS, u[2345:], u[2344], x_a[-1], advance_first=True)
    assert_close_to_rms(y_b, y_ref)
    assert_close_to_rms(x_b, x_ref)


def test_the_input_is_not_modified():
    v = vehicles()['default']
    u = road(500, seed=7)
    keep = u.copy()
    sim = HalfCarSimulator(v, FS)
    sim.step(u[:100])
    sim.step(u[100:])
    np.testing.assert_array_equal(u, keep)


def random_model(n_osc, n_real, m, p, seed, tire=True):
    """A stable model of other sizes: n_osc underdamped oscillators and n_real first-order
    lags, mixed by a random similarity transform; a random E feedthrough."""
    rng = np.random.default_rng(seed)
    blocks = []
    for _ in range(n_osc):
        w, z = rng.uniform(2, 60), rng.uniform(0.05, 0.6)
        blocks.append(np.array([[0.0, 1.0], [-w * w, -2 * z * w]]))
    blocks += [np.array([[-rng.uniform(1, 80)]]) for _ in range(n_real)]
    n = sum(b.shape[0] for b in blocks)
    A0 = np.zeros((n, n))
    i = 0
    for blk in blocks:
        A0[i:i + blk.shape[0], i:i + blk.shape[0]] = blk
        i += blk.shape[0]
    S = np.eye(n) + rng.normal(size=(n, n)) / np.sqrt(4 * n)      # moderately non-normal
    A = S @ A0 @ np.linalg.inv(S)
    B = rng.normal(size=(n, m)) * 10
    C = rng.normal(size=(p, n))
    D = rng.normal(size=(p, m))
    E = rng.normal(size=(p, m)) * 1e-3 if tire else np.zeros((p, m))
    shift = rng.normal(size=(n, m)) * 0.1
    return StateSpace(A, B, C, D, E, shift, tuple(f'y{k}' for k in range(p)))


@pytest.mark.parametrize('sizes', [(3, 2, 3, 11), (1, 0, 1, 1), (0, 3, 2, 4), (6, 1, 2, 13)])
def test_other_model_sizes(sizes):
    """Any number of states, inputs and outputs, real and complex modes."""
    ss = random_model(*sizes, seed=sum(sizes))
    n, m = ss.B.shape
    u = road(3000, seed=8, m=m)
    x0 = np.random.default_rng(9).normal(size=n)
    sim = Simulator(ss, FS, initial_state=lambda u0: x0)
    assert sim.modal
    parts = [sim.step(u[a:a + 77], return_states=True) for a in range(0, 3000, 77)]
    y_ref, x_ref = reference(ss, FS, u, u[0], x0, advance_first=False)
    assert_close_to_rms(np.vstack([p[0] for p in parts]), y_ref)
    assert_close_to_rms(np.vstack([p[1] for p in parts]), x_ref)


def test_forced_physical_fallback(monkeypatch):
    v = vehicles()['tyre damping']
    ss = state_space(v)
    monkeypatch.setattr(simulate_module, 'MAX_EIGENVECTOR_CONDITION', 0.0)
    sim = HalfCarSimulator(v, FS)
    assert not sim.modal
    u = road(3000, seed=10)
    parts = [sim.step(u[a:a + 50], return_states=True) for a in range(0, 3000, 50)]
    y_ref, x_ref = reference(ss, FS, u, u[0], equilibrium(v, u[0]), advance_first=False)
    assert_close_to_rms(np.vstack([p[0] for p in parts]), y_ref)
    assert_close_to_rms(np.vstack([p[1] for p in parts]), x_ref)


def test_defective_model_takes_the_physical_path():
    """A critically damped oscillator has a double pole with one eigenvector: the modal
    recursion is ill-posed, the physical one is exact."""
    w = 20.0
    A = np.array([[0.0, 1.0], [-w * w, -2 * w]])
    C = np.array([[1.0, 0.0], [-w * w, -2 * w], [0.0, 1.0]])       # displacement, accel, velocity
    ss = StateSpace(A, np.array([[0.0], [w * w]]), C, np.array([[0.0], [w * w], [0.0]]),
                    np.array([[0.0], [0.0], [0.5]]), np.zeros((2, 1)), ('x', 'a', 'v'))
    sim = Simulator(ss, FS)
    assert not sim.modal
    u = road(2000, seed=11, m=1)
    y = np.vstack([sim.step(u[a:a + 7]) for a in range(0, 2000, 7)])
    y_ref, _ = reference(ss, FS, u, u[0], np.zeros(2), advance_first=False)
    assert_close_to_rms(y, y_ref)


@pytest.mark.parametrize('chunk', [1, 3, 200])
def test_internal_chunk_sizes(monkeypatch, chunk):
    """The kernel's L1 chunk is an implementation detail: any size gives the reference, and
    changing the class attribute later does not affect a simulator already built."""
    v = vehicles()['tyre damping']
    u = road(1000, seed=12)
    monkeypatch.setattr(Simulator, 'CHUNK', chunk)
    sim = HalfCarSimulator(v, FS)
    monkeypatch.setattr(Simulator, 'CHUNK', 10_000)
    y, x = sim.step(u, return_states=True)
    y_ref, x_ref = reference(state_space(v), FS, u, u[0], equilibrium(v, u[0]),
                             advance_first=False)
    assert_close_to_rms(y, y_ref)
    assert_close_to_rms(x, x_ref)
