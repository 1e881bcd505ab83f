"""``ridecomfort validate``: a recorded drive against the model over the measured and an ISO road.

Over the measured road (MR) and over an ISO 8608 road of its class (SR), per channel (seat, and
the body above each axle when the bag has those IMUs). The work is :mod:`ride_analysis.validation`.
"""

from __future__ import annotations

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
    seed,
    vehicle_label,
)
from ..jsonio import fmt, table
from . import VERBS


def cmd_validate(args) -> dict:
    """Return the drives' validation against the model (MR and SR) with the verb's own keys."""
    from ride_analysis.measured_drive import load_road, read_drive
    from ride_analysis.validation import validate

    vehicle, notes = linear_vehicle_from_args(args, 'validate')
    road = load_road(args.road, processing_from_args(args))
    drives = [read_drive(path, speed) for path, speed in drives_from_args(args)]
    result = validate(
        vehicle,
        args.road,
        drives,
        road=road,
        seed=args.seed,
        band=args.band,
        tolerance_db=args.tolerance_db,
    )
    return {**result.as_dict(), 'warnings': notes + result.warnings, 'vehicle': vehicle_label(args)}


def _pct(x) -> str:
    return 'n/a' if x is None else f'{100 * x:+.1f} %'


def _runs(runs) -> str:
    if not runs:
        return '-'
    return ', '.join(
        f'{r["lo_hz"]:.3g}-{r["hi_hz"]:.3g} Hz ({r["worst_db"]:+.1f} dB)' for r in runs
    )


def render_validate(result) -> str:
    """Render per drive the channels' a_w and RMS (m/s^2) with errors, then a_w against speed."""
    lines = []
    for d in result['drives']:
        start = d['start']
        where = (
            f', starts {start["start_offset_m"]:.2f} m into the profile (correlation '
            f'{start["correlation"]:.3f})'
            if start
            else ''
        )
        sr = d['sr_road']['source'] if d['sr_road'] else 'none'
        lines.append(
            f'{d["bag"]}: {d["duration_s"]:.1f} s at {d["fs_hz"]:g} Hz, {d["speed_kmh"]:.4g} km/h '
            f'({d["speed_source"]}){where}; SR = {sr}'
        )
        rows = []
        for name, c in d['channels'].items():
            for key, label in (('aw', 'a_w'), ('rms', 'rms')):
                row = [f'{name} {label} [m/s^2]', fmt(c['test'][key], '.4f')]
                for model in ('mr', 'sr'):
                    m = c[model]
                    row += (
                        ['n/a', ''] if m is None else [fmt(m[key], '.4f'), _pct(m[f'{key}_error'])]
                    )
                rows.append(row)
        lines.append(table(('channel', 'test', 'MR', 'MR err', 'SR', 'SR err'), rows))
        for name, c in d['channels'].items():
            for model in ('mr', 'sr'):
                if c['model_over'][model] is None:
                    continue
                lines.append(
                    f'  {name} {model.upper()} over-predicts: {_runs(c["model_over"][model])}; '
                    f'under-predicts: {_runs(c["model_under"][model])}'
                )
        lines.append('')
    s = result['speed_table']
    if len(s['speeds_kmh']) > 1:
        rows = [
            [f'{v:.4g}', fmt(t, '.4f'), fmt(m, '.4f'), _pct(me), fmt(r, '.4f'), _pct(re)]
            for v, t, m, me, r, re in zip(
                s['speeds_kmh'], s['test'], s['mr'], s['mr_error'], s['sr'], s['sr_error']
            )
        ]
        lines.append('Seat a_w against speed (Figure 15 b)')
        lines.append(table(('v [km/h]', 'test', 'MR', 'MR err', 'SR', 'SR err'), rows))
    lines += [f'warning: {w}' for w in result['warnings']]
    return '\n'.join(lines).rstrip()


def register(sub):
    """Add ``ridecomfort validate`` (a recorded drive against the model) to ``sub``."""
    p = sub.add_parser(
        'validate',
        help=VERBS['validate'],
        description='Reads the drive (seat IMU, body IMUs when present, the speed from '
        '/vehicle/state or '
        '--speed-kmh), finds where it starts on the measured road by cross-correlation, simulates '
        'the vehicle over that road (MR) and over a synthetic road of its ISO 8608 class (SR), '
        'and '
        'reports per channel a_w and RMS of test, MR and SR with their errors, the Welch PSDs '
        'over '
        'the band, the coherence of MR with the test and the third-octave bands where the model '
        'over- or under-predicts. Several bags (--bags) give the a_w-against-speed table (Figure '
        '15 b). --road iso:CLASS: no MR, SR only.',
    )
    add_drive_options(p)
    add_road_option(p, None, required=True, deprecated=())
    add_vehicle_option(p)
    p.add_argument(
        '--seed', type=seed, default=0, help='seed of the synthetic road (SR) (default 0)'
    )
    p.add_argument(
        '--band',
        type=band,
        default=(0.5, 80.0),
        metavar='LO,HI',
        help='PSD band, Hz (default 0.5,80: the W_k band)',
    )
    p.add_argument(
        '--tolerance-db',
        type=number('the tolerance', 'dB', minimum=0.0, strict=True, maximum=40.0),
        default=1.0,
        metavar='DB',
        help='report bands where the model is off by more (default 1 dB)',
    )
    add_processing_options(p)
    add_json_option(p)
    p.set_defaults(func=cmd_validate, render=render_validate)
