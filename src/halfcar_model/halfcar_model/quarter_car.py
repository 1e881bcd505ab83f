"""2-DOF quarter car of one axle: the axle's static sprung mass on its suspension and tyre.

The route the paper compares the half-car against: each axle designed on its own quarter car.
Same condensation as the half-car (:func:`halfcar_model.frequency.corner`), so both share one
formula for a suspension corner.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from ride_common.constants import AXLES, GRAVITY
from road_profile.iso8608 import RoadSpectrum

from .frequency import DEFAULT_BAND, DEFAULT_LINES, corner, frequency_grid, integrate_psd, power
from .vehicle import Vehicle

QUARTER_OUTPUTS = {
    'body_accel': 'm/s^2',     # sprung mass acceleration
    'deflection': 'm',         # suspension dynamic deflection, sprung - unsprung
    'tire_load': 'N',          # dynamic tyre load
    'rdl': '1',                # relative dynamic load
}


@dataclasses.dataclass(frozen=True)
class QuarterCar:
    """Sprung mass m (kg), unsprung m_u (kg), suspension k (N/m), c (N s/m), tyre k_t, c_t."""

    sprung_mass: Any
    unsprung_mass: Any
    stiffness: Any
    damping: Any
    tire_stiffness: Any
    tire_damping: Any = 0.0

    @classmethod
    def of_axle(cls, v: Vehicle, axle: str) -> 'QuarterCar':
        """Return the quarter car of the ``'front'`` or ``'rear'`` axle of a half-car."""
        if axle not in AXLES:
            raise ValueError(f'axle must be "front" or "rear", got {axle!r}')
        return cls(
            sprung_mass=v.front_sprung_mass if axle == 'front' else v.rear_sprung_mass,
            unsprung_mass=getattr(v, f'{axle}_unsprung_mass'),
            stiffness=getattr(v, f'{axle}_suspension_stiffness'),
            damping=getattr(v, f'{axle}_suspension_damping'),
            tire_stiffness=getattr(v, f'{axle}_tire_stiffness'),
            tire_damping=getattr(v, f'{axle}_tire_damping'),
        )

    @property
    def static_load(self):
        """G (m + m_u), N."""
        return GRAVITY * (self.sprung_mass + self.unsprung_mass)

    def frequency_response(self, freq_hz) -> dict[str, np.ndarray]:
        """Complex response per metre of road displacement (see :data:`QUARTER_OUTPUTS`)."""
        omega = 2 * np.pi * np.asarray(freq_hz, dtype=float)
        S, P, D_inv = corner(self.stiffness, self.damping, self.tire_stiffness, self.tire_damping,
                             self.unsprung_mass, omega)
        z = P / (S - omega ** 2 * self.sprung_mass)
        kappa_t = self.tire_stiffness + 1j * omega * self.tire_damping
        deflection = ((kappa_t - omega ** 2 * self.unsprung_mass) * z - kappa_t) * D_inv
        load = kappa_t * (1.0 - z + deflection)
        return {'body_accel': -omega ** 2 * z, 'deflection': deflection,
                'tire_load': load, 'rdl': load / self.static_load}

    def response_rms(self, speed: float, road: RoadSpectrum, band=DEFAULT_BAND,
                     lines: int = DEFAULT_LINES) -> dict[str, np.ndarray]:
        """RMS of each output over ``band`` at ``speed`` (m/s) on ``road``."""
        f = frequency_grid(band, lines)
        Gq = road.temporal(f, speed)
        return {name: np.sqrt(integrate_psd(f, power(h) * Gq))
                for name, h in self.frequency_response(f).items()}
