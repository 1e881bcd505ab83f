"""``ridecomfort optimize``: the constrained sweep of front/rear stiffness and damping.

The options are generated from the optimiser's settings table
(:data:`suspension_optimizer.problem.SETTINGS`), the same table the optimiser node declares its
parameters from; ``--road iso:CLASS|FILE`` names the design road (a FILE: the spectrum fitted to
it), ``--road-class`` is its deprecated spelling.
"""

from __future__ import annotations

import sys

from suspension_optimizer.problem import MAX_CANDIDATES, SETTINGS

from ..arguments import (add_json_option, add_road_option, add_setting_options, add_vehicle_option,
                         settings_from_args, vehicle_from_args, vehicle_label)
from ..jsonio import table

DESIGNS = ('reference', 'quarter_car', 'optimum')


def problem_settings(args) -> dict:
    """The optimiser settings of the command line: the table's options, and the design road."""
    settings = settings_from_args(args, SETTINGS)
    if 'road_gd_n0' not in settings:
        if args.road.kind == 'iso':
            settings['road_class'] = args.road.what
        else:
            from road_profile.analysis import analyse_road_file
            fit = analyse_road_file(args.road.what)[1]
            settings.update(road_gd_n0=fit['Gd_n0'], road_w=settings.get('road_w', fit['w']))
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


def cmd_optimize(args) -> dict:
    from halfcar_model.vehicle import vehicle_yaml
    from suspension_optimizer.optimize import optimize
    from suspension_optimizer.problem import problem_from_settings
    vehicle = vehicle_from_args(args)
    problem = problem_from_settings(vehicle, problem_settings(args))
    result = optimize(problem, progress=_progress_printer(), sensitivity=args.sensitivity,
                      speed_sweep=args.speed_sweep)
    if args.write_vehicle:
        best = vehicle.replace(**result['optimum'].parameters)
        header = (f'Optimised by ridecomfort optimize: alpha {problem.alpha}, {problem.speed_kmh:g} km/h, '
                  f'road {problem.road_label or problem.road.gd_n0}, objective {result["optimum"].objective:.4f} '
                  f'(reference 1).\nBased on {vehicle_label(args)}; SI units, axle values.')
        with open(args.write_vehicle, 'w', encoding='utf-8') as out:
            out.write(vehicle_yaml(best, header))
        result['vehicle_file'] = args.write_vehicle
    return result


def render_designs(result) -> str:
    """The three designs side by side (parameters, objective, metrics, axles, feasibility)."""
    rows = []
    for key, unit in (('front_suspension_stiffness', 'N/m'), ('rear_suspension_stiffness', 'N/m'),
                      ('front_suspension_damping', 'N s/m'), ('rear_suspension_damping', 'N s/m')):
        rows.append([f'{key} [{unit}]'] + [f'{result[n]["parameters"][key]:.1f}' for n in DESIGNS])
    rows.append(['objective F'] + [f'{result[n]["objective"]:.4f}' for n in DESIGNS])
    for key, label in (('seat_aw', 'seat a_w [m/s^2]'), ('front_rdl_rms', 'front RDL rms'),
                       ('rear_rdl_rms', 'rear RDL rms'), ('front_deflection_rms', 'front deflection rms [m]'),
                       ('rear_deflection_rms', 'rear deflection rms [m]')):
        rows.append([label] + [f'{result[n]["metrics"][key]:.4f}' for n in DESIGNS])
    for side in ('front', 'rear'):
        rows.append([f'{side} f [Hz] / zeta'] + [
            f'{result[n]["metrics"]["axles"][side]["natural_frequency_hz"]:.3f} / '
            f'{result[n]["metrics"]["axles"][side]["damping_ratio"]:.3f}' for n in DESIGNS])
    rows.append(['feasible'] + [str(result[n]['feasible']) for n in DESIGNS])
    return table(('',) + DESIGNS, rows)


def render_sensitivity(s: dict) -> list[str]:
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


def render_optimize(result) -> str:
    lines = [render_designs(result), f'\n{result["evaluations"]:,} evaluations in {result["elapsed_s"]:.2f} s']
    if 'infeasible' in result:
        lines.append('INFEASIBLE: ' + result['infeasible'])
    if 'sensitivity' in result:
        lines += render_sensitivity(result['sensitivity'])
    if 'speed_sweep' in result:
        lines += render_speed_sweep(result['speed_sweep'])
    if 'vehicle_file' in result:
        lines.append(f'optimum written to {result["vehicle_file"]}')
    return '\n'.join(lines)


def register(sub):
    p = sub.add_parser('optimize', help='optimise front/rear suspension stiffness and damping',
                       description=f'Grid sweep (grid^4 candidates, at most {MAX_CANDIDATES:,}) plus SLSQP '
                                   'refinement of k_f, k_r, c_f, c_r on the half car; the quarter-car route for '
                                   'comparison. On a terminal it shows progress and the time left.')
    add_vehicle_option(p)
    add_road_option(p, 'iso:C')
    add_setting_options(p, SETTINGS)
    p.add_argument('--write-vehicle', metavar='OUT.yaml', help='write a vehicle file with the optimum')
    p.add_argument('--sensitivity', action='store_true', help='add the sensitivity maps (Figures 6-7)')
    p.add_argument('--speed-sweep', action='store_true', help='add the 5-40 km/h speed sweep (Table 3, Figure 15)')
    add_json_option(p)
    p.set_defaults(func=cmd_optimize, render=render_optimize)

