"""``ridecomfort fleet health``: the suspension of every vehicle of a fleet over time.

From the drives it makes anyway: road-free identification, one Dask task per bag
(:mod:`ride_analysis.fleet_health`).
"""

from __future__ import annotations

from halfcar_model.vehicle import SUSPENSION_NAMES

from ..arguments import (
    add_cluster_options,
    add_fleet_options,
    add_json_option,
    add_vehicle_option,
    band,
    linear_vehicle_from_args,
    number,
)
from . import VERBS
from .identify import parameter_list


def cmd_fleet_health(args) -> dict:
    """Identify every bag's suspension, write the health files and return their summary.

    The linear-model notes of ``--vehicle`` lead the summary's warnings.
    """
    import sys

    from ride_analysis.fleet_health import fleet_health

    vehicle, notes = linear_vehicle_from_args(args, 'fleet health')
    summary = fleet_health(args.paths, args.glob, args.out, vehicle, args.parameters, args.band,
                           args.wheel_sensors, args.baseline_drives, args.tolerance,
                           args.scheduler, args.workers, progress=sys.stderr.isatty(),
                           spelling=args.argument_flags)
    summary['warnings'] = notes + summary['warnings']
    return summary


def render_fleet_health(r: dict) -> str:
    """Render the alerts (changes beyond the tolerance, in %), notes, failures and files."""
    lines = [f'{r["bags"]} bags of {len(r["vehicles"])} vehicle(s) on {r["executor"]} in '
             f'{r["elapsed_s"]:.1f} s: {r["ok"]} identified, {r["failed"]} failed']
    tol = 100 * r['options']['tolerance']
    for a in r['alerts']:
        lines.append(f'ALERT {a["vehicle_id"]} {a["parameter"]}: {100 * a["change"]:+.1f} % '
                     f'(95 % {100 * a["change_lo95"]:+.1f} .. {100 * a["change_hi95"]:+.1f} %) '
                     f'on {a["latest"]}, beyond +-{tol:g} % of its baseline since {a["first"]} '
                     f'({a["drives"]} drive(s))')
    if not r['alerts']:
        lines.append(f'no parameter beyond +-{tol:g} % of its vehicle\'s baseline')
    lines += [f'note: {n}' for n in r['notes']]
    lines += [f'FAILED {f["bag"]}: {f["error"]}' for f in r['failures']]
    lines += [f'warning: {w}' for w in r['warnings']]
    f = r['files']
    lines.append(f'written to {r["out"]}: {f["parquet"]}, {f["csv"]}, {f["alerts"]}, '
                 f'{len(f["figures"])} figure(s), {f["json"]}')
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort fleet`` and its ``health`` subcommand to ``sub``."""
    p = sub.add_parser('fleet', help=VERBS['fleet'])
    fleet = p.add_subparsers(dest='fleet_command', metavar='SUBCOMMAND', required=True)
    h = fleet.add_parser(
        'health', help='the suspension of every vehicle over time, against its own baseline',
        description='Identifies the springs and dampers of every drive road-free (the body and '
                    "seat IMUs against the wheels' hub IMUs or suspension travel: no road needed), "
                    'one Dask task per bag. The vehicle comes from the bag (metadata.yaml '
                    'custom_data vehicle_id, else the folder the bag is in), the date from its '
                    'first message. Writes DIR/health.parquet and health.csv (vehicle_id, bag, '
                    'start_time, parameter, value, lo95, hi95, baseline, change), alerts.csv (a '
                    "parameter whose change from the vehicle's baseline, its first drives, lies "
                    'beyond the tolerance with its whole 95 % interval), a figure per vehicle and '
                    'health.json. The bags are read by the workers: with --scheduler ADDRESS their '
                    'paths must name the same files on every worker.')
    add_fleet_options(h, 'directory for the health files')
    h.add_argument('--baseline-drives', metavar='N', default=3,
                   type=number('the baseline drives', minimum=1, maximum=10**6, integer=True),
                   help="each vehicle's first N drives are its baseline (default 3)")
    h.add_argument('--tolerance', metavar='F', default=0.1,
                   type=number('the tolerance', minimum=0.0, strict=True, maximum=0.99),
                   help='alert beyond this change from the baseline, a fraction (default 0.1)')
    h.add_argument('--parameters', type=parameter_list, default=list(SUSPENSION_NAMES),
                   metavar='NAME,...',
                   help='the parameters to follow (default: ' + ','.join(SUSPENSION_NAMES)
                        + '; also seat_stiffness, seat_damping)')
    h.add_argument('--band', type=band, default=(0.5, 30.0), metavar='LO,HI',
                   help='fit band, Hz (default 0.5,30)')
    h.add_argument('--wheel-sensors', choices=('auto', 'imu', 'travel'), default='auto',
                   help='the wheel channels: hub accelerometers (imu) or suspension travel; '
                        'default auto: the hub IMU where a bag has one, else the travel')
    add_vehicle_option(h)
    add_cluster_options(h)
    add_json_option(h)
    h.set_defaults(func=cmd_fleet_health, render=render_fleet_health)
