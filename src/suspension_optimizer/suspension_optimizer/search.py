"""Deterministic constrained search over a box: a full grid, then local refinement.

The design is searched in coordinates in which the frequency and damping-ratio constraints
are plain bounds (axle natural frequency and damping ratio, mapped to k and c by the
caller), so the grid covers exactly the admissible box and the refinement (SLSQP) only carries
the response constraints (deflection, dynamic load) as inequalities. Gradients are forward
differences evaluated as one vectorised batch.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from .evaluation import Assessment

#: Forward-difference step in normalised coordinates.
FD_STEP = 1e-6


@dataclasses.dataclass
class Candidate:
    """One point of the search: its coordinates, objective, feasibility and constraint violation."""

    x: np.ndarray            # search coordinates
    objective: float
    feasible: bool
    violation: float


def best_index(assessment: Assessment) -> int:
    """Return the index of the feasible design with the lowest objective, else of the least-violating one."""
    F = np.asarray(assessment.objective).ravel()
    feasible = np.asarray(assessment.feasible).ravel()
    if feasible.any():
        return int(np.flatnonzero(feasible)[np.argmin(F[feasible])])
    return int(np.argmin(np.asarray(assessment.violation).ravel()))


def best_starts(assessment: Assessment, points: np.ndarray, count: int) -> np.ndarray:
    """Up to ``count`` feasible grid points with the lowest objective (rows of ``points``)."""
    F = np.asarray(assessment.objective).ravel()
    feasible = np.asarray(assessment.feasible).ravel()
    order = np.flatnonzero(feasible)[np.argsort(F[feasible], kind='stable')]
    return points[order[:count]]


class _Memo:
    """SLSQP's objective and constraints at one point, computed once.

    Objective, margins and their forward-difference Jacobians at one point, computed once
    per point for both SLSQP's objective and constraint callbacks.
    """

    def __init__(self, evaluate: Callable[[np.ndarray], Assessment], lows, highs):
        self.evaluate, self.lows, self.span = evaluate, np.asarray(lows), np.asarray(highs) - np.asarray(lows)
        self._key: bytes | None = None
        self._value: tuple | None = None
        self.evaluations = 0

    def at(self, u):
        key = np.asarray(u, dtype=float).tobytes()
        if key != self._key:
            u = np.asarray(u, dtype=float)
            U = np.vstack([u, u + FD_STEP * np.eye(u.size)])
            a = self.evaluate(self.lows + U * self.span)
            self.evaluations += U.shape[0]
            F = np.asarray(a.objective, dtype=float).ravel()
            M = np.column_stack([np.asarray(m, dtype=float).ravel() for m in a.margins.values()])
            self._key = key
            self._value = (F[0], M[0], (F[1:] - F[0]) / FD_STEP, ((M[1:] - M[0]) / FD_STEP).T)
        return self._value


def refine(evaluate: Callable[[np.ndarray], Assessment], x0, lows, highs,
           max_iterations: int = 100) -> tuple[np.ndarray, int]:
    """Local SLSQP refinement from ``x0`` within [lows, highs]; returns (x, evaluations)."""
    lows, highs = np.asarray(lows, dtype=float), np.asarray(highs, dtype=float)
    memo = _Memo(evaluate, lows, highs)
    u0 = np.clip((np.asarray(x0, dtype=float) - lows) / (highs - lows), 0.0, 1.0)
    import scipy.optimize  # here: the optimiser node starts without its import time
    result = scipy.optimize.minimize(   # type: ignore[call-overload]  # the stubs take scalar constraints only
        lambda u: memo.at(u)[0], u0, jac=lambda u: memo.at(u)[2], method='SLSQP',
        bounds=[(0.0, 1.0)] * u0.size,
        constraints=[{'type': 'ineq', 'fun': lambda u: memo.at(u)[1], 'jac': lambda u: memo.at(u)[3]}],
        options={'maxiter': max_iterations, 'ftol': 1e-10})
    u = np.clip(result.x, 0.0, 1.0)
    return lows + u * (highs - lows), memo.evaluations


def minimize(evaluate: Callable[[np.ndarray], Assessment], grid_points: np.ndarray,
             grid_assessment: Assessment, lows, highs, starts: int) -> tuple[Candidate, int]:
    """Refine the best feasible grid points; keep the best feasible result.

    Refine the best feasible grid points and keep the best feasible result (the grid's best
    if no refinement improves on it).
    """
    best = best_index(grid_assessment)
    F = np.asarray(grid_assessment.objective).ravel()
    candidates = [Candidate(grid_points[best], float(F[best]), bool(np.asarray(grid_assessment.feasible).ravel()[best]),
                            float(np.asarray(grid_assessment.violation).ravel()[best]))]
    evaluations = 0
    # with no feasible grid point, try to reach feasibility from the least-violating one
    x_starts = best_starts(grid_assessment, grid_points, starts)
    for x0 in x_starts if len(x_starts) else grid_points[best][None, :]:
        x, n = refine(evaluate, x0, lows, highs)
        evaluations += n
        a = evaluate(x[None, :])
        candidates.append(Candidate(x, float(np.ravel(a.objective)[0]), bool(np.ravel(a.feasible)[0]),
                                    float(np.ravel(a.violation)[0])))
    feasible = [c for c in candidates if c.feasible]
    pool = feasible or candidates
    key = (lambda c: c.objective) if feasible else (lambda c: c.violation)
    return min(pool, key=key), evaluations
