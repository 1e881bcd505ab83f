"""``ridecomfort frf``: frequency response magnitudes per metre of front-wheel road."""

from __future__ import annotations

from ride_analysis.summaries import FRF_OUTPUTS, frf_table

from ..arguments import add_json_option, add_vehicle_option, frequencies, speed_kmh, vehicle_from_args
from ..jsonio import table
from . import VERBS


def cmd_frf(args) -> dict:
    """Return the response magnitudes per metre of front-wheel road at ``--freqs`` (Hz)."""
    return frf_table(vehicle_from_args(args), args.freqs, args.speed_kmh)


def render_frf(result) -> str:
    """Render the magnitudes as a table, a row per frequency and a column per output."""
    headers = ['f [Hz]'] + [f'{name} [{unit}]' for name, unit in FRF_OUTPUTS.items()]
    rows = [[f'{f:g}'] + [f'{result[name][i]:.6g}' for name in FRF_OUTPUTS] for i, f in enumerate(result['freq_hz'])]
    return table(headers, rows)


def register(sub):
    """Add ``ridecomfort frf`` (the frequency response of the vehicle at a speed) to ``sub``."""
    p = sub.add_parser('frf', help=VERBS['frf'])
    add_vehicle_option(p)
    p.add_argument('--speed-kmh', type=speed_kmh, required=True, help='driving speed, km/h (rear-wheel delay)')
    p.add_argument('--freqs', type=frequencies, required=True, help='frequencies in Hz, e.g. 1,2,5')
    add_json_option(p)
    p.set_defaults(func=cmd_frf, render=render_frf)
