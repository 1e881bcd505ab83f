"""Modal analysis: the five modes of the half-car from the eigenvalues of A.

A mode with eigenvalues ``lambda, conj(lambda)`` has the second-order factor
``s^2 + 2 zeta w_n s + w_n^2``: undamped natural frequency ``w_n = |lambda|`` and damping
ratio ``zeta = -Re(lambda) / |lambda|``. An overdamped mode has two real eigenvalues
``l1, l2``: ``w_n = sqrt(l1 l2)``, ``zeta = -(l1 + l2) / (2 w_n)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ride_common.constants import AXLES

from .matrices import DOF_NAMES, mass_matrix
from .state_space import state_space

if TYPE_CHECKING:            # annotations only: vehicle.py imports the model
    from .vehicle import Vehicle


def modes(v: Vehicle) -> list[dict]:
    """Return the modes of the vehicle, sorted by natural frequency.

    The modes sorted by natural frequency, each ``{frequency_hz, damping_ratio,
    damped_frequency_hz, dominant_dof, energy_share}``; ``energy_share`` is each coordinate's
    share of the mode's kinetic energy (names in :data:`~halfcar_model.matrices.DOF_NAMES`).
    """
    A = state_space(v).A
    lam, vec = np.linalg.eig(A)
    masses = np.diag(mass_matrix(v))
    n = masses.size
    found, real = [], []
    for i in range(lam.size):
        if lam[i].imag > 0:
            found.append((abs(lam[i]), -lam[i].real / abs(lam[i]), lam[i].imag, vec[:n, i]))
        elif lam[i].imag == 0:
            real.append((lam[i].real, vec[:n, i]))
    # overdamped modes: pair the real eigenvalues in order of magnitude
    real.sort(key=lambda item: -item[0])
    for (l1, v1), (l2, _) in zip(real[0::2], real[1::2]):
        wn = np.sqrt(l1 * l2)
        found.append((wn, -(l1 + l2) / (2 * wn), 0.0, v1))
    result = []
    for wn, zeta, wd, shape in sorted(found, key=lambda item: item[0]):
        energy = masses * np.abs(shape) ** 2
        energy = energy / energy.sum()
        result.append({
            'frequency_hz': float(wn / (2 * np.pi)),
            'damping_ratio': float(zeta),
            'damped_frequency_hz': float(wd / (2 * np.pi)),
            'dominant_dof': DOF_NAMES[int(np.argmax(energy))],
            'energy_share': {name: float(e) for name, e in zip(DOF_NAMES, energy)},
        })
    return result


def axles(v: Vehicle) -> dict:
    """Axle natural frequency, damping ratio and static sprung mass, front and rear."""
    return {side: {key: float(val) for key, val in v.axle(side).items()} for side in AXLES}
