"""``ridecomfort evaluate``: ISO 2631-1 evaluation of an acceleration CSV.

The work, with the ride-safety events of a record with tyre-load columns, is
:func:`comfort_eval.csv_evaluation.evaluate_csv`.
"""

from __future__ import annotations

import argparse
import math

from comfort_eval.csv_evaluation import DEFAULT_COLUMN, SAFETY_COLUMNS

from ..arguments import add_json_option, add_seat_options, number, seat_options_from_args, shown
from ..jsonio import fmt, table
from . import VERBS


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
    """Parse ``'TIME,X,Y,Z'`` or ``'TIME,A'`` into column names (argparse type).

    The time column and the acceleration column(s), by header name or 1-based number.
    """
    names = [n.strip() for n in text.split(',')]
    if len(names) not in (2, 4) or not all(names):
        raise argparse.ArgumentTypeError(f'expected TIME,X,Y,Z or TIME,COLUMN (names or numbers), got {shown(text)}')
    return names


def cmd_evaluate(args) -> dict:
    """Return the ISO 2631-1 evaluation (and ride safety, where present) of the CSV record."""
    from comfort_eval.csv_evaluation import evaluate_csv
    seat = seat_options_from_args(args)
    return evaluate_csv(args.file, args.accel_column, args.columns, args.weighting, args.axis_factors,
                        seat['vertical'], seat['mounting_rpy'], seat['units'], args.time_unit, args.sample_rate)


def render_evaluate(r) -> str:
    """Render a_w, MTVV, VDV, the ratios and comfort as a table (m/s^2), then the warnings."""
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
    """Add ``ridecomfort evaluate`` (ISO 2631-1 evaluation of an acceleration CSV) to ``sub``."""
    p = sub.add_parser('evaluate', help=VERBS['evaluate'],
                       description='a_w, MTVV, VDV, crest factor and the Annex C comfort reactions of an '
                                   'acceleration record: a CSV with header time_s,accel_m_s2 (or --column '
                                   'NAME), or x/y/z columns for the vibration total value (the vertical found '
                                   'from the record\'s gravity). Loggers\' and phones\' CSVs as they come: '
                                   'their own header and separator, time in s or ms, irregular stamps '
                                   'resampled (see docs/real_recordings.md).')
    p.add_argument('file', metavar='FILE', help='CSV acceleration record, m/s^2 (gravity may be included)')
    p.add_argument('--column', dest='accel_column', metavar='NAME',
                   help=f'the acceleration column to evaluate (default {DEFAULT_COLUMN})')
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
