"""State-space form of the half-car, ``xdot = A x + B u``, ``y = C x + D u + E udot``.

State ``x = [q, qdot - M^-1 C_u u]`` (10 states), inputs ``u = [q_1, q_2]`` road elevation (m)
under the front and rear wheel. The shift of the velocity state by ``M^-1 C_u u`` removes the
road velocity from the state equation when the tyres have damping (it is zero otherwise), so
a piecewise-linear road is integrated exactly; ``E`` carries the tyre-damping force into the
tyre-load outputs (zero without tyre damping).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

from .matrices import OUTPUT_NAMES, damping_matrices, mass_matrix, output_matrices, stiffness_matrices

if TYPE_CHECKING:            # annotations only: vehicle.py imports the model
    from .vehicle import Vehicle


@dataclasses.dataclass(frozen=True)
class StateSpace:
    """Continuous-time matrices; ``output_names`` labels the rows of C, D, E."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    input_shift: np.ndarray             # physical state [q, qdot] = x + input_shift @ u
    output_names: tuple[str, ...] = OUTPUT_NAMES

    def frequency_response(self, freq_hz) -> np.ndarray:
        """``C (jwI - A)^-1 B + D + jw E`` per frequency, shape (nf, n_outputs, 2)."""
        s = 2j * np.pi * np.asarray(freq_hz, dtype=float)[:, None, None]
        n = self.A.shape[0]
        X = np.linalg.solve(s * np.eye(n) - self.A, np.broadcast_to(self.B, (s.shape[0],) + self.B.shape))
        return self.C @ X + self.D + s * self.E


def state_space(v: Vehicle) -> StateSpace:
    """Return the half-car's state-space model for a (scalar-parameter) vehicle."""
    M = mass_matrix(v)
    K, Ku = stiffness_matrices(v)
    C, Cu = damping_matrices(v)
    Minv = np.linalg.inv(M)
    n = M.shape[0]
    Z, eye = np.zeros((n, n)), np.eye(n)
    G = Minv @ Cu                       # velocity-state shift per unit road
    A = np.block([[Z, eye], [-Minv @ K, -Minv @ C]])
    B = np.vstack([G, Minv @ (Ku - C @ G)])
    # qdot = x2 + G u ;  qddot = Minv (-K x1 - C x2 + (Ku - C G) u + Cu udot)
    Cq, Cv, Ca, Du, Dv = output_matrices(v)
    Cx = np.hstack([Cq - Ca @ Minv @ K, Cv - Ca @ Minv @ C])
    Dx = Du + Cv @ G + Ca @ Minv @ (Ku - C @ G)
    Ex = Dv + Ca @ Minv @ Cu
    return StateSpace(A, B, Cx, Dx, Ex, np.vstack([np.zeros_like(G), G]))
