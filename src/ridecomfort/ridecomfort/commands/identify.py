"""``ridecomfort identify``: vehicle parameters from recorded drives. Over the measured road the
drive went over (``--road FILE``) an output-error fit with the road as known input; with only its
class (``--road iso:C``) a fit of the response PSDs with a free road level, less accurate. The
work is :mod:`ridecomfort.identification`."""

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
    names = check_parameters(vehicle, args.parameters)
    road = load_road(args.road, processing_from_args(args))
    drives = [read_drive(path, speed) for path, speed in drives_from_args(args)]
    if road is None:
        result = identify_class_only(vehicle, args.road.what, drives, names, args.band)
    else:
        result = identify(vehicle, road, drives, names, args.band)
    identified = result.pop('_vehicle')
    result['vehicle'] = vehicle_label(args)
    result['warnings'] = notes + result['warnings']
    result['road_source'] = args.road.text
    if args.write_vehicle:
        changes = ', '.join(f'{n} {result["change_percent"][n]:+.2f} %' for n in names)
        header = (
            f'Identified by ridecomfort identify from {len(drives)} drive(s) over '
            f'{args.road.text} '
            f'({result["method"]}):\n{changes}.\nBased on {vehicle_label(args)}; SI units, axle '
            'values.'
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
        result['method'],
        table(('parameter [SI]', 'initial', 'identified', 'change', '95 % interval'), rows),
    ]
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
        'road level, less accurate. Prints the estimates, approximate 95 % intervals (from the '
        'Jacobian), the fit residual per channel and the seat a_w of test, identified and initial '
        'vehicle.',
    )
    add_drive_options(p)
    add_road_option(p, None, required=True, deprecated=())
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
