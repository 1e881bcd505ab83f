"""The optimiser's fused (compiled) metrics against an independent evaluation written here: per
candidate, per frequency a direct solve of the Lagrange system (K - w^2 M + j w C) q =
(K_u + j w C_u) u, the road PSD from the ISO 8608 formula, the W_k weighting from its Annex A
transfer function and the trapezoidal rule in ln f."""

import sys

import numpy as np
import pytest

from comfort_eval.weighting import basic_weighting, frequency_response
from halfcar_model import matrices
from halfcar_model.frequency import frequency_grid
from halfcar_model.vehicle import load_vehicle
from ride_common.constants import GRAVITY
from suspension_optimizer.evaluation import half_car_metrics, quarter_car_metrics
from suspension_optimizer.problem import problem_from_settings

RTOL = 1e-9
AW_BAND = (0.5, 80.0)
METRICS = ('seat_aw', 'front_rdl_rms', 'rear_rdl_rms', 'front_deflection_rms',
           'rear_deflection_rms')


def road_psd(problem, f):
    """ISO 8608 temporal PSD G_q(f) = G_d(n0) (n / n0)^-w / v at n = f / v, m^2/Hz."""
    road, v = problem.road, problem.speed
    return road.gd_n0 * (f / v / road.n0) ** -road.w / v


def ln_trapezoid(f, g):
    """int g df = int g f d(ln f), trapezoidal rule on the lines given."""
    y, x = g * f, np.log(f)
    return np.sum((y[..., 1:] + y[..., :-1]) / 2 * np.diff(x), axis=-1)


def weighted_aw(problem, f, G):
    """a_w from an acceleration PSD: |W|^2 G integrated over the lines inside 0.5-80 Hz."""
    inside = (f >= AW_BAND[0] * (1 - 1e-9)) & (f <= AW_BAND[1] * (1 + 1e-9))
    if problem.weighting == 'exact':
        w2 = np.abs(frequency_response('Wk', f)) ** 2
    else:
        w2 = basic_weighting(f) ** 2
    return np.sqrt(ln_trapezoid(f[inside], (w2 * G)[..., inside]))


def direct_metrics(problem, kf, cf, kr, cr):
    """The five metrics of each design (1-D arrays) by a direct 5x5 solve at every line."""
    f = frequency_grid(problem.band_hz, problem.lines)
    w = 2 * np.pi * f
    delay = np.exp(-1j * w * problem.vehicle.wheelbase / problem.speed)
    u = np.stack([np.ones_like(w), delay], axis=-1)
    Gq = road_psd(problem, f)
    rows = {name: i for i, name in enumerate(matrices.OUTPUT_NAMES)}
    out = {name: [] for name in METRICS}
    for k1, c1, k2, c2 in zip(kf, cf, kr, cr):
        v = problem.vehicle.replace(front_suspension_stiffness=float(k1),
                                    front_suspension_damping=float(c1),
                                    rear_suspension_stiffness=float(k2),
                                    rear_suspension_damping=float(c2))
        M = matrices.mass_matrix(v)
        K, Ku = matrices.stiffness_matrices(v)
        C, Cu = matrices.damping_matrices(v)
        Cq, Cv, Ca, Du, Dv = matrices.output_matrices(v)
        jw = 1j * w[:, None, None]
        w2 = (w ** 2)[:, None, None]
        A = K - w2 * M + jw * C                                # one 5x5 system per line
        rhs = np.einsum('fij,fj->fi', Ku + jw * Cu, u)
        q = np.linalg.solve(A, rhs[..., None])[..., 0]
        H = (np.einsum('fij,fj->fi', Cq + jw * Cv - w2 * Ca, q)
             + np.einsum('fij,fj->fi', Du + jw * Dv, u))
        P = np.abs(H) ** 2 * Gq[:, None]
        out['seat_aw'].append(weighted_aw(problem, f, P[:, rows['seat_accel']]))
        for name in ('front_rdl', 'rear_rdl', 'front_deflection', 'rear_deflection'):
            out[f'{name}_rms'].append(np.sqrt(ln_trapezoid(f, P[:, rows[name]])))
    return {name: np.array(values) for name, values in out.items()}


VEHICLES = {
    'no tyre damping': load_vehicle(),
    'tyre damping': load_vehicle().replace(front_tire_damping=180.0, rear_tire_damping=90.0),
}


@pytest.fixture(params=[(name, method) for name in VEHICLES for method in ('exact', 'paper')],
                ids=lambda p: f'{p[0]}-{p[1]}')
def problem(request):
    name, weighting = request.param
    return problem_from_settings(VEHICLES[name], {'weighting': weighting, 'speed_kmh': 45.0})


def random_pairs(rng, n):
    return rng.uniform(18e3, 45e3, n), rng.uniform(500, 3000, n)


def assert_metrics_close(ours, ref, shape):
    assert set(ours) == set(ref)
    for name, value in ours.items():
        assert np.shape(value) == shape, name
        np.testing.assert_allclose(np.ravel(value), ref[name], rtol=RTOL, atol=0, err_msg=name)


def test_grid_designs_match_direct_solve(problem):
    rng = np.random.default_rng(1)
    kf, cf = random_pairs(rng, 4)
    kr, cr = random_pairs(rng, 3)
    axes = kf[:, None], cf[:, None], kr[None, :], cr[None, :]
    ours = half_car_metrics(problem, *axes)
    grid = [x.ravel() for x in np.broadcast_arrays(*axes)]
    assert_metrics_close(ours, direct_metrics(problem, *grid), (4, 3))


def test_four_dimensional_grid_matches_direct_solve(problem):
    """The finer-grid check's layout: every design variable on its own axis."""
    values = ([24e3, 31e3], [900.0, 1900.0], [27e3, 36e3], [1200.0, 2400.0])
    axes = [np.reshape(x, [-1 if i == j else 1 for j in range(4)]) for i, x in enumerate(values)]
    ours = half_car_metrics(problem, *axes)
    flat = [x.ravel() for x in np.broadcast_arrays(*axes)]
    assert_metrics_close(ours, direct_metrics(problem, *flat), (2, 2, 2, 2))


def test_scattered_designs_match_direct_solve(problem):
    rng = np.random.default_rng(2)
    kf, cf = random_pairs(rng, 9)
    kr, cr = random_pairs(rng, 9)
    ours = half_car_metrics(problem, kf, cf, kr, cr)
    assert_metrics_close(ours, direct_metrics(problem, kf, cf, kr, cr), (9,))


def test_one_design_alone_or_in_a_batch_gives_the_same_numbers(problem):
    """The compiled loop treats each design on its own, so a design's metrics do not depend
    on the batch it is evaluated in (SLSQP's finite differences see no batch noise)."""
    rng = np.random.default_rng(3)
    kf, cf = random_pairs(rng, 6)
    kr, cr = random_pairs(rng, 6)
    batch = half_car_metrics(problem, kf, cf, kr, cr)
    alone = half_car_metrics(problem, kf[4], cf[4], kr[4], cr[4])
    for name, value in alone.items():
        assert np.shape(value) == ()
        assert float(value) == batch[name][4], name


def test_vehicle_with_array_parameters_takes_the_broadcast_route():
    """Array-valued vehicle parameters (outside the fused path) give the same numbers."""
    base = VEHICLES['tyre damping']
    problem = problem_from_settings(base.replace(body_mass=np.array([base.body_mass])), {})
    kf, cf, kr, cr = 30e3, 1500.0, 33e3, 1700.0
    ours = half_car_metrics(problem, kf, cf, kr, cr)
    ref = direct_metrics(problem_from_settings(base, {}), [kf], [cf], [kr], [cr])
    for name, value in ours.items():
        np.testing.assert_allclose(np.ravel(value), ref[name], rtol=RTOL, atol=0, err_msg=name)


def test_without_the_compiled_path_the_broadcast_route_gives_the_same_numbers(monkeypatch):
    """Where numba cannot load (or cache), a warning and the numpy route, same numbers."""
    import suspension_optimizer
    from suspension_optimizer import evaluation
    problem = problem_from_settings(VEHICLES['tyre damping'], {})
    kf, cf, kr, cr = np.array([26e3, 39e3]), 1400.0, 31e3, np.array([[1100.0], [2100.0]])
    ref = {name: np.ravel(value)
           for name, value in evaluation.half_car_metrics(problem, kf, cf, kr, cr).items()}
    q_ref = quarter_car_metrics(problem, 'rear', kr, cr)
    monkeypatch.delattr(suspension_optimizer, '_fused_metrics', raising=False)
    monkeypatch.setitem(sys.modules, 'suspension_optimizer._fused_metrics', None)
    evaluation._fused_path.cache_clear()
    try:
        with pytest.warns(RuntimeWarning, match='numpy broadcasting'):
            ours = evaluation.half_car_metrics(problem, kf, cf, kr, cr)
        assert_metrics_close(ours, ref, (2, 2))
        q_ours = quarter_car_metrics(problem, 'rear', kr, cr)
        for name, value in q_ours.items():
            np.testing.assert_allclose(value, q_ref[name], rtol=1e-13, atol=0, err_msg=name)
    finally:
        evaluation._fused_path.cache_clear()


def direct_quarter_metrics(problem, axle, k, c):
    """Quarter car by a direct 2x2 solve per line: [m s^2 + c s + k, -(c s + k); -(c s + k),
    m_u s^2 + (c + c_t) s + k + k_t] [z; z_u] = [0; (k_t + c_t s) q]."""
    v = problem.vehicle
    m = v.front_sprung_mass if axle == 'front' else v.rear_sprung_mass
    mu, kt, ct = (getattr(v, f'{axle}_{name}')
                  for name in ('unsprung_mass', 'tire_stiffness', 'tire_damping'))
    f = frequency_grid(problem.band_hz, problem.lines)
    s = 2j * np.pi * f
    Gq = road_psd(problem, f)
    G = GRAVITY * (m + mu)
    out = {'seat_aw': [], 'rdl_rms': [], 'deflection_rms': []}
    for kk, cc in zip(k, c):
        A = np.empty((f.size, 2, 2), dtype=complex)
        A[:, 0, 0] = m * s ** 2 + cc * s + kk
        A[:, 0, 1] = A[:, 1, 0] = -(cc * s + kk)
        A[:, 1, 1] = mu * s ** 2 + (cc + ct) * s + kk + kt
        rhs = np.stack([np.zeros_like(s), kt + ct * s], axis=-1)
        z, zu = np.moveaxis(np.linalg.solve(A, rhs[..., None])[..., 0], -1, 0)
        load = (kt + ct * s) * (1.0 - zu)
        out['seat_aw'].append(weighted_aw(problem, f, np.abs(s ** 2 * z) ** 2 * Gq))
        out['deflection_rms'].append(np.sqrt(ln_trapezoid(f, np.abs(z - zu) ** 2 * Gq)))
        out['rdl_rms'].append(np.sqrt(ln_trapezoid(f, np.abs(load / G) ** 2 * Gq)))
    return {name: np.array(values) for name, values in out.items()}


@pytest.mark.parametrize('axle', ['front', 'rear'])
def test_quarter_car_matches_direct_solve(problem, axle):
    rng = np.random.default_rng(4)
    k, c = random_pairs(rng, 5)
    ours = quarter_car_metrics(problem, axle, k[:, None], c[None, :])
    K, C = (x.ravel() for x in np.broadcast_arrays(k[:, None], c[None, :]))
    ref = direct_quarter_metrics(problem, axle, K, C)
    assert set(ours) == set(ref)
    for name, value in ours.items():
        assert np.shape(value) == (5, 5)
        np.testing.assert_allclose(np.ravel(value), ref[name], rtol=RTOL, atol=0, err_msg=name)
