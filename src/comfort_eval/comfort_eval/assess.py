"""Assessing a ride: the seat per ISO 2631-1 and the ride safety of both axles, in one call.

What ``ridecomfort simulate``, the report, the speed sweep and the studies need from a ride,
from the model's output signals (names as :data:`halfcar_model.matrices.OUTPUTS`, but this
package does not depend on the model): ``seat_accel`` (m/s^2), and per axle ``<axle>_rdl``
(relative dynamic load) and ``<axle>_deflection`` (m, from static equilibrium).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

from ride_common.constants import AXLES

from .evaluator import evaluate
from .metrics import SeatEvaluation
from .safety import ALLOWABLE_TRAVEL, DeflectionSummary, RdlSummary, deflection_statistics, rdl_statistics


@dataclasses.dataclass(frozen=True)
class RideAssessment:
    """The seat's ISO 2631-1 evaluation (W_k) and the RDL and deflection statistics per axle."""

    seat: SeatEvaluation
    rdl: dict[str, RdlSummary]
    deflection: dict[str, DeflectionSummary]

    def as_dict(self) -> dict:
        """Return the seat, RDL and deflection results as JSON keys."""
        return {'seat': self.seat.as_dict(), 'rdl': {a: r.as_dict() for a, r in self.rdl.items()},
                'deflection': {a: d.as_dict() for a, d in self.deflection.items()}}


def assess_ride(outputs: Mapping, fs: float, allowable_travel: float = ALLOWABLE_TRAVEL,
                weighting: str = 'Wk') -> RideAssessment:
    """Assess a ride sampled at ``fs`` (Hz) from its output signals (see the module docstring)."""
    return RideAssessment(
        seat=evaluate(outputs['seat_accel'], fs, weighting),
        rdl=rdl_statistics({axle: outputs[f'{axle}_rdl'] for axle in AXLES}),
        deflection=deflection_statistics({axle: outputs[f'{axle}_deflection'] for axle in AXLES},
                                         allowable_travel))
