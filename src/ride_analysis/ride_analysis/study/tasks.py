"""A study's tasks and the plan that makes them from a SPEC.

The tasks are plain functions of plain arguments that run on the workers (the optimisations and the
cells of each design, in the frequency or the time domain), each keyed by a hash of its inputs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from typing import Any

from ride_common.constants import AXLES

from .spec import StudyRoad, StudySpec, _plain, design_settings

#: Bumped when a saved task's content changes meaning: old parts are then recomputed.
PART_FORMAT = 1


def optimize_task(vehicle, settings: dict) -> dict:
    """Return the ``ridecomfort optimize`` designs of ``vehicle`` under ``settings``.

    They are the reference, quarter-car and half-car optimum reports at that operating point, and
    why none is feasible if so.
    """
    from suspension_optimizer.optimize import optimize
    from suspension_optimizer.problem import problem_from_settings
    result = optimize(problem_from_settings(vehicle, settings))
    out = {name: design.as_dict() for name, design in result.designs.items()}
    return {**out, 'infeasible': result.infeasible, 'evaluations': result.evaluations}


def _design_parameters(vehicle, point: dict | None, reoptimized: dict | None, designs) -> dict:
    from halfcar_model.vehicle import SUSPENSION_NAMES
    out = {}
    for name in designs:
        if name == 'reference':
            out[name] = {key: float(getattr(vehicle, key)) for key in SUSPENSION_NAMES}
        elif name == 'reoptimize':
            assert reoptimized is not None, 'the plan gives a re-optimisation to every reoptimize design'
            out[name] = dict(reoptimized['optimum']['parameters'])
        else:
            assert point is not None, 'the plan gives the design point to every optimised design'
            out[name] = dict(point[name]['parameters'])
    return out


def _design_row(name: str, params: dict, vehicle, violated, objective, feasible) -> dict:
    from suspension_optimizer.evaluation import axle_properties
    row = {'design': name, 'objective': float(objective), 'feasible': bool(feasible),
           'violated': ','.join(violated), **{k: float(v) for k, v in params.items()}}
    for side in AXLES:
        f, zeta = axle_properties(params[f'{side}_suspension_stiffness'],
                                  params[f'{side}_suspension_damping'],
                                  getattr(vehicle, f'{side}_sprung_mass'))
        row[f'{side}_natural_frequency_hz'], row[f'{side}_damping_ratio'] = float(f), float(zeta)
    return row


def _violated(margins: dict, i: int | None = None) -> list[str]:
    # the optimiser's feasibility test (Assessment.feasible): a margin below -1e-9 is violated
    return sorted(name for name, m in margins.items() if float(m if i is None else m[i]) < -1e-9)


def frequency_cells(vehicle, settings: dict, speeds, designs, point, reoptimized) -> list[dict]:
    """Return the cells of one vehicle on one road in the frequency domain.

    ``settings`` are the optimiser settings with the road: every design at every speed, all designs
    of a speed in one batched evaluation (the optimiser's own, so each value is what ``ridecomfort
    optimize`` reports).
    """
    import numpy as np

    from comfort_eval.safety import gaussian_lift_off_fraction
    from suspension_optimizer.optimize import _assess, reference_metrics
    from suspension_optimizer.problem import problem_from_settings
    params = _design_parameters(vehicle, point, reoptimized, designs)
    names = list(params)
    k_f, k_r, c_f, c_r = (np.array([params[n][key] for n in names]) for key in
                          ('front_suspension_stiffness', 'rear_suspension_stiffness',
                           'front_suspension_damping', 'rear_suspension_damping'))
    rows = []
    for speed in speeds:
        problem = problem_from_settings(vehicle, {**settings, 'speed_kmh': speed})
        reference = reference_metrics(problem)
        metrics, assessment = _assess(problem, reference, k_f, c_f, k_r, c_r)
        feasible = assessment.feasible
        for i, name in enumerate(names):
            m = {key: float(value[i]) for key, value in metrics.items()}
            row = {'speed_kmh': float(speed), 'seed': None, 'seat_aw': m['seat_aw'],
                   'seat_mtvv': None, 'seat_vdv': None}
            for side in AXLES:
                row[f'{side}_rdl_rms'] = m[f'{side}_rdl_rms']
                row[f'{side}_rdl_3sigma'] = 3 * m[f'{side}_rdl_rms']
                row[f'{side}_lift_off_fraction'] = float(
                    gaussian_lift_off_fraction(m[f'{side}_rdl_rms']))
                row[f'{side}_deflection_rms'] = m[f'{side}_deflection_rms']
                row[f'{side}_deflection_3sigma'] = 3 * m[f'{side}_deflection_rms']
            row.update(_design_row(name, params[name], vehicle, _violated(assessment.margins, i),
                                   assessment.objective[i], feasible[i]))
            rows.append(row)
    return rows


def time_cells(vehicle, settings: dict, road_text: str, speed: float, designs, seeds,
               timecfg: dict, point, reoptimized) -> list[dict]:
    """Return the cells of one vehicle on one road at one speed in the time domain.

    A ride per design and seed (a file road is driven whole, once), ``ridecomfort simulate`` for
    each, the objective against the reference design's ride over the same road.
    """
    from road_profile.roads import parse_road
    from suspension_optimizer.evaluation import assess_half_car
    from suspension_optimizer.optimize import _with_bounds
    from suspension_optimizer.problem import problem_from_settings

    from ..summaries import simulate_ride
    road = parse_road(road_text)
    params = _design_parameters(vehicle, point, reoptimized, designs)
    reference_params = _design_parameters(vehicle, None, None, ['reference'])['reference']
    problem = problem_from_settings(vehicle, {**settings, 'speed_kmh': speed})
    rows = []
    for seed in (seeds if road.kind == 'iso' else [None]):
        def ride(p):
            result = simulate_ride(vehicle.replace(**p), road, speed, timecfg['fs_hz'],
                                   timecfg['duration_s'], 0 if seed is None else seed,
                                   timecfg['synthesis'], timecfg['envelope_m'])
            metrics = {'seat_aw': result.seat.aw}
            for side in AXLES:
                metrics[f'{side}_rdl_rms'] = result.rdl[side].rms
                metrics[f'{side}_deflection_rms'] = result.deflection[side].rms
            return result, metrics
        reference = ride(reference_params)[1]
        for name, p in params.items():
            result, m = ride(p)
            kf, cf = p['front_suspension_stiffness'], p['front_suspension_damping']
            kr, cr = p['rear_suspension_stiffness'], p['rear_suspension_damping']
            a = _with_bounds(problem, assess_half_car(problem, m, reference, kf, cf, kr, cr),
                             {'front': (kf, cf), 'rear': (kr, cr)})
            row = {'speed_kmh': float(speed), 'seed': seed, 'seat_aw': float(result.seat.aw),
                   'seat_mtvv': float(result.seat.mtvv), 'seat_vdv': float(result.seat.vdv)}
            for side in AXLES:
                rdl, defl = result.rdl[side], result.deflection[side]
                row[f'{side}_rdl_rms'] = float(rdl.rms)
                row[f'{side}_rdl_3sigma'] = 3 * float(rdl.rms)
                row[f'{side}_lift_off_fraction'] = float(rdl.lift_off_fraction)
                row[f'{side}_deflection_rms'] = float(defl.rms)
                row[f'{side}_deflection_3sigma'] = float(defl.three_sigma)
            row.update(_design_row(name, p, vehicle, _violated(a.margins), a.objective,
                                   a.feasible))
            rows.append(row)
    return rows


@dataclasses.dataclass
class Task:
    """One task of the plan.

    ``fn(*args)`` where an argument that is a :class:`Task` stands for its result. ``uses``: the
    (vehicle, road) indices of the SPEC whose cells it computes (road None: the design point); more
    than one when vehicles or roads of the SPEC coincide.
    """

    key: str
    kind: str                           # 'optimize' or 'cells'
    fn: Any
    args: tuple
    uses: list = dataclasses.field(default_factory=list)
    speeds: tuple = ()

    @property
    def deps(self) -> list['Task']:
        """Return the tasks whose results this task's arguments stand for."""
        return [a for a in self.args if isinstance(a, Task)]


def _key(kind: str, payload) -> str:
    text = json.dumps({'format': PART_FORMAT, 'kind': kind, 'payload': payload}, sort_keys=True,
                      default=lambda o: o.as_dict() if hasattr(o, 'as_dict') else repr(o))
    return f'{kind}-{hashlib.sha256(text.encode()).hexdigest()[:24]}'


def plan_tasks(spec: StudySpec) -> list[Task]:
    """Every task of the study, each after the tasks it depends on (keys are unique)."""
    tasks: dict[str, Task] = {}

    def add(key: str, kind: str, fn, args: tuple, use: tuple, speeds: tuple = ()) -> Task:
        task = tasks.setdefault(key, Task(key, kind, fn, args, speeds=speeds))
        if use not in task.uses:
            task.uses.append(use)
        return task

    def optimization(i: int, road: StudyRoad, road_index) -> Task:
        v = spec.vehicles[i].vehicle
        settings = design_settings(spec, road)
        key = _key('optimize', {'vehicle': v.as_dict(), 'settings': _plain(settings)})
        return add(key, 'optimize', optimize_task, (v, settings), (i, road_index))

    for i, sv in enumerate(spec.vehicles):
        v = sv.vehicle
        point = None
        if {'quarter_car', 'optimum'} & set(spec.designs):
            point = optimization(i, spec.design_road, None)
        for j, road in enumerate(spec.roads):
            reopt = optimization(i, road, j) if 'reoptimize' in spec.designs else None
            settings = design_settings(spec, road)
            common = {'vehicle': v.as_dict(), 'settings': _plain(settings),
                      'designs': list(spec.designs), 'point': point.key if point else None,
                      'reoptimized': reopt.key if reopt else None}
            if spec.method == 'frequency':
                speeds = spec.speeds_kmh
                key = _key('cells', {**common, 'method': 'frequency', 'speeds': list(speeds)})
                args: tuple = (v, settings, speeds, spec.designs, point, reopt)
                add(key, 'cells', frequency_cells, args, (i, j), speeds)
                continue
            for speed in spec.speeds_kmh:
                key = _key('cells', {**common, 'method': 'time', 'road': road.source.text,
                                     'speed': speed, 'seeds': list(spec.seeds), 'time': spec.time})
                args = (v, settings, road.source.text, speed, spec.designs, spec.seeds, spec.time,
                        point, reopt)
                add(key, 'cells', time_cells, args, (i, j), (speed,))
    return list(tasks.values())
