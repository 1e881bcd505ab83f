"""``ridecomfort optimize``: the constrained sweep of front/rear stiffness and damping.

The options are generated from the optimiser's settings table
(:data:`suspension_optimizer.problem.SETTINGS`), the same table the optimiser node declares its
parameters from; ``--road iso:CLASS|FILE`` names the design road (a FILE: the spectrum fitted to
it), ``--road-class`` is its deprecated spelling.

``--check nonlinear`` re-checks the designs in the nonlinear time domain on that road and speed
(the road itself: ``iso:CLASS`` synthesised from ``--check-seed``, or the profile FILE) and
reports which lift off or touch a stop; ``--constrain lift-off,stops`` adds "no lift-off" / "no
stop contact" as constraints (:mod:`suspension_optimizer.nonlinear_check`).
"""

from __future__ import annotations

import argparse
import sys

from ride_common.constants import AXLES
from suspension_optimizer.problem import MAX_CANDIDATES, SETTINGS, road_settings

from ..arguments import (
    add_json_option,
    add_road_option,
    add_setting_options,
    add_vehicle_option,
    number,
    positive,
    ride_rate,
    seed,
    settings_from_args,
    vehicle_label,
    vehicle_model_from_args,
)
from ..jsonio import table
from . import VERBS

DESIGNS = ('reference', 'quarter_car', 'optimum')


def problem_settings(args) -> dict:
    """Return the optimiser settings of the command line: the table's options and the design road."""
    settings = settings_from_args(args, SETTINGS)
    if 'road_gd_n0' not in settings:
        settings.update(road_settings(args.road.kind, args.road.what, settings.get('road_w')))
    return settings


def _progress_printer():
    if not sys.stderr.isatty():
        return None

    def show(fraction, message):
        sys.stderr.write(f'\r[{100 * fraction:5.1f}%] {message:<72}')
        if fraction >= 1.0:
            sys.stderr.write('\n')
        sys.stderr.flush()
    return show


def constraint_list(text: str) -> tuple[str, ...]:
    """``lift-off,stops`` (argparse type)."""
    from suspension_optimizer.nonlinear_check import CONSTRAINTS
    names = tuple(dict.fromkeys(n.strip() for n in text.split(',')))
    bad = [n for n in names if n not in CONSTRAINTS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f'expected some of {",".join(CONSTRAINTS)}, got {text!r}')
    return names


def cmd_optimize(args):
    """Optimise the suspension and return the three designs (with the nonlinear check if asked).

    ``--write-vehicle`` writes the optimum as a vehicle file and adds its path to the result.
    """
    from suspension_optimizer.design_file import write_optimized_vehicle
    from suspension_optimizer.nonlinear_check import CheckRide, check_and_constrain
    from suspension_optimizer.optimize import optimize
    from suspension_optimizer.problem import problem_from_settings
    model = vehicle_model_from_args(args)
    problem = problem_from_settings(model.vehicle, problem_settings(args))
    progress = _progress_printer()
    result = optimize(problem, progress=progress, sensitivity=args.sensitivity,
                      speed_sweep=args.speed_sweep)
    if args.check or args.constrain:
        ride = CheckRide(args.road, problem.speed_kmh, args.check_duration_s, args.check_fs, args.check_seed)
        result = check_and_constrain(problem, result, model.elements, ride, args.check_designs,
                                     args.constrain, args.check_limit, progress)
    if not args.write_vehicle:
        return result
    constrained_by = f'--constrain {",".join(args.constrain)}' if args.constrain else None
    written = write_optimized_vehicle(args.write_vehicle, problem, result, model.elements,
                                      vehicle_label(args), constrained_by=constrained_by)
    return {**result.as_dict(), 'vehicle_file': written}


def render_designs(result) -> str:
    """Render the three designs side by side: parameters, objective, metrics, axles, feasibility."""
    rows = []
    for key, unit in (('front_suspension_stiffness', 'N/m'), ('rear_suspension_stiffness', 'N/m'),
                      ('front_suspension_damping', 'N s/m'), ('rear_suspension_damping', 'N s/m')):
        rows.append([f'{key} [{unit}]'] + [f'{result[n]["parameters"][key]:.1f}' for n in DESIGNS])
    rows.append(['objective F'] + [f'{result[n]["objective"]:.4f}' for n in DESIGNS])
    for key, label in (('seat_aw', 'seat a_w [m/s^2]'), ('front_rdl_rms', 'front RDL rms'),
                       ('rear_rdl_rms', 'rear RDL rms'), ('front_deflection_rms', 'front deflection rms [m]'),
                       ('rear_deflection_rms', 'rear deflection rms [m]')):
        rows.append([label] + [f'{result[n]["metrics"][key]:.4f}' for n in DESIGNS])
    for side in AXLES:
        rows.append([f'{side} f [Hz] / zeta'] + [
            f'{result[n]["metrics"]["axles"][side]["natural_frequency_hz"]:.3f} / '
            f'{result[n]["metrics"]["axles"][side]["damping_ratio"]:.3f}' for n in DESIGNS])
    rows.append(['feasible'] + [str(result[n]['feasible']) for n in DESIGNS])
    return table(('',) + DESIGNS, rows)


def render_sensitivity(s: dict) -> list[str]:
    """Render the sensitivity maps' ranges of seat a_w (m/s^2) and their feasible points."""
    lines = ['', 'Sensitivity (Figures 6-7): seat a_w [m/s^2] over the map corners and the optimum']
    for kind in ('stiffness', 'damping'):
        m = s[kind]
        aw = m['seat_aw']
        x, y = m[m['x']], m[m['y']]
        lines.append(f'  {kind}: {m["x"]} {x[0]:.0f}..{x[-1]:.0f}, {m["y"]} {y[0]:.0f}..{y[-1]:.0f}: '
                     f'a_w {min(min(r) for r in aw):.4f}..{max(max(r) for r in aw):.4f}, '
                     f'{sum(map(sum, m["response_feasible"]))} of {len(aw) * len(aw[0])} points feasible')
    return lines


def render_speed_sweep(s: dict) -> list[str]:
    """Render the seat a_w (m/s^2) of each design against speed, frequency and time domain."""
    head = ['v [km/h]'] + [f'{d} {kind}' for d in s['designs'] for kind in ('FD', 'TD meas.', 'TD iso')]
    rows = []
    for i, v in enumerate(s['speeds_kmh']):
        row = [f'{v:g}']
        for d in s['designs']:
            row += [f'{s[key]["seat_aw"][d][i]:.4f}' for key in
                    ('iso_frequency_domain', 'measured_time_domain', 'iso_time_domain')]
        rows.append(row)
    return ['', 'Seat a_w [m/s^2] against speed (Table 3, Figure 15): FD = frequency domain on the ISO road, '
                'TD = time domain over the measured / a synthetic ISO road', table(head, rows)]


def render_check(c: dict) -> list[str]:
    """Render the nonlinear check: lift-off and stop contact of each checked design."""
    head = ['design', 'objective', 'FD feasible', 'lift-off f/r [%]', 'events f/r', 'stop f/r [%]',
            'max stop force [N]', 'passes']
    rows = []
    for name, d in c['designs'].items():
        f, r = d['front'], d['rear']
        rows.append([name, f'{d["objective"]:.4f}', str(d['feasible']),
                     f'{100 * f["lift_off_fraction"]:.2f} / {100 * r["lift_off_fraction"]:.2f}',
                     f'{f["lift_off_events"]} / {r["lift_off_events"]}',
                     f'{100 * (f["bump_stop_fraction"] + f["rebound_stop_fraction"]):.2f} / '
                     f'{100 * (r["bump_stop_fraction"] + r["rebound_stop_fraction"]):.2f}',
                     f'{max(f["max_stop_force_N"], r["max_stop_force_N"]):.0f}', str(d['passes'])])
    els = '; '.join(f'{a}: {", ".join(e) or "none"}' for a, e in c['elements'].items())
    length = 'the whole road' if c['duration_s'] is None else f'{c["duration_s"]:g} s'
    return ['', f'Nonlinear time-domain check ({c["road"]}, {c["speed_kmh"]:g} km/h, {length} at '
                f'{c["fs_hz"]:g} Hz; elements {els}):', table(head, rows),
            f'lift off: {", ".join(c["lifting_off"]) or "none"}; '
            f'touch a stop: {", ".join(c["hitting_stops"]) or "none"}']


def render_constrained(c: dict) -> list[str]:
    """Render the constrained optimum (stiffness in N/m, damping in N s/m), or why there is none."""
    what = ', '.join(c['constraints'])
    if c['design'] is None:
        return [f'CONSTRAINED ({what}): no design found: {c["infeasible"]}']
    p = c['design']['parameters']
    return [f'Constrained optimum ({what}), candidate {c["rank"]} of {c["candidates"]} '
            f'({c["checked"]} rides): objective {c["design"]["objective"]:.4f}, '
            f'k_f {p["front_suspension_stiffness"]:.1f}, '
            f'k_r {p["rear_suspension_stiffness"]:.1f} N/m, '
            f'c_f {p["front_suspension_damping"]:.1f}, '
            f'c_r {p["rear_suspension_damping"]:.1f} N s/m']


def render_optimize(result) -> str:
    """Render the designs table and each optional part the result holds."""
    lines = [render_designs(result), f'\n{result["evaluations"]:,} evaluations in {result["elapsed_s"]:.2f} s']
    if 'infeasible' in result:
        lines.append('INFEASIBLE: ' + result['infeasible'])
    if 'nonlinear_check' in result:
        lines += render_check(result['nonlinear_check'])
    if 'constrained' in result:
        lines += render_constrained(result['constrained'])
    if 'sensitivity' in result:
        lines += render_sensitivity(result['sensitivity'])
    if 'speed_sweep' in result:
        lines += render_speed_sweep(result['speed_sweep'])
    if 'vehicle_file' in result:
        lines.append(f'optimum written to {result["vehicle_file"]}')
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort optimize`` (the suspension optimisation) to ``sub``."""
    p = sub.add_parser('optimize', help=VERBS['optimize'],
                       description=f'Grid sweep (grid^4 candidates, at most {MAX_CANDIDATES:,}) plus SLSQP '
                                   'refinement of k_f, k_r, c_f, c_r on the half car; the quarter-car route for '
                                   'comparison. On a terminal it shows progress and the time left.')
    add_vehicle_option(p)
    add_road_option(p, 'iso:C')
    add_setting_options(p, SETTINGS)
    p.add_argument('--write-vehicle', metavar='OUT.yaml', help='write a vehicle file with the optimum')
    p.add_argument('--sensitivity', action='store_true', help='add the sensitivity maps (Figures 6-7)')
    p.add_argument('--speed-sweep', action='store_true', help='add the 5-40 km/h speed sweep (Table 3, Figure 15)')
    from suspension_optimizer.nonlinear_check import CHECK_DESIGNS, CHECK_LIMIT, CHECK_RATE, CHECKS
    c = p.add_argument_group('nonlinear check',
                             'the designs driven over --road at --speed-kmh with the nonlinear '
                             'model (the vehicle file\'s elements; tyres that cannot pull if it '
                             'has none)')
    c.add_argument('--check', choices=CHECKS,
                   help='re-check the best designs: which lift off or touch a stop')
    c.add_argument('--constrain', type=constraint_list, metavar='lift-off,stops',
                   help='add no lift-off and/or no stop contact as constraints (implies --check '
                        'nonlinear)')
    c.add_argument('--check-designs', default=CHECK_DESIGNS, metavar='N',
                   type=number('the designs to check', minimum=0, maximum=1000, integer=True),
                   help=f'best feasible grid designs checked beside the three reported '
                        f'(default {CHECK_DESIGNS})')
    c.add_argument('--check-limit', default=CHECK_LIMIT, metavar='N',
                   type=number('the check limit', minimum=1, maximum=100000, integer=True),
                   help=f'most designs the constrained search drives (default {CHECK_LIMIT})')
    c.add_argument('--check-duration-s', metavar='S',
                   type=positive('the check duration', 's', maximum=1e5),
                   help='length of each check ride, s (default 60 s on iso, the whole road for a '
                        'file)')
    c.add_argument('--check-fs', type=ride_rate, default=CHECK_RATE, metavar='HZ',
                   help=f'sample rate of the check rides, Hz (default {CHECK_RATE:g})')
    c.add_argument('--check-seed', type=seed, default=0, metavar='N',
                   help='seed of the synthetic iso road of the check rides (default 0)')
    add_json_option(p)
    p.set_defaults(func=cmd_optimize, render=render_optimize)

