"""The suspension optimiser: its optimum checked by a finer grid and by an independent
re-evaluation through the model, the quarter-car route, and the problem's validation."""

import numpy as np
import pytest

from comfort_eval.metrics import aw_from_psd
from halfcar_model import frequency
from halfcar_model.modal import axles
from halfcar_model.state_space import state_space
from halfcar_model.vehicle import load_vehicle
from ride_common.jsonable import to_jsonable
from suspension_optimizer.evaluation import half_car_metrics
from suspension_optimizer.optimize import optimize, reference_metrics
from suspension_optimizer.problem import problem_from_settings


@pytest.fixture(scope='module')
def problem():
    return problem_from_settings(load_vehicle(), {'grid': 8})


@pytest.fixture(scope='module')
def result(problem):
    return optimize(problem)


def independent_metrics(vehicle, problem, lines=2048):
    """Seat a_w, RMS RDL and deflection through the state-space transfer matrix on a finer
    grid: a different route through the model than the optimiser's condensed solve."""
    f = frequency.frequency_grid(problem.band_hz, lines)
    G = state_space(vehicle).frequency_response(f)
    u = np.stack([np.ones_like(f), np.exp(-2j * np.pi * f * vehicle.wheelbase / problem.speed)], axis=-1)
    H = np.einsum('foi,fi->fo', G, u)
    Gq = problem.road.temporal(f, problem.speed)
    names = state_space(vehicle).output_names
    psd = {name: np.abs(H[:, j]) ** 2 * Gq for j, name in enumerate(names)}
    rms = {name: float(np.sqrt(np.trapezoid(psd[name], f))) for name in names}
    return {'seat_aw': float(aw_from_psd(f, psd['seat_accel'])), **rms}


def test_reference_objective_is_one(result):
    assert result.reference.objective == pytest.approx(1.0, abs=1e-12)


def test_optimum_satisfies_every_constraint_when_reevaluated_independently(problem, result):
    best = result.optimum
    assert best.feasible
    v = problem.vehicle.replace(**best.parameters)
    m = independent_metrics(v, problem)
    cons = problem.constraints
    for side in ('front', 'rear'):
        assert 3 * m[f'{side}_deflection'] <= cons.allowable_travel_m * (1 + 1e-3)
        assert 3 * m[f'{side}_rdl'] <= cons.max_rdl_3sigma * (1 + 1e-3)
        ax = axles(v)[side]
        assert cons.natural_frequency_hz[0] - 1e-6 <= ax['natural_frequency_hz'] <= cons.natural_frequency_hz[1] + 1e-6
        assert cons.damping_ratio[0] - 1e-6 <= ax['damping_ratio'] <= cons.damping_ratio[1] + 1e-6
    # the reported metrics are the model's (to the integration grid's accuracy)
    assert best.metrics.seat_aw == pytest.approx(m['seat_aw'], rel=3e-3)
    assert best.metrics.front_rdl_rms == pytest.approx(m['front_rdl'], rel=3e-3)
    ref = reference_metrics(problem)
    F = (problem.alpha * m['seat_aw'] / ref['seat_aw']
         + (1 - problem.alpha) / 2 * (m['front_rdl'] / ref['front_rdl_rms'] + m['rear_rdl'] / ref['rear_rdl_rms']))
    assert best.objective == pytest.approx(F, rel=3e-3)


def test_no_point_of_a_finer_grid_around_the_optimum_beats_it(problem, result):
    best = result.optimum.parameters
    ref = reference_metrics(problem)
    k = {name: best[name] * np.linspace(0.9, 1.1, 9) for name in best}
    m = half_car_metrics(problem, k['front_suspension_stiffness'][:, None, None, None],
                         k['front_suspension_damping'][None, :, None, None],
                         k['rear_suspension_stiffness'][None, None, :, None],
                         k['rear_suspension_damping'][None, None, None, :])
    a = problem.alpha
    F = (a * m['seat_aw'] / ref['seat_aw']
         + (1 - a) / 2 * (m['front_rdl_rms'] / ref['front_rdl_rms'] + m['rear_rdl_rms'] / ref['rear_rdl_rms']))
    cons = problem.constraints
    ok = np.ones(F.shape, dtype=bool)
    kk = np.meshgrid(*(k[n] for n in ('front_suspension_stiffness', 'front_suspension_damping',
                                      'rear_suspension_stiffness', 'rear_suspension_damping')), indexing='ij')
    for side, kx, cx in (('front', kk[0], kk[1]), ('rear', kk[2], kk[3])):
        mass = getattr(problem.vehicle, f'{side}_sprung_mass')
        f = np.sqrt(kx / mass) / (2 * np.pi)
        zeta = cx / (2 * np.sqrt(kx * mass))
        ok &= (f >= cons.natural_frequency_hz[0]) & (f <= cons.natural_frequency_hz[1])
        ok &= (zeta >= cons.damping_ratio[0]) & (zeta <= cons.damping_ratio[1])
        ok &= 3 * m[f'{side}_deflection_rms'] <= cons.allowable_travel_m
        ok &= 3 * m[f'{side}_rdl_rms'] <= cons.max_rdl_3sigma
    assert ok.sum() > 10
    assert F[ok].min() >= result.optimum.objective * (1 - 1e-3)


def test_half_car_optimum_beats_the_quarter_car_route(result):
    assert result.quarter_car.feasible
    assert result.optimum.objective <= result.quarter_car.objective + 1e-12
    assert result.optimum.objective < 1.0
    assert result.optimum.metrics.seat_aw < result.reference.metrics.seat_aw


def test_result_layout(result):
    result = to_jsonable(result)                # the optimize --json document
    assert set(result) >= {'alpha', 'speed_kmh', 'road', 'constraints', 'reference', 'quarter_car', 'optimum',
                           'evaluations', 'elapsed_s'}
    for name in ('reference', 'quarter_car', 'optimum'):
        d = result[name]
        assert set(d['parameters']) == {'front_suspension_stiffness', 'rear_suspension_stiffness',
                                        'front_suspension_damping', 'rear_suspension_damping'}
        assert set(d['metrics']) >= {'seat_aw', 'front_rdl_rms', 'rear_rdl_rms', 'front_deflection_rms',
                                     'rear_deflection_rms', 'axles'}
        assert set(d['metrics']['axles']['front']) == {'natural_frequency_hz', 'damping_ratio'}
        assert isinstance(d['objective'], float) and isinstance(d['feasible'], bool)


def test_deterministic(problem, result):
    again = optimize(problem)
    assert again.optimum.parameters == result.optimum.parameters


def test_infeasible_problem_says_which_constraint_binds():
    problem = problem_from_settings(load_vehicle(), {'grid': 6, 'road_class': 'E', 'speed_kmh': 60.0,
                                                     'allowable_travel_m': 0.02})
    result = optimize(problem)
    assert not result.optimum.feasible
    assert 'no design with 1.5-2 Hz' in result.infeasible
    assert 'deflection under 0.02 m' in result.infeasible
    assert '60 km/h on class E' in result.infeasible


def test_sensitivity_maps_mark_the_optimum(problem, result):
    from suspension_optimizer.sensitivity import sensitivity_maps
    p = result.optimum.parameters
    maps = sensitivity_maps(problem, p['front_suspension_stiffness'], p['front_suspension_damping'],
                            p['rear_suspension_stiffness'], p['rear_suspension_damping'], points=9)
    aw = np.array(maps['stiffness']['seat_aw'])
    assert aw.shape == (9, 9)
    # softer springs ride better: a_w grows with stiffness along both axes at the optimum's damping
    assert aw[-1, -1] > aw[0, 0]
    assert maps['optimum']['front_suspension_stiffness'] == p['front_suspension_stiffness']


def test_road_settings_of_a_class_and_of_a_profile_file():
    from road_profile.analysis import analyze_road_file
    from road_profile.measured import default_measured_road
    from suspension_optimizer.problem import road_settings
    assert road_settings('iso', 'D') == {'road_class': 'D'}
    fit = analyze_road_file(default_measured_road())[1]
    shipped = road_settings('file', None)
    assert shipped == road_settings('file', str(default_measured_road()))
    assert shipped == {'road_gd_n0': fit['Gd_n0'], 'road_w': fit['w']}
    assert road_settings('file', None, road_w=2.5) == {'road_gd_n0': fit['Gd_n0'], 'road_w': 2.5}
    problem = problem_from_settings(load_vehicle(), shipped)
    assert problem.road.gd_n0 == fit['Gd_n0'] and problem.road_label == ''
