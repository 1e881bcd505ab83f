"""``ridecomfort simulate``: the time-domain ride of the half-car over a road.

``--road iso:C`` is a synthetic road of the class (w = 2) from ``--seed`` at spacing v / fs, as
long as the ride plus the wheelbase; ``--road FILE`` a profile processed as ISO 8608 describes,
ridden whole unless ``--duration-s`` asks for less. RMS and max |x| are over the whole ride from
rest in static equilibrium. The model is the vehicle file's unless ``--model`` says. The work is
:func:`ride_analysis.summaries.simulate_ride` (:func:`halfcar_model.ride.drive`, the seat's and
the axles' evaluation, the ride safety); ``--out DIR`` is :func:`halfcar_model.ride.write_drive`
plus ``DIR/summary.json``, the result printed with ``--json``.
"""

from __future__ import annotations

from pathlib import Path

from halfcar_model.ride import DEFAULT_ISO_DURATION_S, write_drive
from ride_analysis.summaries import SimulationResult, simulate_ride
from ride_common.constants import AXLES
from road_profile.roads import DEFAULT_SEED

from ..arguments import (
    MODELS,
    add_envelope_option,
    add_json_option,
    add_processing_options,
    add_road_option,
    add_vehicle_option,
    positive,
    ride_rate,
    seed,
    speed_kmh,
    vehicle_model_from_args,
)
from ..jsonio import fmt, table, write_json
from . import VERBS
from .road import METHODS, warn


def cmd_simulate(args) -> SimulationResult | dict:
    """Ride the half-car over ``--road`` and return the evaluated ride.

    With ``--out`` the time series and ``summary.json`` are written there and the result's
    dict gains ``out``; the road's processing warnings go to stderr.
    """
    processing = {'elevation_unit': args.elevation_unit, 'resample_dx': args.resample_dx,
                  'highpass_m': args.highpass_m, 'force': args.force}
    model = vehicle_model_from_args(args, args.model)
    result = simulate_ride(model.vehicle, args.road, args.speed_kmh, args.fs, args.duration_s, args.seed,
                           args.method, args.envelope_m, processing, elements=model.elements)
    warn('simulate', result.drive.road.warnings)
    if not args.out:
        return result
    write_drive(args.out, result.drive, args.format)
    write_json(Path(args.out) / 'summary.json', result)
    return {**result.as_dict(), 'out': args.out}


def render_simulate(result) -> str:
    """Render the seat, axle and ride-safety figures as a table with units."""
    road = result['road']
    fitted = f', ISO 8608 fit class {road["iso_class_w2"]}' if 'iso_class_w2' in road else ''
    rows = [('seat a_w (W_k)', fmt(result['seat_aw'], '.4f'), 'm/s^2'),
            ('seat MTVV', fmt(result['seat_mtvv'], '.4f'), 'm/s^2'),
            ('seat VDV', fmt(result['seat_vdv'], '.4f'), 'm/s^1.75'),
            ('comfort (ISO 2631-1 Annex C)', ' / '.join(result['comfort']) or '-', '')]
    for axle in AXLES:
        r, d = result['rdl'][axle], result['deflection'][axle]
        rows += [(f'{axle} RDL rms / max |.|', f'{r["rms"]:.4f} / {r["max_abs"]:.4f}', ''),
                 (f'{axle} wheel off the ground (RDL <= -1)', f'{100 * r["lift_off_fraction"]:.2f}', '% of the time'),
                 (f'{axle} deflection 3 sigma / max |.|', f'{d["three_sigma"]:.5f} / {d["max_abs"]:.5f}',
                  f'm (travel {d["allowable_travel"]:g} m)')]
    safety = result['safety']
    if safety['model'] == 'nonlinear':
        for axle in AXLES:
            e = safety[axle]
            rows += [(f'{axle} lift-off: time / events',
                      f'{100 * e["lift_off_fraction"]:.2f} / {e["lift_off_events"]}', '% / count'),
                     (f'{axle} min tyre load', f'{e["min_tire_load_N"]:.1f}', 'N'),
                     (f'{axle} bump stop: time / max stop force',
                      f'{100 * e["bump_stop_fraction"]:.2f} / {e["max_stop_force_N"]:.1f}',
                      '% / N'),
                     (f'{axle} RDL rms: nonlinear / linear',
                      f'{e["rdl_rms"]:.4f} / {e["rdl_rms_linear"]:.4f}', '')]
    rows += [('body accel rms', fmt(result['body_accel_rms'], '.4f'), 'm/s^2'),
             ('pitch accel rms', fmt(result['pitch_accel_rms'], '.4f'), 'rad/s^2')]
    head = (f'{result["duration_s"]:.2f} s at {result["fs_hz"]:g} Hz ({result["samples"]} samples), '
            f'{result["speed_kmh"]:g} km/h over {road["source"]}{fitted}, {safety["model"]} model')
    lines = [head, table(('', 'value', 'unit'), rows, 'lrl')]
    lines += [f'warning: {w}' for w in result['seat']['warnings']]
    if result.get('out'):
        lines.append(f'written to {result["out"]}/ (ride, road.csv, summary.json)')
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort simulate`` (the time-domain ride over a road) to ``sub``."""
    p = sub.add_parser(
        'simulate', help=VERBS['simulate'],
        description='Time-domain ride of the half-car over iso:CLASS (synthesised from --seed at spacing '
                    'v/fs, as long as the ride plus the wheelbase) or a profile FILE (de-averaged, detrended; '
                    'the whole road by default). RMS and max |x| over the whole ride. --out DIR writes '
                    'ride.csv or ride.npz (t_s, q_front_m, q_rear_m and every model output, its unit in the '
                    'column name), road.csv (the road driven) and summary.json (the result).')
    add_vehicle_option(p)
    add_road_option(p, None, required=True, deprecated=())
    p.add_argument('--speed-kmh', type=speed_kmh, required=True, help='driving speed, km/h')
    p.add_argument('--duration-s', type=positive('the duration', 's', maximum=1e7), metavar='S',
                   help=f'ride length, s (default: the whole road for a file, '
                        f'{DEFAULT_ISO_DURATION_S:g} s for iso)')
    p.add_argument('--fs', type=ride_rate, default=1000.0, help='sample rate, Hz (default 1000)')
    p.add_argument('--seed', type=seed, default=DEFAULT_SEED, help=f'seed of an iso road (default {DEFAULT_SEED})')
    p.add_argument('--method', choices=METHODS, default='spectral',
                   help='generator of an iso road (default spectral)')
    add_envelope_option(p)
    add_processing_options(p)
    p.add_argument('--model', choices=MODELS,
                   help='linear, or nonlinear (lift-off, stops, damper and spring tables of the '
                        'vehicle file; tyres that cannot pull if it has none); default: the '
                        'file\'s vehicle.model')
    p.add_argument('--out', metavar='DIR', help='write ride.csv|ride.npz, road.csv and summary.json here')
    p.add_argument('--format', choices=('csv', 'npz'), default='csv',
                   help='time-series format for --out (default csv)')
    add_json_option(p)
    p.set_defaults(func=cmd_simulate, render=render_simulate)
