"""The nonlinear time-domain check of designs and the lift-off / stop-contact constraints.

References: a damper table and spring table equal to linear elements, scaled to a design, give
that design's linear model (the linear simulator); the constrained search is checked by
driving every better candidate independently (``halfcar_model.ride.drive`` over the whole
ride, events counted here from the contact and stop signals) and showing that each lifts off
or touches a stop while the one found does neither.
"""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from halfcar_model.elements import AxleElements, NonlinearElements
from halfcar_model.ride import drive
from halfcar_model.vehicle import load_vehicle, load_vehicle_model
from road_profile.roads import parse_road
from suspension_optimizer import nonlinear_check as nc
from suspension_optimizer.design_file import write_optimized_vehicle
from suspension_optimizer.optimize import chosen_design, design_report, optimize, reference_metrics
from suspension_optimizer.problem import problem_from_settings

ROOT = Path(__file__).resolve().parents[3]
NONLINEAR_FILE = ROOT / 'config' / 'emorv_nonlinear.yaml'


def test_design_elements_scale_the_curves_with_the_design():
    v = load_vehicle()
    speeds, travel = (-0.5, -0.1, 0.0, 0.2, 0.6), (-0.03, 0.0, 0.02)
    axles = []
    for a in ('front', 'rear'):
        c, k = getattr(v, f'{a}_suspension_damping'), getattr(v, f'{a}_suspension_stiffness')
        axles.append(AxleElements(tire_lift_off=True, damper_velocity=speeds,
                                  damper_force=[c * s for s in speeds], spring_deflection=travel,
                                  spring_force=[k * d for d in travel]))
    elements = NonlinearElements(*axles)
    design = {'front_suspension_stiffness': 33000.0, 'rear_suspension_stiffness': 47000.0,
              'front_suspension_damping': 2300.0, 'rear_suspension_damping': 1500.0}
    scaled = nc.design_elements(v, elements, design)
    assert scaled.front.tire_lift_off and scaled.front.damper_velocity == speeds
    unchanged = nc.design_elements(v, elements, {k: getattr(v, k) for k in design})
    assert unchanged == elements
    # the scaled tables are the design's linear elements: on a road where the tyre stays on the
    # ground the nonlinear ride is the design's linear ride
    dv = v.replace(**design)
    speed, fs = 30 / 3.6, 500.0
    d = drive(dv, 'C', speed, fs, 10.0, elements=scaled, linear=True)
    assert (d.ride.events['front_tire_contact'] == 1).all()
    for name, y in d.ride.outputs.items():
        ref = d.linear_ride.outputs[name]
        assert np.max(np.abs(y - ref)) <= 1e-9 * np.max(np.abs(ref)), name


def full_ride_events(vehicle, elements, design, road, speed_kmh, duration, fs=nc.CHECK_RATE):
    """(lifts off, touches a stop) of a whole ride, counted from the signals themselves."""
    d = drive(vehicle.replace(**design), road, speed_kmh / 3.6, fs, duration, seed=0,
              elements=nc.design_elements(vehicle, elements, design))
    ev = d.ride.events
    return (bool(any((ev[f'{a}_tire_contact'] == 0).any() for a in ('front', 'rear'))),
            bool(any((ev[f'{a}_stop_force'] != 0).any() for a in ('front', 'rear'))))


def test_the_constrained_optimum_is_the_first_candidate_without_events(tmp_path):
    model = load_vehicle_model(NONLINEAR_FILE)
    road, speed, duration = 'D', 12.0, 20.0
    problem = problem_from_settings(model.vehicle,
                                    {'road_class': road, 'speed_kmh': speed, 'grid': 6})
    result = optimize(problem)
    assert result.optimum.feasible
    ride = nc.CheckRide(parse_road(f'iso:{road}'), speed, duration)
    checker = nc.DesignChecker(model.vehicle, model.elements, ride)
    grid = nc.ranked_grid_designs(problem)
    found = nc.constrained_optimum(problem, result, checker, ('lift-off', 'stops'), limit=100,
                                   grid=grid)
    rank = found['rank']
    print(f'class {road}, {speed:g} km/h: the constrained optimum is candidate {rank} of '
          f'{found["candidates"]}, objective {found["design"]["objective"]:.4f} '
          f'(unconstrained {result.optimum.objective:.4f})')
    assert rank is not None and rank > 1 and found['checked'] == rank == checker.rides
    assert found['design']['feasible'] and found['check']['ridden_s'] == pytest.approx(duration)
    # the candidates in order: the refined optimum, then the feasible grid, objective rising
    params, objectives = grid
    assert np.all(np.diff(objectives) >= 0) and found['candidates'] == 1 + len(params)
    candidates = [result.optimum.parameters] + params
    reference = reference_metrics(problem)
    for design in candidates[:rank]:
        k = [design[n] for n in ('front_suspension_stiffness', 'front_suspension_damping',
                                 'rear_suspension_stiffness', 'rear_suspension_damping')]
        assert design_report(problem, reference, *k).feasible
    # every better candidate lifts off or touches a stop over the whole ride; the one found neither
    for design in candidates[:rank - 1]:
        assert any(full_ride_events(model.vehicle, model.elements, design, road, speed, duration))
    assert candidates[rank - 1] == found['design']['parameters']
    assert full_ride_events(model.vehicle, model.elements, candidates[rank - 1], road, speed,
                            duration) == (False, False)
    # without the early end (one block, not 1 s blocks) the check of the found design gives the
    # same numbers (the RMS sums to rounding)
    whole = checker.check(found['design']['parameters'])
    for axle in ('front', 'rear'):
        assert whole[axle] == pytest.approx(found['check'][axle], rel=1e-12)
    assert whole['ridden_s'] == found['check']['ridden_s']
    # the vehicle file gets the constrained design (the candidate found by the full rides
    # above), not the unconstrained optimum; its damper curves scaled to the design
    constrained = dataclasses.replace(result, constrained=found)
    assert chosen_design(constrained) == found['design'] and chosen_design(result) == result.optimum.as_dict()
    path = write_optimized_vehicle(tmp_path / 'constrained.yaml', problem, constrained, model.elements,
                                   'the test vehicle')
    written = load_vehicle_model(path)
    for name, value in candidates[rank - 1].items():
        assert getattr(written.vehicle, name) == pytest.approx(value, rel=1e-12)
    assert candidates[rank - 1] != result.optimum.parameters
    c_ratio = candidates[rank - 1]['front_suspension_damping'] / model.vehicle.front_suspension_damping
    assert written.elements.front.damper_force[0] == pytest.approx(c_ratio * model.elements.front.damper_force[0],
                                                                   rel=1e-12)
    assert 'constrained (lift-off,stops) objective' in Path(path).read_text()


def test_check_ride_validation():
    with pytest.raises(ValueError, match='speed'):
        nc.CheckRide(parse_road('iso:C'), 0.0)
    v = load_vehicle()
    checker = nc.DesignChecker(v, None, nc.CheckRide(parse_road('iso:C'), 30.0, 2.0))
    assert checker.describe()['elements'] == {'front': ['tire_lift_off'],
                                              'rear': ['tire_lift_off']}
    problem = problem_from_settings(v, {'grid': 3})
    with pytest.raises(ValueError, match='constraints'):
        nc.constrained_optimum(problem, optimize(problem), checker, ('wheelie',))
