"""Optimise front and rear suspension stiffness and damping: half-car and quarter-car routes.

Half car: a full grid over the four design variables in (axle natural frequency, damping
ratio) coordinates, i.e. within exactly the box the frequency and damping-ratio constraints
admit (narrowed by any stiffness bounds), evaluated in one vectorised sweep, then SLSQP from
the best feasible grid points. Quarter car (the paper's comparison): each axle's quarter car
optimised the same way with the same objective form and constraints, the pair then evaluated
on the half car. Every design is reported as evaluated on the half car.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Callable

import numpy as np

from halfcar_model.vehicle import SUSPENSION_NAMES
from ride_common.constants import AXLES

from .design_space import search_box
from .evaluation import (
    Assessment,
    assess_half_car,
    assess_quarter_car,
    axle_properties,
    design_from_axle_properties,
    half_car_metrics,
    quarter_car_metrics,
)
from .problem import Problem
from .search import minimize

Progress = Callable[[float, str], None]
#: The grid sweep is evaluated in this many slices, so a long one reports progress and an
#: estimate of the time left.
SWEEP_SLICES = 10


@dataclasses.dataclass(frozen=True)
class AxleProperties:
    """An axle's natural frequency f = sqrt(k/m)/(2 pi) (Hz) and damping ratio c/(2 sqrt(k m))."""

    natural_frequency_hz: float
    damping_ratio: float


@dataclasses.dataclass(frozen=True)
class DesignMetrics:
    """A design's frequency-domain results.

    Seat a_w (m/s^2, W_k or the basic method), RMS relative dynamic load and RMS deflection (m) per
    axle, and the axles' properties.
    """

    seat_aw: float
    front_rdl_rms: float
    rear_rdl_rms: float
    front_deflection_rms: float
    rear_deflection_rms: float
    axles: dict[str, AxleProperties]

    def as_dict(self) -> dict:
        """Return the metrics as JSON keys."""
        d = {name: getattr(self, name) for name in ('seat_aw', 'front_rdl_rms', 'rear_rdl_rms',
                                                    'front_deflection_rms', 'rear_deflection_rms')}
        d['axles'] = {side: dataclasses.asdict(a) for side, a in self.axles.items()}
        d.update({f'{side}_{what}_3sigma': 3 * d[f'{side}_{what}_rms'] for side in AXLES
                  for what in ('deflection', 'rdl')})
        return d


@dataclasses.dataclass(frozen=True)
class DesignReport:
    """One design evaluated on the half car.

    Its suspension parameters (SI), objective (the reference design scores 1), feasibility, metrics, and
    the constraints it binds or violates.
    """

    parameters: dict[str, float]
    objective: float
    feasible: bool
    metrics: DesignMetrics
    binding: tuple[str, ...]
    violated: tuple[str, ...]

    def as_dict(self) -> dict:
        """Return the design as JSON keys."""
        return {'parameters': dict(self.parameters), 'objective': self.objective, 'feasible': self.feasible,
                'metrics': self.metrics.as_dict(), 'binding': list(self.binding), 'violated': list(self.violated)}


#: The result blocks present only when asked for (or, ``infeasible``, when no design is
#: feasible): left out of :meth:`OptimizationResult.as_dict` when None.
OPTIONAL_BLOCKS = ('infeasible', 'sensitivity', 'speed_sweep', 'nonlinear_check', 'constrained')


@dataclasses.dataclass(frozen=True, kw_only=True)
class OptimizationResult:
    """The result of :func:`optimize`.

    The result of :func:`optimize`; :meth:`as_dict` is the ``ridecomfort optimize --json``
    document (the optimiser node's ``~/result``), keys in the order of the fields.

    Attributes
    ----------
    alpha : float
        Weight of comfort against safety in the objective.
    speed_kmh : float
        Design speed, km/h.
    road : dict
        The design road: ``iso_class`` (a class road), ``Gd_n0`` (m^3), ``w``, ``n0`` (cycles/m).
    constraints : dict
        The frequency-domain constraints (natural frequency band Hz, damping ratio band,
        3 sigma deflection limit m, 3 sigma RDL limit).
    reference, quarter_car, optimum : DesignReport
        The vehicle's own design, the quarter-car route's and the half-car optimum, each
        evaluated on the half car.
    evaluations : int
        Designs evaluated (grid, refinement and quarter cars).
    grid : int
        Grid points per design variable.
    band_hz : tuple of float
        Frequency band of the evaluation, Hz.
    lines : int
        Frequency lines of the evaluation.
    weighting : str
        ``'Wk'`` (ISO 2631-1) or ``'paper basic method'``.
    infeasible : str or None
        Why no design is feasible, when the optimum is not.
    sensitivity : dict or None
        The sensitivity maps (:func:`~.sensitivity.sensitivity_maps`), when asked for.
    speed_sweep : dict or None
        Seat a_w of the three designs against speed (:func:`~.speed_sweep.speed_sweep`).
    elapsed_s : float
        Wall time of the optimisation, s.
    nonlinear_check : dict or None
        The designs re-checked in the nonlinear time domain
        (:func:`~.nonlinear_check.check_designs`).
    constrained : dict or None
        The best design with no lift-off / stop contact
        (:func:`~.nonlinear_check.constrained_optimum`).
    """

    alpha: float
    speed_kmh: float
    road: dict
    constraints: dict
    reference: DesignReport
    quarter_car: DesignReport
    optimum: DesignReport
    evaluations: int
    grid: int
    band_hz: tuple[float, float]
    lines: int
    weighting: str
    infeasible: str | None = None
    sensitivity: dict | None = None
    speed_sweep: dict | None = None
    elapsed_s: float
    nonlinear_check: dict | None = None
    constrained: dict | None = None

    @property
    def designs(self) -> dict[str, DesignReport]:
        """The three designs by name (``reference``, ``quarter_car``, ``optimum``)."""
        return {'reference': self.reference, 'quarter_car': self.quarter_car, 'optimum': self.optimum}

    def as_dict(self) -> dict:
        """Return the ``ridecomfort optimize --json`` document, keys in the order of the fields."""
        out = {}
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if value is None and field.name in OPTIONAL_BLOCKS:
                continue
            if isinstance(value, DesignReport):
                value = value.as_dict()
            elif field.name == 'band_hz':
                value = list(value)
            out[field.name] = value
        return out


def _to_design(problem: Problem, X):
    """Search coordinates (f_f, zeta_f, f_r, zeta_r) -> (k_f, c_f, k_r, c_r)."""
    X = np.asarray(X, dtype=float)
    kf, cf = design_from_axle_properties(X[..., 0], X[..., 1], problem.vehicle.front_sprung_mass)
    kr, cr = design_from_axle_properties(X[..., 2], X[..., 3], problem.vehicle.rear_sprung_mass)
    return kf, cf, kr, cr


def _assess(problem: Problem, reference: dict, kf, cf, kr, cr) -> tuple[dict, Assessment]:
    metrics = half_car_metrics(problem, kf, cf, kr, cr)
    assessment = assess_half_car(problem, metrics, reference, kf, cf, kr, cr)
    return metrics, _with_bounds(problem, assessment, {'front': (kf, cf), 'rear': (kr, cr)})


def _with_bounds(problem: Problem, assessment: Assessment, designs: dict) -> Assessment:
    """Add margins for explicit damping bounds (stiffness bounds already shape the box)."""
    margins = dict(assessment.margins)
    for axle, (lo, hi) in (problem.damping_bounds or {}).items():
        if axle in designs:
            c = np.broadcast_to(designs[axle][1], np.shape(assessment.objective))
            margins[f'{axle}_damping_min'] = c / lo - 1
            margins[f'{axle}_damping_max'] = 1 - c / hi
    return Assessment(assessment.objective, margins)


def _axis_pairs(f_range, z_range, n):
    F, Z = np.meshgrid(np.linspace(f_range[0], f_range[1], n), np.linspace(z_range[0], z_range[1], n), indexing='ij')
    return np.column_stack([F.ravel(), Z.ravel()])


def design_report(problem: Problem, reference: dict, kf, cf, kr, cr) -> DesignReport:
    """One design as the CLI reports it, evaluated on the half car."""
    metrics, assessment = _assess(problem, reference, kf, cf, kr, cr)
    axles = {}
    for side, k, c in (('front', kf, cf), ('rear', kr, cr)):
        f, zeta = axle_properties(k, c, getattr(problem.vehicle, f'{side}_sprung_mass'))
        axles[side] = AxleProperties(float(f), float(zeta))
    m = {name: float(value) for name, value in metrics.items()}
    return DesignReport(
        parameters=dict(zip(SUSPENSION_NAMES, map(float, (kf, kr, cf, cr)))),
        objective=float(assessment.objective),
        feasible=bool(assessment.feasible),
        metrics=DesignMetrics(**m, axles=axles),
        binding=tuple(sorted(name for name, margin in assessment.margins.items() if abs(float(margin)) < 1e-3)),
        violated=tuple(sorted(name for name, margin in assessment.margins.items() if float(margin) < -1e-9)))


def reference_metrics(problem: Problem) -> dict:
    """Return the reference vehicle's metrics (the objective's normalisation)."""
    v = problem.vehicle
    m = half_car_metrics(problem, v.front_suspension_stiffness, v.front_suspension_damping,
                         v.rear_suspension_stiffness, v.rear_suspension_damping)
    return {name: float(value) for name, value in m.items()}


def _sweep(problem: Problem, reference: dict, kf, cf, kr, cr, progress: Progress | None):
    """Return the grid's metrics and assessment, with progress.

    The grid's metrics and assessment, front pairs (rows) against rear pairs (columns),
    evaluated slice by slice of front pairs with progress and an estimate of the time left.
    """
    rows = kf.shape[0]
    step = max(1, -(-rows // SWEEP_SLICES))
    parts, t0 = [], time.perf_counter()
    for lo in range(0, rows, step):
        sl = slice(lo, min(rows, lo + step))
        parts.append(_assess(problem, reference, kf[sl, None], cf[sl, None], kr[None, :], cr[None, :]))
        if progress:
            done = sl.stop / rows
            left = (time.perf_counter() - t0) * (1 - done) / done
            progress(0.05 + 0.35 * done, f'half car: {sl.stop * kr.shape[0]:,} of {rows * kr.shape[0]:,} '
                                         f'designs, about {left:.0f} s left')
    metrics = {name: np.concatenate([m[name] for m, _ in parts]) for name in parts[0][0]}
    margins = {name: np.concatenate([a.margins[name] for _, a in parts]) for name in parts[0][1].margins}
    return metrics, Assessment(np.concatenate([a.objective for _, a in parts]), margins)


def optimize_half_car(problem: Problem, reference: dict, progress: Progress | None = None):
    """Grid sweep plus refinement on the half car; returns (x, grid metrics, assessment, evaluations)."""
    boxes = [search_box(problem, axle) for axle in AXLES]
    front = _axis_pairs(*boxes[0], problem.grid)
    rear = _axis_pairs(*boxes[1], problem.grid)
    kf, cf = design_from_axle_properties(front[:, 0], front[:, 1], problem.vehicle.front_sprung_mass)
    kr, cr = design_from_axle_properties(rear[:, 0], rear[:, 1], problem.vehicle.rear_sprung_mass)
    if progress:
        progress(0.05, f'half car: sweeping {front.shape[0] * rear.shape[0]:,} designs')
    # front pairs against rear pairs: each corner is condensed once per pair, not per design
    metrics, grid_assessment = _sweep(problem, reference, kf, cf, kr, cr, progress)
    points = np.concatenate([np.repeat(front, rear.shape[0], axis=0), np.tile(rear, (front.shape[0], 1))], axis=1)
    flat = Assessment(grid_assessment.objective.ravel(),
                      {k: v.ravel() for k, v in grid_assessment.margins.items()})
    lows = [boxes[0][0][0], boxes[0][1][0], boxes[1][0][0], boxes[1][1][0]]
    highs = [boxes[0][0][1], boxes[0][1][1], boxes[1][0][1], boxes[1][1][1]]
    if progress:
        progress(0.4, 'half car: refining the best feasible designs')

    def evaluate(X):
        return _assess(problem, reference, *_to_design(problem, X))[1]

    best, evaluations = minimize(evaluate, points, flat, lows, highs, problem.refine_starts)
    return best, {k: v.ravel() for k, v in metrics.items()}, flat, points.shape[0] + evaluations


def optimize_quarter_cars(problem: Problem, progress: Progress | None = None):
    """Each axle on its own quarter car; returns ({axle: (k, c)}, evaluations)."""
    designs, evaluations = {}, 0
    v = problem.vehicle
    for i, axle in enumerate(AXLES):
        if progress:
            progress(0.6 + 0.1 * i, f'quarter car: {axle} axle')
        m = getattr(v, f'{axle}_sprung_mass')
        k0, c0 = getattr(v, f'{axle}_suspension_stiffness'), getattr(v, f'{axle}_suspension_damping')
        ref = {key: float(val) for key, val in quarter_car_metrics(problem, axle, k0, c0).items()}
        f_range, z_range = search_box(problem, axle)
        n = max(4 * problem.grid, 24)
        points = _axis_pairs(f_range, z_range, n)

        def evaluate(X, axle=axle, m=m, ref=ref):
            k, c = design_from_axle_properties(X[:, 0], X[:, 1], m)
            a = assess_quarter_car(problem, axle, quarter_car_metrics(problem, axle, k, c), ref, k, c)
            return _with_bounds(problem, a, {axle: (k, c)})

        best, n_eval = minimize(evaluate, points, evaluate(points), [f_range[0], z_range[0]],
                                [f_range[1], z_range[1]], problem.refine_starts)
        designs[axle] = design_from_axle_properties(best.x[0], best.x[1], m)
        evaluations += points.shape[0] + n_eval
    return designs, evaluations


def explain_infeasible(problem: Problem, metrics: dict, assessment: Assessment) -> str:
    """Which constraints bind when no swept design satisfies them all."""
    cons = problem.constraints
    f_lo, f_hi = cons.natural_frequency_hz
    z_lo, z_hi = cons.damping_ratio
    where = (f'at {problem.speed_kmh:g} km/h on {problem.road_label and "class " + problem.road_label or "the road"}')
    box = f'{f_lo:g}-{f_hi:g} Hz and damping ratio {z_lo:g}-{z_hi:g}'
    alone = []
    for side in AXLES:
        best_defl = 3 * float(np.min(metrics[f'{side}_deflection_rms']))
        if best_defl > cons.allowable_travel_m:
            alone.append(f'keeps 3 sigma {side} deflection under {cons.allowable_travel_m:g} m '
                         f'(best {best_defl:.4g} m)')
        best_rdl = 3 * float(np.min(metrics[f'{side}_rdl_rms']))
        if best_rdl > cons.max_rdl_3sigma:
            alone.append(f'keeps 3 sigma {side} relative dynamic load under {cons.max_rdl_3sigma:g} '
                         f'(best {best_rdl:.4g})')
    if alone:
        return f'no design with {box} ' + '; none '.join(alone) + f' {where}'
    i = int(np.argmin(assessment.violation))
    violated = [name for name, m in assessment.margins.items() if m[i] < 0]
    return (f'no design with {box} satisfies every constraint at once {where}; the least-violating '
            f'design violates: {", ".join(violated)}')


def optimize(problem: Problem, progress: Progress | None = None, sensitivity: bool = False,
             speed_sweep: bool = False) -> OptimizationResult:
    """Run the optimisation.

    Run the optimisation: the reference, quarter-car and half-car designs of ``problem``,
    with the sensitivity maps and the speed sweep when asked for.
    """
    start = time.perf_counter()
    reference = reference_metrics(problem)
    best, grid_metrics, grid_assessment, evaluations = optimize_half_car(problem, reference, progress)
    quarter, q_evals = optimize_quarter_cars(problem, progress)
    v = problem.vehicle
    kf, cf, kr, cr = (float(x) for x in _to_design(problem, best.x))
    designs = {
        'reference': design_report(problem, reference, v.front_suspension_stiffness, v.front_suspension_damping,
                                   v.rear_suspension_stiffness, v.rear_suspension_damping),
        'quarter_car': design_report(problem, reference, quarter['front'][0], quarter['front'][1],
                                     quarter['rear'][0], quarter['rear'][1]),
        'optimum': design_report(problem, reference, kf, cf, kr, cr),
    }
    infeasible = (None if designs['optimum'].feasible
                  else explain_infeasible(problem, grid_metrics, grid_assessment))
    maps = sweep = None
    if sensitivity:
        from .sensitivity import sensitivity_maps
        if progress:
            progress(0.8, 'sensitivity maps')
        maps = sensitivity_maps(problem, kf, cf, kr, cr)
    if speed_sweep:
        from .speed_sweep import speed_sweep as sweep_speeds
        if progress:
            progress(0.9, 'speed sweep')
        sweep = sweep_speeds(problem, {name: d.parameters for name, d in designs.items()})
    if progress:
        progress(1.0, 'done')
    return OptimizationResult(
        alpha=problem.alpha, speed_kmh=problem.speed_kmh, road=problem.describe_road(),
        constraints=problem.constraints.describe(), reference=designs['reference'],
        quarter_car=designs['quarter_car'], optimum=designs['optimum'], evaluations=int(evaluations + q_evals),
        grid=problem.grid, band_hz=(problem.band_hz[0], problem.band_hz[1]), lines=problem.lines,
        weighting='Wk' if problem.weighting == 'exact' else 'paper basic method',
        infeasible=infeasible, sensitivity=maps, speed_sweep=sweep,
        elapsed_s=time.perf_counter() - start)


def chosen_design(result: OptimizationResult) -> dict:
    """Return the design to build.

    The design to build: the constrained optimum (``--constrain``) if one was found, else
    the half-car optimum; as the JSON has it (``parameters``, ``objective``, ...).
    """
    constrained = (result.constrained or {}).get('design')
    return constrained or result.optimum.as_dict()

