"""``ridecomfort response``: frequency-domain response RMS and seat a_w on an ISO 8608 road."""

from __future__ import annotations

from halfcar_model import frequency
from ride_analysis.summaries import response_summary

from ..arguments import (
    add_json_option,
    add_road_option,
    add_spectrum_options,
    add_vehicle_option,
    band,
    number,
    spectrum_from_args,
    speed_kmh,
    vehicle_from_args,
)
from ..jsonio import fmt, table
from . import VERBS

UNITS = {'accel': 'm/s^2', 'deflection': 'm', 'tire_load': 'N', 'rdl': '1'}


def cmd_response(args) -> dict:
    """Return the frequency-domain response RMS and seat a_w on the road's ISO 8608 spectrum."""
    road, road_info = spectrum_from_args(args)
    return response_summary(vehicle_from_args(args), args.model, args.speed_kmh, road, road_info, args.band,
                            args.lines, args.weighting)


def _unit(key: str) -> str:
    for part, unit in UNITS.items():
        if part in key:
            return unit.replace('m/s^2', 'rad/s^2') if key.startswith('pitch') else unit
    return ''


def render_response(result) -> str:
    """Render the RMS of each output with its unit, after a line naming model, speed and road."""
    road = result['road']
    where = f'class {road["iso_class"]}' if 'iso_class' in road else f'G_d(n0) = {road["Gd_n0"]:.4g} m^3, ' \
        f'w = {road["w"]:.3f}'
    rows = [(key[:-4], fmt(value), _unit(key)) for key, value in result.items() if key.endswith('_rms')]
    aw = ('seat_aw', result['seat_aw']) if 'seat_aw' in result else ('body_aw', result['body_aw'])
    rows.append((aw[0], fmt(aw[1]), 'm/s^2'))
    model = f'quarter car ({result["axle"]} axle)' if 'axle' in result else 'half car'
    return (f'{model} at {result["speed_kmh"]:g} km/h on {where}, '
            f'{result["band_hz"][0]:g}-{result["band_hz"][1]:g} Hz, '
            f'{result["lines"]} lines; a_w with {result["weighting"]} over 0.5-80 Hz\n'
            + table(('RMS of', 'value', 'unit'), rows, 'lrl'))


def register(sub):
    """Add ``ridecomfort response`` (response RMS on an ISO 8608 road) to ``sub``."""
    p = sub.add_parser('response', help=VERBS['response'])
    add_vehicle_option(p)
    p.add_argument('--model', choices=('halfcar', 'quarter-front', 'quarter-rear'), default='halfcar')
    p.add_argument('--speed-kmh', type=speed_kmh, required=True, help='driving speed, km/h')
    add_road_option(p, 'iso:C')
    add_spectrum_options(p)
    p.add_argument('--band', type=band, default=frequency.DEFAULT_BAND, help='band in Hz (default 0.1,80)')
    p.add_argument('--lines', type=number('the number of lines', minimum=8, maximum=1_000_000, integer=True),
                   default=frequency.DEFAULT_LINES,
                   help=f'log-spaced frequency lines (default {frequency.DEFAULT_LINES})')
    p.add_argument('--weighting', choices=('exact', 'paper'), default='exact',
                   help='seat a_w with the exact ISO 2631-1 W_k (default) or the paper\'s basic method')
    add_json_option(p)
    p.set_defaults(func=cmd_response, render=render_response)
