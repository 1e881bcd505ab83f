"""Re-checking designs in the nonlinear time domain: wheel lift-off and stop contact on a road.

The optimiser judges ride safety with the linear model in the frequency domain (3 sigma RDL
<= 1: "the wheel will not leave the ground"), which cannot show what happens when a wheel
does leave the ground or the suspension meets its stops. This module drives designs over a
road at a speed with the nonlinear model (:mod:`halfcar_model.nonlinear` with the vehicle's
elements: tyres that cannot pull, bump and rebound stops, damper and spring curves; the road
and wheel inputs of :func:`halfcar_model.ride.drive`) and counts the events
(:mod:`comfort_eval.events`): :func:`check_designs` reports which designs lift off or touch a
stop; :func:`constrained_optimum` finds the best design that does neither (the constraints
``lift-off`` and ``stops``).

A design changes the linear stiffness k and damping c of each axle; its nonlinear elements are
the vehicle's with the curves that carry k or c scaled with them (:func:`design_elements`):
the damper table's forces and the bound/rebound coefficients by c / c_vehicle, the spring
table's forces by k / k_vehicle (the curve keeps its shape, its mean slope follows the
design). Tyres and stops are the vehicle's: they are not design variables.

Constrained search: a time-domain ride costs about 10^3 frequency-domain evaluations, and
"no event" is a yes/no outcome with no gradient, so the constraints are not put into the
sweep. Instead the designs that satisfy the frequency-domain constraints are taken in order
of increasing objective -- the refined optimum first, then the feasible points of the grid
sweep -- and the first that neither lifts off nor touches a stop is the constrained optimum:
exactly the best such design among the grid (and the refined optimum), found after as many
rides as designs are better than it, at most ``limit``. A ride in that search ends at the
first second with an event (a design that lifts off usually does so early on a rough road), so
a rejected design costs a fraction of a full ride.

No ROS dependency; light to import (the CLI reads its constants at start-up): the optimiser's
modules (scipy.optimize) are imported when a search runs.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from comfort_eval.events import RideEventStatistics, axle_safety
from halfcar_model.elements import NonlinearElements, nonlinear_model_elements
from halfcar_model.ride import DEFAULT_ISO_DURATION_S, front_road_input
from halfcar_model.vehicle import Vehicle
from ride_common.argument_error import ArgumentNote
from ride_common.constants import AXLES
from ride_common.units import from_kmh
from road_profile.roads import DEFAULT_SEED, RoadSource, profile_road
from road_profile.wheel_inputs import wheel_input_pair

from .problem import Problem

#: The constraints :func:`constrained_optimum` knows: no lift-off, no stop contact.
CONSTRAINTS = ('lift-off', 'stops')
#: Checking models: the nonlinear time domain.
CHECKS = ('nonlinear',)
#: Time-domain sample rate of the checks, Hz (the nonlinear model's sub-steps refine the
#: element kinks within a sample; see halfcar_model.nonlinear).
CHECK_RATE = 500.0
#: Best feasible grid designs checked beside the reported three, by default.
CHECK_DESIGNS = 5
#: Most rides one constrained search makes, by default.
CHECK_LIMIT = 200
#: The per-axle numbers a check reports (keys of comfort_eval.events.axle_safety).
AXLE_KEYS = ('lift_off_fraction', 'lift_off_events', 'longest_lift_off_s', 'min_tire_load_N',
             'bump_stop_fraction', 'rebound_stop_fraction', 'stop_events', 'max_stop_force_N',
             'rdl_rms', 'rdl_min')

Progress = Callable[[float, str], None]


@dataclasses.dataclass(frozen=True)
class CheckRide:
    """The time-domain ride a design is checked on.

    The road (``iso:CLASS``, synthesised from ``seed``, or a profile file) at ``speed_kmh``,
    ``duration_s`` (None: 60 s on iso, the whole profile of a file) at ``fs``.
    """

    road: RoadSource
    speed_kmh: float
    duration_s: float | None = None
    fs: float = CHECK_RATE
    seed: int = DEFAULT_SEED

    def __post_init__(self):
        if not (math.isfinite(self.speed_kmh) and self.speed_kmh > 0):
            raise ValueError(f'the check speed must be > 0 km/h, got {self.speed_kmh!r}')
        if not (math.isfinite(self.fs) and self.fs > 0):
            raise ValueError(f'the check sample rate must be > 0 Hz, got {self.fs!r}')

    def describe(self) -> dict:
        """Return the ride as the ``ride`` JSON block."""
        duration = self.duration_s
        if duration is None and self.road.kind == 'iso':
            duration = DEFAULT_ISO_DURATION_S
        return {'road': self.road.text, 'speed_kmh': self.speed_kmh, 'duration_s': duration,
                'fs_hz': self.fs, 'seed': self.seed if self.road.kind == 'iso' else None}


def design_elements(vehicle: Vehicle, elements: NonlinearElements,
                    parameters: dict[str, float]) -> NonlinearElements:
    """Return the vehicle's elements for a design (suspension ``parameters`` as the optimiser reports them).

    Damper curves scaled by the design's c / the vehicle's, spring tables by k / the vehicle's; tyres
    and stops unchanged (see the module docstring).
    """
    axles = {}
    for axle in AXLES:
        e = elements.axle(axle)
        c_name, k_name = f'{axle}_suspension_damping', f'{axle}_suspension_stiffness'
        c_ratio = parameters[c_name] / getattr(vehicle, c_name)
        k_ratio = parameters[k_name] / getattr(vehicle, k_name)
        axles[axle] = dataclasses.replace(
            e, damper_force=tuple(c_ratio * f for f in e.damper_force),
            damper_bound=c_ratio * e.damper_bound, damper_rebound=c_ratio * e.damper_rebound,
            spring_force=tuple(k_ratio * f for f in e.spring_force))
    return NonlinearElements(**axles)


class DesignChecker:
    """Drive designs of one vehicle over one ride with the nonlinear model.

    Drives designs of one vehicle over one :class:`CheckRide` with the nonlinear model
    (``elements``; none present: tyres that cannot pull) and reports their events. The road
    and the wheel inputs are made once (:func:`halfcar_model.ride.front_road_input`, the
    road of :func:`halfcar_model.ride.drive`), every design rides the same samples.
    """

    #: Block length of a ride that may stop at its first event, s.
    BLOCK_S = 1.0

    def __init__(self, vehicle: Vehicle, elements: NonlinearElements | None, ride: CheckRide):
        self.vehicle, self.ride = vehicle, ride
        self.given = elements is not None and not elements.is_linear
        self.elements = nonlinear_model_elements(elements)
        road = ride.road if ride.road.kind == 'iso' else profile_road(ride.road.what)
        speed = from_kmh(ride.speed_kmh)
        self.road, q_front = front_road_input(vehicle, road, speed, ride.fs, ride.duration_s,
                                              seed=ride.seed)
        self.inputs = np.column_stack(wheel_input_pair(q_front, ride.fs, vehicle.wheelbase, speed))
        self.rides = 0

    def describe(self) -> dict:
        """Return the checker's ride, model and elements as the JSON keys of the check."""
        return {**self.ride.describe(), 'samples': int(self.inputs.shape[0]), 'model': 'nonlinear',
                'elements': {axle: list(self.elements.axle(axle).present) for axle in AXLES},
                'elements_from': 'the vehicle file' if self.given else
                'tyres that cannot pull (the vehicle file gives no nonlinear element)'}

    def check(self, parameters: dict[str, float], stop_at=()) -> dict:
        """Drive one design and return its events.

        One design's events: per axle the :data:`AXLE_KEYS`, and ``lift_off`` / ``stop_contact``
        (any event on either axle). ``stop_at`` (names of :data:`CONSTRAINTS`): end the ride at
        the end of the first block (:attr:`BLOCK_S`) with such an event; ``ridden_s`` says how
        far it went (the numbers are of that part).
        """
        from halfcar_model.nonlinear import NonlinearHalfCarSimulator  # numba: on use
        fs = self.ride.fs
        design = self.vehicle.replace(**parameters)
        elements = design_elements(self.vehicle, self.elements, parameters)
        sim = NonlinearHalfCarSimulator(design, elements, fs)
        stats = RideEventStatistics(fs)
        n = self.inputs.shape[0]
        block = max(1, int(round(self.BLOCK_S * fs))) if stop_at else n
        done, ok = 0, True
        while done < n and ok:
            y, ev = sim.step(self.inputs[done:done + block], return_events=True)
            signals = {name: y[:, i] for i, name in enumerate(sim.output_names)}
            signals.update({name: ev[:, i] for i, name in enumerate(sim.event_names)})
            stats.update(signals)
            done += y.shape[0]
            ok = passes(self._verdict(stats.result()), stop_at)
        self.rides += 1
        result = stats.result()
        axles = {axle: {key: axle_safety(result[axle])[key] for key in AXLE_KEYS}
                 for axle in AXLES}
        return {**self._verdict(result), 'ridden_s': done / fs, **axles}

    @staticmethod
    def _verdict(result: dict) -> dict:
        return {'lift_off': any(result[a]['lift_off_events'] > 0 for a in AXLES),
                'stop_contact': any(result[a]['stop_events'] > 0 for a in AXLES)}


def passes(check: dict, constraints) -> bool:
    """Whether a check satisfies ``constraints`` (names of :data:`CONSTRAINTS`)."""
    return not ((('lift-off' in constraints) and check['lift_off'])
                or (('stops' in constraints) and check['stop_contact']))


def ranked_grid_designs(problem: Problem, progress: Progress | None = None):
    """Return the grid sweep's designs that satisfy the frequency-domain constraints, best objective first.

    (parameters dicts, objectives). The sweep is the optimiser's (``optimize._sweep`` over the same
    grid), made again here because the optimiser keeps only its best points.
    """
    from .design_space import search_box
    from .evaluation import design_from_axle_properties
    from .optimize import _axis_pairs, _sweep, reference_metrics
    reference = reference_metrics(problem)
    pairs = []
    for axle in AXLES:
        m = getattr(problem.vehicle, f'{axle}_sprung_mass')
        p = _axis_pairs(*search_box(problem, axle), problem.grid)
        pairs.append(design_from_axle_properties(p[:, 0], p[:, 1], m))
    (kf, cf), (kr, cr) = pairs
    _, assessment = _sweep(problem, reference, kf, cf, kr, cr, progress)
    objective = assessment.objective.ravel()
    feasible = np.flatnonzero(assessment.feasible.ravel())
    order = feasible[np.argsort(objective[feasible], kind='stable')]
    i, j = np.divmod(order, kr.size)
    designs = [{'front_suspension_stiffness': float(kf[a]),
                'rear_suspension_stiffness': float(kr[b]),
                'front_suspension_damping': float(cf[a]), 'rear_suspension_damping': float(cr[b])}
               for a, b in zip(i, j)]
    return designs, objective[order]


def check_designs(problem: Problem, result, checker: DesignChecker,
                  n_best: int = CHECK_DESIGNS, constraints=(), progress: Progress | None = None,
                  grid=None) -> dict:
    """Check the optimiser's designs and the best grid designs with the nonlinear model.

    Check the optimiser's three designs (``result``: the
    :class:`~.optimize.OptimizationResult`) and the ``n_best`` best feasible grid designs (``grid``: the
    :func:`ranked_grid_designs`, made if not given): the ``nonlinear_check`` block of
    ``ridecomfort optimize --check nonlinear``. ``passes``: no event of ``constraints``
    (default both).
    """
    designs = {}
    for name, report in result.designs.items():
        designs[name] = {'parameters': dict(report.parameters), 'objective': report.objective,
                         'feasible': report.feasible}
    if n_best > 0:
        params_list, objectives = grid or ranked_grid_designs(problem)
        for rank, (params, objective) in enumerate(zip(params_list[:n_best], objectives), 1):
            designs[f'grid_{rank}'] = {'parameters': params, 'objective': float(objective),
                                       'feasible': True}
    for i, (name, d) in enumerate(designs.items()):
        if progress:
            progress(i / len(designs), f'nonlinear check: {name}')
        d.update(checker.check(d['parameters']))
        d['passes'] = passes(d, constraints or CONSTRAINTS)
    return {**checker.describe(), 'designs': designs,
            'lifting_off': [n for n, d in designs.items() if d['lift_off']],
            'hitting_stops': [n for n, d in designs.items() if d['stop_contact']],
            'constraints': list(constraints or CONSTRAINTS)}


def constrained_optimum(problem: Problem, result, checker: DesignChecker, constraints,
                        limit: int = CHECK_LIMIT, progress: Progress | None = None,
                        grid=None) -> dict:
    """Return the best design that passes the nonlinear constraints on the ride.

    The best design that satisfies the frequency-domain constraints and ``constraints``
    (:data:`CONSTRAINTS`) on the checker's ride: the refined optimum if it passes, else the
    first passing design of the feasible grid in order of objective (``grid``: the
    :func:`ranked_grid_designs`, made if not given; see the module docstring). The
    ``constrained`` block of ``ridecomfort optimize --constrain``: ``design`` (a DesignReport
    dict, or None with ``infeasible`` saying why), its ``check``, its ``rank`` among the
    candidates (the refined optimum first when it is feasible, then the grid's) and the number
    of designs ``checked``.
    """
    from .optimize import design_report, reference_metrics
    constraints = tuple(constraints)
    unknown = set(constraints) - set(CONSTRAINTS)
    if unknown or not constraints:
        raise ValueError(f'constraints must be some of {", ".join(CONSTRAINTS)}, '
                         f'got {list(constraints)}')
    if int(limit) < 1:
        raise ValueError(f'the check limit must be >= 1 design, got {limit!r}')
    optimum = result.optimum
    candidates = [dict(optimum.parameters)] if optimum.feasible else []
    candidates += (grid or ranked_grid_designs(problem))[0]
    reference = reference_metrics(problem)
    out = {'constraints': list(constraints), 'limit': int(limit), 'candidates': len(candidates)}
    for rank, params in enumerate(candidates[:int(limit)], 1):
        if progress and rank % 10 == 0:
            progress(min(rank / limit, 1.0), f'constrained search: design {rank}')
        check = checker.check(params, stop_at=constraints)
        if passes(check, constraints):
            report = design_report(problem, reference, params['front_suspension_stiffness'],
                                   params['front_suspension_damping'],
                                   params['rear_suspension_stiffness'],
                                   params['rear_suspension_damping'])
            return {**out, 'checked': rank, 'rank': rank, 'design': report.as_dict(),
                    'check': check}
    checked = min(len(candidates), int(limit))
    what = ' or '.join({'lift-off': 'lifts off', 'stops': 'touches a stop'}[c]
                       for c in constraints)
    why = (f'every one of the {checked} best designs that satisfy the frequency-domain '
           f'constraints {what} on {checker.ride.road.text} at {checker.ride.speed_kmh:g} km/h')
    if not candidates:
        why = 'no design satisfies the frequency-domain constraints'
    elif checked < len(candidates):
        why = ArgumentNote(f'{why} (the search stopped at ', 'check_limit', f' {checked} of {len(candidates)} '
                           'candidates)')
    return {**out, 'checked': checked, 'rank': None, 'design': None, 'check': None,
            'infeasible': why}


def check_and_constrain(problem: Problem, result, elements: NonlinearElements | None, ride: CheckRide,
                        n_best: int = CHECK_DESIGNS, constraints=(), limit: int = CHECK_LIMIT,
                        progress: Progress | None = None):
    """Return an optimisation result with its designs checked by the nonlinear model.

    ``result`` (the :class:`~.optimize.OptimizationResult` of ``problem``) with its designs
    checked on ``ride`` with the vehicle's nonlinear ``elements`` (:func:`check_designs`, the
    ``nonlinear_check`` block) and, with ``constraints``, the :func:`constrained_optimum` (the
    ``constrained`` block); the grid is ranked once for both.
    """
    checker = DesignChecker(problem.vehicle, elements, ride)
    constraints = tuple(constraints or ())
    grid = ranked_grid_designs(problem) if n_best or constraints else None
    check = check_designs(problem, result, checker, n_best, constraints, progress, grid)
    constrained = (constrained_optimum(problem, result, checker, constraints, limit, progress, grid)
                   if constraints else None)
    check['rides'] = checker.rides
    return dataclasses.replace(result, nonlinear_check=check, constrained=constrained)
