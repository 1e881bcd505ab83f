"""``ridecomfort identify``: vehicle parameters from recorded drives. Over the measured road the
drive went over (``--road FILE``) an output-error fit with the road as known input; with only its
class (``--road iso:C``) a fit of the response PSDs with a free road level, less accurate; with no
road, from the wheels' measured motion (hub accelerometers or suspension travel) and the body's,
on any road. The work is :mod:`ridecomfort.identification` and :mod:`ridecomfort.roadfree`."""

from __future__ import annotations

from halfcar_model.vehicle import SUSPENSION_NAMES

from . import VERBS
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


def parameter_list(text: str) -> list[str]:
    return [name.strip() for name in text.split(',') if name.strip()]


def cmd_identify(args) -> dict:
    from halfcar_model.vehicle import vehicle_yaml

    from ..identification import check_parameters, identify, identify_class_only
    from ..validation import load_road, read_drive

    vehicle, notes = linear_vehicle_from_args(args, 'identify')
    if args.road is None:  # road-free: the wheels' motion instead of the road
        from ..roadfree import check_road_free_parameters, identify_road_free, read_wheel_drive

        names = check_road_free_parameters(vehicle, args.parameters)
        drives = [
            read_wheel_drive(path, speed, args.wheel_sensors)
            for path, speed in drives_from_args(args)
        ]
        result = identify_road_free(vehicle, drives, names, args.band, not args.no_sensor_gains,
                                    args.gain_tolerance)
        over = 'any road (road-free)'
    else:
        if args.wheel_sensors != 'auto' or args.no_sensor_gains or args.gain_tolerance is not None:
            raise ValueError('--wheel-sensors, --no-sensor-gains and --gain-tolerance are for '
                             'road-free identification (without --road)')
        names = check_parameters(vehicle, args.parameters)
        road = load_road(args.road, processing_from_args(args))
        drives = [read_drive(path, speed) for path, speed in drives_from_args(args)]
        if road is None:
            result = identify_class_only(vehicle, args.road.what, drives, names, args.band)
        else:
            result = identify(vehicle, road, drives, names, args.band)
        over = args.road.text
    identified = result.pop('_vehicle')
    result['vehicle'] = vehicle_label(args)
    result['warnings'] = notes + result['warnings']
    result['road_source'] = None if args.road is None else args.road.text
    if args.write_vehicle:
        changes = ', '.join(f'{n} {result["change_percent"][n]:+.2f} %' for n in names)
        header = (
            f'Identified by ridecomfort identify from {len(drives)} drive(s) over {over} '
            f'({result["method_description"]}):\n{changes}.\nBased on {vehicle_label(args)}; SI '
            'units, axle values.'
        )
        with open(args.write_vehicle, 'w', encoding='utf-8') as out:
            out.write(vehicle_yaml(identified, header))
        result['vehicle_file'] = args.write_vehicle
    return result


def render_identify(result) -> str:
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
