"""``ridecomfort evaluate``: ISO 2631-1 evaluation of an acceleration CSV.

The numerical modules are imported when the command runs: every ``ridecomfort`` command loads
this registration, and scipy.signal alone takes most of a second to import.

A record with tyre-load columns, ``front_tire_force_N`` / ``rear_tire_force_N`` (the total
vertical tyre load per axle, N, as the nonlinear ``simulate --out`` writes it or wheel-force
transducers measure it), optionally ``<axle>_stop_force_N`` (N, bump < 0, rebound > 0) and
``<axle>_rdl``, also gets the ride-safety events per axle under ``safety``
(:func:`comfort_eval.events.axle_safety`: lift-off fraction and events, minimum tyre load, stop
contact, peak stop force, RDL).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from ride_common.constants import AXLES, GRAVITY

from . import VERBS
from ..arguments import add_json_option, add_seat_options, number, seat_options_from_args, shown
from ..jsonio import fmt, table

DEFAULT_COLUMN = 'accel_m_s2'
#: Columns of the ride-safety events, per axle: signal name (comfort_eval.events) -> column.
SAFETY_COLUMNS = {axle: {'tire_force': f'{axle}_tire_force_N',
                         'stop_force': f'{axle}_stop_force_N', 'rdl': f'{axle}_rdl'}
                  for axle in AXLES}


def _safety_columns(names: list[str]) -> dict[str, str]:
    """signal (``front_tire_force``, ...) -> column, for the axles with a tyre-force column."""
    return {f'{axle}_{signal}': column for axle, cols in SAFETY_COLUMNS.items()
            if cols['tire_force'] in names for signal, column in cols.items() if column in names}


def _safety(record, columns: dict[str, str]) -> dict:
    from comfort_eval.events import axle_safety, event_statistics
    axles = tuple(a for a in SAFETY_COLUMNS if f'{a}_tire_force' in columns)
    signals = {s: record.columns[c] for s, c in columns.items()}
    stats = event_statistics(signals, record.fs, axles=axles)
    return {'columns': dict(columns),
            **{axle: axle_safety(r, f'{axle}_stop_force' in columns) for axle, r in stats.items()}}


def axis_factors(text: str) -> dict[str, float]:
    """Parse ``'kx,ky,kz'`` (argparse type)."""
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) and 0 < v <= 100 for v in values):
        raise argparse.ArgumentTypeError(f'expected three finite factors 0 < k <= 100, "kx,ky,kz", got {shown(text)}')
    return dict(zip('xyz', values))


def columns_option(text: str) -> list[str]:
    """``'TIME,X,Y,Z'`` or ``'TIME,A'``: the time column and the acceleration column(s), by
    header name or 1-based number (argparse type)."""
    names = [n.strip() for n in text.split(',')]
    if len(names) not in (2, 4) or not all(names):
        raise argparse.ArgumentTypeError(f'expected TIME,X,Y,Z or TIME,COLUMN (names or numbers), got {shown(text)}')
    return names


def cmd_evaluate(args) -> dict:
    from comfort_eval import evaluator as streaming, metrics
    from comfort_eval.orientation import find_vertical
    from comfort_eval.recording import ride_summaries
    from comfort_eval.timeseries import axis_columns, header_columns, read_csv
    from comfort_eval.weighting import weighting_parameters

    names = header_columns(args.file)
    safety = _safety_columns(names)
    seat = seat_options_from_args(args)
    time = None
    if args.columns:
        if args.column:
            raise ValueError('give --column or --columns, not both')
        time, chosen = args.columns[0], args.columns[1:]
        chosen = [names[int(c) - 1] if c.isdigit() and 1 <= int(c) <= len(names) else c for c in chosen]
        axes, unit = (dict(zip('xyz', chosen)), None) if len(chosen) == 3 else ({}, None)
        column = chosen[0] if len(chosen) == 1 else None
    else:
        axes, unit = ({}, None) if args.column or DEFAULT_COLUMN in names else axis_columns(names)
        column = args.column
    units = seat['units'] or unit or 'm/s2'
    read = {'time': time, 'time_unit': args.time_unit, 'sample_rate': args.sample_rate}
    notes = []
    if unit == 'g' and not seat['units']:
        notes.append(f'{args.file}: the header says the accelerations are in g: converted with '
                     f'{GRAVITY:g} m/s^2 (--units m/s2 to read them as m/s^2)')
    scale = GRAVITY if units == 'g' else 1.0
    if axes:
        if args.weighting:
            raise ValueError('--weighting applies to one column; x/y/z records use Wd, Wd, Wk')
        record = read_csv(args.file, list(dict.fromkeys([*axes.values(), *safety.values()])), **read)
        acc = scale * np.column_stack([record.columns[c] for c in axes.values()])
        vertical = find_vertical(acc, seat['vertical'], seat['mounting_rpy'], units=units, what=args.file)
        factors = args.axis_factors or metrics.SEATED_FACTORS

        def evaluate_ride(ride):
            idx = [list(record.columns).index(c) for c in axes.values()]
            x = scale * ride.values[:, idx] @ vertical.rotation.T
            return streaming.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, ride.fs, factors).as_dict()

        x = acc @ vertical.rotation.T
        result = streaming.evaluate_axes({a: x[:, i] for i, a in enumerate('xyz')}, record.fs, factors).as_dict()
        result['columns'] = axes
        result['vertical'] = vertical.as_dict()
        notes += list(vertical.warnings)
    else:
        if args.axis_factors:
            raise ValueError('--axis-factors applies to x/y/z records (the vibration total value), not to '
                             'one column')
        if seat['vertical'] != 'auto':
            raise ValueError('--vertical and --mounting-rpy apply to x/y/z records, not to one column')
        column = column or DEFAULT_COLUMN
        if column not in names:
            raise ValueError(f'{args.file}: no column {column} (found: {", ".join(names)}); name one with '
                             f'--column, or give x/y/z columns')
        weighting = weighting_parameters(args.weighting or 'Wk').name      # refuse a bad name first
        record = read_csv(args.file, list(dict.fromkeys([column, *safety.values()])), **read)
        signal = scale * record.columns[column]

        def evaluate_ride(ride):
            return streaming.evaluate(scale * ride.values[:, list(record.columns).index(column)], ride.fs,
                                      weighting).as_dict()

        result = streaming.evaluate(signal, record.fs, weighting).as_dict()
        if result['weighting'] == 'Wk':
            result['aw_paper'] = metrics.aw_paper_from_signal(signal, record.fs)
        result['column'] = column
    result['file'] = args.file
    result['t0_s'] = record.t0
    result['units'] = units
    result['time_column'], result['time_unit'] = record.time_column, record.time_unit
    result['stamps'] = record.stamps
    origin = record.stamps['first_s'] - record.record.ride.stamps['first_s']
    result['rides'] = ride_summaries(record.record, evaluate_ride, result, origin)
    result['warnings'] = record.notes + notes + result['warnings']
    if safety:
        result['safety'] = _safety(record, safety)
    return result


def render_evaluate(r) -> str:
    rows = [('a_w' + (' (total value)' if 'axes' in r else ''), fmt(r['aw'], '.4f'), 'm/s^2'),
            ('MTVV', fmt(r['mtvv'], '.4f'), 'm/s^2'), ('VDV', fmt(r['vdv'], '.4f'), 'm/s^1.75'),
            ('crest factor', fmt(r['crest_factor'], '.2f'), '')]
    if 'axes' in r:
        rows += [(f'  {axis}: a_w ({a["weighting"]}, k = {r["axis_factors"][axis]:g})', fmt(a['aw'], '.4f'), 'm/s^2')
                 for axis, a in r['axes'].items()]
    else:
        rows += [('MTVV / a_w', fmt(r['mtvv_ratio'], '.3f'), 'limit 1.5'),
                 ('VDV / (a_w T^1/4)', fmt(r['vdv_ratio'], '.3f'), 'limit 1.75')]
        if 'aw_paper' in r:
            rows.append(("a_w, the paper's basic method", fmt(r['aw_paper'], '.4f'), 'm/s^2'))
    rows.append(('comfort (Annex C)', ' / '.join(r['comfort']) or '-', ''))
    for axle, e in ((a, r['safety'][a]) for a in SAFETY_COLUMNS if a in r.get('safety', {})):
        rows += [(f'{axle} lift-off: time / events', f'{100 * e["lift_off_fraction"]:.2f} / '
                  f'{e["lift_off_events"]}', '% / count'),
                 (f'{axle} min tyre load', f'{e["min_tire_load_N"]:.1f}', 'N')]
        if e['max_stop_force_N'] is not None:
            rows.append((f'{axle} bump stop: time / max stop force',
                         f'{100 * e["bump_stop_fraction"]:.2f} / {e["max_stop_force_N"]:.1f}',
                         '% / N'))
    what = f'{r.get("column") or ", ".join(r["columns"].values())} of {r["file"]}'
    head = f'{what}: {r["samples"]} samples at {r["fs_hz"]:g} Hz ({r["duration_s"]:.2f} s)'
    return '\n'.join([head, table(('ISO 2631-1', 'value', 'unit'), rows, 'lrl')]
                     + [f'warning: {w}' for w in r['warnings']])


def register(sub):
    p = sub.add_parser('evaluate', help=VERBS['evaluate'],
                       description='a_w, MTVV, VDV, crest factor and the Annex C comfort reactions of an '
                                   'acceleration record: a CSV with header time_s,accel_m_s2 (or --column '
                                   'NAME), or x/y/z columns for the vibration total value (the vertical found '
                                   'from the record\'s gravity). Loggers\' and phones\' CSVs as they come: '
                                   'their own header and separator, time in s or ms, irregular stamps '
                                   'resampled (see docs/real_recordings.md).')
    p.add_argument('file', metavar='FILE', help='CSV acceleration record, m/s^2 (gravity may be included)')
    p.add_argument('--column', metavar='NAME', help=f'the acceleration column to evaluate (default {DEFAULT_COLUMN})')
    p.add_argument('--weighting', metavar='NAME', help='frequency weighting of the column: Wk (default), Wd, We, Wf')
    p.add_argument('--axis-factors', type=axis_factors, metavar='KX,KY,KZ',
                   help='multiplying factors of an x/y/z record (default 1.4,1.4,1: seated)')
    p.add_argument('--columns', type=columns_option, metavar='TIME,X,Y,Z',
                   help='the time column and the x, y, z (or one) acceleration columns, by header name or '
                        'number (default: found by name: time_s, seconds_elapsed, "Time (s)", x/ax/accel_x, '
                        '"Acceleration x (m/s^2)" ...)')
    p.add_argument('--time-unit', choices=('auto', 's', 'ms', 'us', 'ns'), default='auto',
                   help='unit of the time column (default: from its name, else from its steps)')
    p.add_argument('--sample-rate', type=number('the sample rate', 'Hz', minimum=0.0, strict=True, maximum=1e6),
                   metavar='HZ', help='the time column counts samples at HZ (or, with no time column, each row '
                                      'is one sample)')
    add_seat_options(p, bags=False)
    add_json_option(p)
    p.set_defaults(func=cmd_evaluate, render=render_evaluate)
