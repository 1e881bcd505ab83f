"""``ridecomfort identify``: vehicle parameters from recorded drives.

Over the measured road the drive went over (``--road FILE``) an output-error fit with the road as
known input; with only its class (``--road iso:C``) a fit of the response PSDs with a free road
level, less accurate; with no road, from the wheels' measured motion (hub accelerometers or
suspension travel) and the body's, on any road. The work is :mod:`ride_analysis.identify_drives`.
"""

from __future__ import annotations

from halfcar_model.vehicle import SUSPENSION_NAMES

from ..arguments import (
    add_drive_options,
    add_json_option,
    add_processing_options,
    add_road_option,
    add_vehicle_option,
    band,
    drives_from_args,
    linear_vehicle_from_args,
    number,
    processing_from_args,
    vehicle_label,
)
from ..jsonio import fmt, table
from . import VERBS


def parameter_list(text: str) -> list[str]:
    """Parse ``'NAME,...'`` into the parameter names, blanks dropped (argparse type)."""
    return [name.strip() for name in text.split(',') if name.strip()]


def cmd_identify(args) -> dict:
    """Identify the parameters from the drives and return the fit with the verb's own keys.

    The road-free flags are refused with ``--road``; ``--write-vehicle`` writes the identified
    vehicle file and adds its path.
    """
    from ride_analysis.identify_drives import identify_drives, write_identified_vehicle

    vehicle, notes = linear_vehicle_from_args(args, 'identify')
    if args.road is not None and (args.wheel_sensors != 'auto' or args.no_sensor_gains
                                  or args.gain_tolerance is not None):
        raise ValueError('--wheel-sensors, --no-sensor-gains and --gain-tolerance are for '
                         'road-free identification (without --road)')
    result = identify_drives(vehicle, drives_from_args(args), args.road, args.parameters, args.band,
                             processing_from_args(args), args.wheel_sensors, not args.no_sensor_gains,
                             args.gain_tolerance)
    road_source = None if args.road is None else args.road.text
    doc = {**result.as_dict(), 'warnings': notes + result.warnings, 'vehicle': vehicle_label(args),
           'road_source': road_source}
    if args.write_vehicle:
        doc['vehicle_file'] = write_identified_vehicle(args.write_vehicle, result, road_source,
                                                       vehicle_label(args))
    return doc


def render_identify(result) -> str:
    """Render the estimates with their 95 % intervals (SI), the residuals and the seat a_w."""
    rows = []
    for n in result['parameters']:
        lo, hi = result['interval_95'][n]
        rows.append(
            [
                n,
                fmt(result['initial'][n], '.6g'),
                fmt(result['identified'][n], '.6g'),
                f'{result["change_percent"][n]:+.2f} %',
                f'{fmt(lo, ".6g")} .. {fmt(hi, ".6g")}',
            ]
        )
    lines = [
        result.get('method_description', result['method']),
        table(('parameter [SI]', 'initial', 'identified', 'change', '95 % interval'), rows),
    ]
    gains = result.get('sensor_gain')
    if gains:
        lines.append(
            'sensor gains against the body IMUs: '
            + ', '.join(
                f'{name} {fmt(g["value"], ".4f")} ({fmt(g["interval_95"][0], ".4f")} .. '
                f'{fmt(g["interval_95"][1], ".4f")})'
                for name, g in gains.items()
            )
        )
    unit = result.get('residual_unit', 'relative')
    lines.append(
        'fit residual ('
        + unit
        + '): '
        + ', '.join(f'{c} {fmt(v, ".4g")}' for c, v in result['residual'].items())
    )
    aw = result['seat_aw']

    def as_list(v):
        return v if isinstance(v, list) else [v]

    lines.append(
        'seat a_w [m/s^2] test / identified / initial: '
        + '; '.join(
            f'{fmt(t, ".4f")} / {fmt(i, ".4f")} / {fmt(o, ".4f")}'
            for t, i, o in zip(
                as_list(aw['test']), as_list(aw['identified']), as_list(aw['initial'])
            )
        )
    )
    lines.append(
        f'{len(result["drives"])} drive(s), {result["iterations"]} iterations in '
        f'{result["elapsed_s"]:.2f} s'
    )
    if result.get('vehicle_file'):
        lines.append(f'identified vehicle written to {result["vehicle_file"]}')
    lines += [f'warning: {w}' for w in result['warnings']]
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort identify`` (vehicle parameters from recorded drives) to ``sub``."""
    p = sub.add_parser(
        'identify',
        help=VERBS['identify'],
        description='Over the measured road the drives went over (--road FILE): finds where each '
        'drive starts '
        "on the profile, and fits the model's response to that road to the measured channels "
        '(seat, '
        'and the body above each axle when recorded) over the fit band, coherence-weighted, all '
        'drives jointly; with only the road class (--road iso:CLASS) a log-PSD fit with one free '
        'road level, less accurate. Without --road, road-free: the body and seat channels are '
        "fitted to the wheels' measured motion (hub accelerometers vehicle/wheel/{front,rear}/imu, "
        'or the suspension travel on vehicle/axles) through the suspension, on any road and at '
        'any speed (instrumental variables: unbiased under noise on every sensor). Prints the '
        'estimates, approximate 95 % intervals, the fit residual per channel and the seat a_w of '
        'test, identified and initial vehicle.',
    )
    add_drive_options(p)
    add_road_option(p, None, deprecated=())
    p.add_argument(
        '--wheel-sensors',
        choices=('auto', 'imu', 'travel'),
        default='auto',
        help='road-free: the wheel channels, hub accelerometers (imu) or suspension travel '
        '(travel); default auto: the hub IMU where the bag has one, else the travel',
    )
    p.add_argument(
        '--gain-tolerance',
        type=number('the gain tolerance', minimum=0.0, maximum=0.49),
        metavar='F',
        help="road-free: the calibration of the sensors' gains that are not fitted (body IMUs, "
        'travel sensors), +-F (95 %%), part of interval_95 (default 0.01)',
    )
    p.add_argument(
        '--no-sensor-gains',
        action='store_true',
        help="road-free: take the hub and seat IMUs' gains as exact (default: fitted against "
        'the body IMUs)',
    )
    add_vehicle_option(p)
    p.add_argument(
        '--parameters',
        type=parameter_list,
        default=list(SUSPENSION_NAMES),
        metavar='NAME,...',
        help='vehicle parameters to identify (default: '
        + ','.join(SUSPENSION_NAMES)
        + '); e.g. also '
        'seat_stiffness, seat_damping, front_tire_stiffness',
    )
    p.add_argument(
        '--band',
        type=band,
        default=(0.5, 30.0),
        metavar='LO,HI',
        help='fit band, Hz (default 0.5,30)',
    )
    p.add_argument('--write-vehicle', metavar='OUT.yaml', help='write the identified vehicle file')
    add_processing_options(p)
    add_json_option(p)
    p.set_defaults(func=cmd_identify, render=render_identify)
