"""``ridecomfort modes``: the five modes and the axles' natural frequency and damping ratio."""

from __future__ import annotations

from halfcar_model.modal import axles, modes

from ..arguments import add_json_option, add_vehicle_option, vehicle_from_args
from ..jsonio import table
from . import VERBS


def cmd_modes(args) -> dict:
    """Return the vehicle's five modes and each axle's natural frequency and damping ratio."""
    v = vehicle_from_args(args)
    return {'modes': modes(v), 'axles': axles(v)}


def render_modes(result) -> str:
    """Render the modes and the axles as two tables (frequencies in Hz)."""
    rows = [(i, f'{m["frequency_hz"]:.3f}', f'{m["damping_ratio"]:.3f}', f'{m["damped_frequency_hz"]:.3f}',
             m['dominant_dof']) for i, m in enumerate(result['modes'], 1)]
    lines = [table(('mode', 'f_n [Hz]', 'zeta', 'f_d [Hz]', 'dominant'), rows, 'rrrrl'), '']
    axle_rows = [(side, f'{a["natural_frequency_hz"]:.3f}', f'{a["damping_ratio"]:.3f}', f'{a["sprung_mass_kg"]:.2f}')
                 for side, a in result['axles'].items()]
    lines.append(table(('axle', 'f [Hz]', 'zeta', 'sprung mass [kg]'), axle_rows))
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort modes`` (the modal analysis of the vehicle) to ``sub``."""
    p = sub.add_parser('modes', help=VERBS['modes'])
    add_vehicle_option(p)
    add_json_option(p)
    p.set_defaults(func=cmd_modes, render=render_modes)
