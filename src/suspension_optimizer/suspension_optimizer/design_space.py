"""The design space the optimiser searches.

Per axle a box in (natural frequency, damping ratio), the constraint bands narrowed by the problem's
stiffness bounds.

Its own module because the optimiser and the sensitivity maps (which the optimiser calls) both
span their grids over it.
"""

from __future__ import annotations

from .evaluation import axle_properties
from .problem import Problem


def search_box(problem: Problem, axle: str) -> tuple[tuple[float, float], tuple[float, float]]:
    """(natural frequency range, damping ratio range) searched for one axle.

    The constraint bands, narrowed by the axle's stiffness bounds if given (f is monotonic in k).
    """
    f_lo, f_hi = problem.constraints.natural_frequency_hz
    if problem.stiffness_bounds and axle in problem.stiffness_bounds:
        m = getattr(problem.vehicle, f'{axle}_sprung_mass')
        k_lo, k_hi = problem.stiffness_bounds[axle]
        f_lo = max(f_lo, float(axle_properties(k_lo, 1.0, m)[0]))
        f_hi = min(f_hi, float(axle_properties(k_hi, 1.0, m)[0]))
        if not f_lo < f_hi:
            f_band = problem.constraints.natural_frequency_hz
            raise ValueError(f'{axle} stiffness bounds [{k_lo:g}, {k_hi:g}] N/m leave no natural frequency in '
                             f'{f_band[0]:g}-{f_band[1]:g} Hz')
    return (f_lo, f_hi), problem.constraints.damping_ratio
