"""The report's validation section (``ridecomfort report --validate-bag PATH ...``).

Each recorded drive is compared with the model by :func:`ride_analysis.validation.validate` (what
``ridecomfort validate`` prints): the measured road (MR) is the report's ``--road FILE``, or the
shipped measured road beside an ``iso:`` road; the synthetic road (SR) is of the MR's ISO 8608
class. The section adds a table per drive (a_w and RMS of test, MR, SR per channel), the a_w
against speed (the paper's Figure 15 b), a PSD overlay figure per channel (test, MR, SR; one
panel per drive) and the speed curve. The hooks in :mod:`.compute`, :mod:`.figures`,
:mod:`.document`, :mod:`.build` and :mod:`ridecomfort.commands.report` are one call each.

Nothing heavy at import: :mod:`ridecomfort.commands.report` imports this module to register the
options.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from .formatting import fmt, num

#: The report's figure files of this section (stale ones of an earlier run are removed).
FIGURE_PREFIX = 'validation_'
CHANNEL_LABELS = {
    'seat': 'seat',
    'front_body': 'body above the front axle',
    'rear_body': 'body above the rear axle',
}
COLORS = {'test': '#222222', 'mr': '#CC79A7', 'sr': '#009E73'}
MAX_PANELS = 4


# -- command line ---------------------------------------------------------------------------------


def add_options(p):
    """``--validate-bag PATH`` (repeatable) and ``--validate-speeds-kmh V1,...``."""
    from ..arguments import speeds_kmh

    p.add_argument(
        '--validate-bag',
        action='append',
        metavar='PATH',
        dest='validate_bags',
        help='a drive to validate the model against (as ridecomfort validate: test against the '
        "measured road MR, the report's --road FILE or the shipped road, and an ISO road SR); "
        'repeatable; adds a PSD figure per channel and the a_w-against-speed curve',
    )
    p.add_argument(
        '--validate-speeds-kmh',
        type=speeds_kmh,
        metavar='V1,V2,...',
        help='the speeds of the --validate-bag drives in order, km/h (default: from the bags)',
    )


def check_inputs(args):
    """Refuse missing validation bags and speeds that do not match, before any computation."""
    bags = getattr(args, 'validate_bags', None) or []
    for path in bags:
        if not os.path.exists(path):
            raise ValueError(
                f'--validate-bag {path}: no such bag (directory, metadata.yaml or .mcap)'
            )
    speeds = getattr(args, 'validate_speeds_kmh', None)
    if speeds is not None and len(speeds) != len(bags):
        raise ValueError(
            f'--validate-speeds-kmh has {len(speeds)} speeds for {len(bags)} --validate-bag drives'
        )


def argv(args) -> list[str]:
    """Return this section's options for the report's canonical command line."""
    out = []
    for path in getattr(args, 'validate_bags', None) or []:
        out += ['--validate-bag', path]
    if getattr(args, 'validate_speeds_kmh', None):
        out += ['--validate-speeds-kmh', ','.join(f'{v:g}' for v in args.validate_speeds_kmh)]
    return out


# -- numbers --------------------------------------------------------------------------------------


def compute(run):
    """``run.data['validation']``: the ``ridecomfort validate`` result of the report's drives."""
    from ride_analysis.measured_drive import read_drive
    from ride_analysis.validation import validate
    from road_profile.measured import default_measured_road
    from road_profile.roads import parse_road, profile_road

    args = run.args
    bags = list(args.validate_bags)
    speeds = args.validate_speeds_kmh or [None] * len(bags)
    source = args.road if run.kind == 'file' else parse_road(str(default_measured_road()))
    road = profile_road(source.what, force=args.force)
    drives = [read_drive(path, speed) for path, speed in zip(bags, speeds)]
    result = validate(run.vehicle, source, drives, road=road, seed=args.seed).as_dict()
    result['mr_note'] = (
        "the report's road"
        if run.kind == 'file'
        else "the shipped measured road (the report's road is synthetic)"
    )
    run.data['validation'] = result
    cmd = [
        'validate',
        '--bags',
        *bags,
        '--road',
        source.what,
        *run.vehicle_argv('reference'),
        '--seed',
        str(args.seed),
    ]
    if args.validate_speeds_kmh:
        cmd += ['--speeds-kmh', ','.join(num(v) for v in args.validate_speeds_kmh)]
    if args.force and run.kind == 'file':
        cmd.append('--force')
    run.command('validate', cmd + ['--json'])


# -- figures --------------------------------------------------------------------------------------


def draw(figures):
    """Draw the PSD overlay per channel and the speed curve into ``figures``.

    ``figures`` is a :class:`.figures.Figures`; this section's figures of an earlier run are
    removed first.
    """
    for stale in Path(figures.out).glob(f'{FIGURE_PREFIX}*.png'):
        stale.unlink()
    data = figures.data.get('validation')
    if not data:
        return
    drives = data['drives']
    for channel in [c for c in CHANNEL_LABELS if any(c in d['channels'] for d in drives)]:
        _draw_psd(figures, data, channel)
    if data['speed_table']['speeds_kmh']:
        _draw_speed(figures, data['speed_table'])


def _draw_psd(figures, data, channel: str) -> None:
    """Draw the PSD overlay of one channel: test, MR and SR, a panel per drive."""
    shown = [d for d in data['drives'] if channel in d['channels']][:MAX_PANELS]
    fig = figures.new(4.2 * len(shown) + 1.0, 4.6)
    axes = fig.subplots(1, len(shown), squeeze=False)[0]
    for ax, d in zip(axes, shown):
        c = d['channels'][channel]
        psd = c['psd']
        for key, style, label in (
            ('test', '-', 'test (measured)'),
            ('mr', '-', 'model, measured road (MR)'),
            ('sr', '--', 'model, ISO road (SR)'),
        ):
            if psd.get(key) is None:
                continue
            aw = c[key]['aw']
            err = '' if key == 'test' else f', {100 * c[key]["aw_error"]:+.1f} %'
            ax.plot(
                psd['freq_hz'],
                psd[key],
                style,
                color=COLORS[key],
                linewidth=1.8 if key == 'test' else 1.4,
                label=f'{label}: a_w {aw:.3f}{err}',
            )
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlim(data['band_hz'][0], data['band_hz'][1])
        ax.grid(True, which='minor', alpha=0.12)
        ax.set_xlabel('frequency f [Hz]')
        ax.set_title(f'{Path(os.path.normpath(d["bag"])).name}, {d["speed_kmh"]:.3g} km/h')
        ax.legend(loc='lower left', fontsize=8)
    axes[0].set_ylabel('acceleration PSD [(m/s²)²/Hz]')
    fig.suptitle(f'Validation, {CHANNEL_LABELS[channel]}: test against the model (Welch PSD)')
    figures.save(
        fig,
        f'validation_{channel}',
        f'{FIGURE_PREFIX}psd_{channel}.png',
        f'PSD of the {CHANNEL_LABELS[channel]} acceleration: the recorded drive (test) '
        'against the model '
        'over the measured road (MR) and over an ISO 8608 road of its class (SR); a_w (W_k) '
        'and its '
        f'error in the legend.',
    )


def _draw_speed(figures, table) -> None:
    """Seat a_w against speed: test, MR and SR (the paper's Figure 15 b)."""
    fig = figures.new(8.5, 5.0)
    ax = fig.add_subplot()
    v = table['speeds_kmh']
    for key, style, marker, label in (
        ('test', 'none', 'o', 'test (measured)'),
        ('mr', '-', 's', 'model, measured road (MR)'),
        ('sr', '--', '^', 'model, ISO road (SR)'),
    ):
        y = [math.nan if x is None else x for x in table[key]]
        ax.plot(
            v, y, linestyle=style, marker=marker, color=COLORS[key], markersize=7, label=label
        )
    ax.set_xlabel('speed [km/h]')
    ax.set_ylabel('seat a_w (W_k) [m/s²]')
    ax.set_ylim(bottom=0)
    ax.set_xlim(0, max(v) * 1.1)
    ax.legend(loc='lower right')
    ax.set_title('Seat a_w against speed: test, MR and SR (paper Fig. 15 b)')
    figures.save(
        fig,
        'validation_speed',
        f'{FIGURE_PREFIX}speed.png',
        'Seat a_w against speed of the recorded drives (test) and of the model over the '
        'measured road '
        '(MR) and an ISO 8608 road of its class (SR) (paper Fig. 15 b).',
    )


def _runs(runs) -> str:
    return ', '.join(
        f'{r["lo_hz"]:.3g}–{r["hi_hz"]:.3g} Hz ({r["worst_db"]:+.1f} dB)' for r in runs
    )


# -- document -------------------------------------------------------------------------------------


def section(d, run, made):
    """Add the section's blocks to the document ``d`` (a :class:`.document.Document`), if drives were validated."""
    data = run.data.get('validation')
    if not data:
        return

    d.h(2, '8b. Validation against recorded drives (test, MR, SR)')
    mr = data['road']['mr'] or {}
    d.p(
        'Each drive compared by `ridecomfort validate` with the vehicle simulated over the '
        'measured road (MR: '
        f'{data["mr_note"]}, `{Path(str(mr.get("source", ""))).name}`, class '
        f'{mr.get("iso_class_w2", "?")}) at the '
        "drive's speed, read where the drive starts on the profile (cross-correlation), and over "
        'a synthetic '
        f'road of its ISO 8608 class (SR). Errors are model / test − 1; PSDs by Welch over '
        f'{data["band_hz"][0]:g}–{data["band_hz"][1]:g} Hz; bands beyond '
        f'±{data["tolerance_db"]:g} dB are listed.'
    )
    rows = _aw_rows(data)
    d.table(
        'validation',
        'a_w (W_k) of the recorded drives against the model',
        [
            'drive',
            'v [km/h]',
            'channel',
            'test [m/s²]',
            'MR [m/s²]',
            'MR error',
            'SR [m/s²]',
            'SR error',
        ],
        rows,
    )
    s = data['speed_table']
    d.table(
        'validation_speed',
        'Seat a_w against speed (paper Fig. 15 b)',
        ['v [km/h]', 'test [m/s²]', 'MR [m/s²]', 'SR [m/s²]'],
        [
            [f'{v:.3g}', fmt(t, '.4f'), fmt(m, '.4f'), fmt(r, '.4f')]
            for v, t, m, r in zip(s['speeds_kmh'], s['test'], s['mr'], s['sr'])
        ],
    )
    notes = _band_notes(data)
    if notes:
        d.p('Bands where the model over- or under-predicts the test:')
        d.ul(notes)
    for w in data['warnings']:
        d.p(f'Warning: {w}')
    for key in [k for k in made if k.startswith('validation_') and k != 'validation_speed'] + [
        'validation_speed'
    ]:
        d.figure(made, key)
    d.p('Reproduce with:')
    d.code(run.data['commands']['validate'])


def _aw_rows(data) -> list[list[str]]:
    """Return the a_w table's rows: one per drive and channel (test, MR and SR with their errors)."""
    rows = []
    for drive in data['drives']:
        name = Path(os.path.normpath(drive['bag'])).name
        for channel, c in drive['channels'].items():
            row = [
                name,
                f'{drive["speed_kmh"]:.3g}',
                CHANNEL_LABELS[channel],
                fmt(c['test']['aw'], '.4f'),
            ]
            for key in ('mr', 'sr'):
                m = c[key]
                row += (
                    ['–', '–']
                    if m is None
                    else [fmt(m['aw'], '.4f'), f'{100 * m["aw_error"]:+.1f} %']
                )
            rows.append(row)
    return rows


def _band_notes(data) -> list[str]:
    """Per drive, channel and road: the bands where the model over- or under-predicts."""
    notes = []
    for drive in data['drives']:
        for channel, c in drive['channels'].items():
            for key in ('mr', 'sr'):
                runs = c['model_over'][key], c['model_under'][key]
                if runs[0] is None:
                    continue
                text = '; '.join(
                    f'{kind} {_runs(rr)}'
                    for kind, rr in (('over', runs[0]), ('under', runs[1]))
                    if rr
                )
                if text:
                    notes.append(
                        f'{Path(os.path.normpath(drive["bag"])).name}, {CHANNEL_LABELS[channel]}, '
                        f'{key.upper()} predicts {text}'
                    )
    return notes
