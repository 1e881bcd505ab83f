"""The vehicle file of an optimisation.

The design it chose (the constrained optimum if there is one), with the vehicle's nonlinear elements
scaled to it, and a header that says how it was made.
"""

from __future__ import annotations

from halfcar_model.vehicle import vehicle_yaml

from .nonlinear_check import design_elements
from .optimize import OptimizationResult, chosen_design
from .problem import Problem


def write_optimized_vehicle(path, problem: Problem, result: OptimizationResult, elements=None,
                            based_on: str = '', made_by: str = 'ridecomfort optimize',
                            constrained_by: str | None = None) -> str:
    """Write the chosen design of an optimisation as a vehicle file.

    Write the :func:`chosen_design` of ``result`` (the optimisation of ``problem``) as a
    vehicle file at ``path``: the problem's vehicle with the design's suspension, its nonlinear
    ``elements`` scaled to the design (:func:`~.nonlinear_check.design_elements`), and a header
    that says how it was made (``made_by``; ``based_on`` names the base vehicle file;
    ``constrained_by`` how the header names the constraints, default their names).
    """
    chosen = chosen_design(result)
    vehicle = problem.vehicle
    if elements is not None:
        elements = design_elements(vehicle, elements, chosen['parameters'])
    constrained = result.constrained or {}
    if constrained.get('design') is not None:
        by = constrained_by or ','.join(constrained['constraints'])
        which = f'constrained ({by}) objective'
    else:
        which = 'objective'
    header = (f'Optimised by {made_by}: alpha {problem.alpha}, {problem.speed_kmh:g} km/h, road '
              f'{problem.road_label or problem.road.gd_n0}, {which} {chosen["objective"]:.4f} '
              f'(reference 1).\nBased on {based_on}; SI units, axle values.')
    with open(path, 'w', encoding='utf-8') as out:
        out.write(vehicle_yaml(vehicle.replace(**chosen['parameters']), header, elements))
    return str(path)
