"""``ridecomfort report``: the parser and the handler.

Nothing heavy is imported here: every ``ridecomfort`` call loads this registration, and
matplotlib alone takes most of a second to import. The handler imports :mod:`.compute`,
:mod:`.figures` and :mod:`.document` when it runs.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
from typing import TypedDict

from comfort_eval.safety import ALLOWABLE_TRAVEL
from road_profile.iso8608 import ROAD_CLASSES
from road_profile.roads import DEFAULT_SEED
from suspension_optimizer.problem import DEFAULT_ALPHA, SETTING_BY_NAME, SWEEP_SPEEDS_KMH

from ..arguments import (
    add_json_option,
    add_road_option,
    add_vehicle_option,
    float_list,
    number,
    positive,
    ride_rate,
    seed,
    shown,
    speed_kmh,
)
from ..report import drive_validation
from . import VERBS

#: Speeds of the speed sweep (Table 3, Figure 15) when none are given, km/h.
DEFAULT_SPEEDS_KMH = SWEEP_SPEEDS_KMH
DEFAULT_GRID = 12
DEFAULT_FS = 1000.0


class _Quick(TypedDict):
    grid: int
    speeds: tuple[float, ...]
    duration_s: float


#: What --quick sets (unless the option is given explicitly).
QUICK: _Quick = {'grid': 6, 'speeds': (10.0, 20.0, 30.0, 40.0), 'duration_s': 20.0}

_LABEL = re.compile(r'^[A-Za-z0-9_.+-]{1,40}$')


def bag_spec(text: str) -> tuple[str | None, str]:
    """Parse ``LABEL=PATH`` or ``PATH`` into (label or None, path) (argparse type).

    A ``=`` counts as a label separator only when what precedes it is a plain label (no path
    separator).
    """
    if '=' in text:
        label, path = text.split('=', 1)
        if _LABEL.match(label) and path:
            return label, path
    if not text:
        raise argparse.ArgumentTypeError('a bag is PATH or LABEL=PATH')
    return None, text


#: Most speeds of the report's speed sweep (each is a frequency- and two time-domain rides).
MAX_SPEEDS = 100


def speed_list(text: str) -> list[float]:
    """Parse ``--speeds`` into speeds in km/h, each one a valid ``--speed-kmh`` (argparse type)."""
    values = float_list(text)
    if len(values) > MAX_SPEEDS:
        raise argparse.ArgumentTypeError(f'at most {MAX_SPEEDS} speeds, got {len(values)}')
    for v in values:
        speed_kmh(repr(v))
    return values


def design_class(text: str) -> str:
    """Parse ``--design-class`` into an ISO 8608 class letter, A to H (argparse type)."""
    name = text.strip().upper()
    if name not in ROAD_CLASSES:
        raise argparse.ArgumentTypeError(f'unknown ISO 8608 class {shown(text)} (use A ... H)')
    return name


def bag_labels(specs) -> list[tuple[str, str]]:
    """Return (label, path) per bag, labels unique: the given one, else the bag's directory or file name."""
    out, seen = [], set()
    for label, path in specs or ():
        base = label or Path(os.path.normpath(path)).name or 'bag'
        name, i = base, 2
        while name in seen:
            name, i = f'{base}_{i}', i + 1
        seen.add(name)
        out.append((name, path))
    return out


def check_inputs(args) -> Path:
    """Refuse bad input before any computation and return the output directory (created).

    Bad input is a missing road file or bag, or an ``--out`` that cannot be written.
    """
    kind, what = args.road.kind, args.road.what
    if kind == 'file' and not os.path.isfile(what):
        raise ValueError(f'--road {what}: no such file')
    for label, path in args.bags:
        if not os.path.exists(path):
            raise ValueError(f'--bag {path}: no such bag (directory, metadata.yaml or .mcap)')
    drive_validation.check_inputs(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f'--out {out}: exists and is not a directory')
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / '.report-write-test'
        probe.write_text('', encoding='utf-8')
        probe.unlink()
    except OSError as exc:
        raise ValueError(f'--out {out}: cannot write there ({exc.strerror or exc})') from None
    return out


def resolve_options(args):
    """Fill the defaults (and what --quick changes) into ``args``."""
    quick = args.quick
    if args.grid is None:
        args.grid = QUICK['grid'] if quick else DEFAULT_GRID
    if args.speeds is None:
        args.speeds = list(QUICK['speeds'] if quick else DEFAULT_SPEEDS_KMH)
    if args.duration_s is None and quick:
        args.duration_s = QUICK['duration_s']
    args.bags = bag_labels(args.bag)
    return args


def cmd_report(args) -> dict:
    """Check the inputs, make the report's files in ``--out`` and return where they are."""
    resolve_options(args)
    out = check_inputs(args)
    from ..report.build import build_report  # matplotlib and the numerics: imported when used
    return build_report(args, out)


def render_report(result) -> str:
    """Render the files written and the three designs' seat a_w (m/s^2)."""
    lines = [f'report      {result["report_md"]}',
             f'html        {result["report_html"]}',
             f'numbers     {result["report_json"]}',
             f'figures     {len(result["figures"])} in {result["out"]}']
    s = result['summary']
    lines.append(f'seat a_w    reference {s["seat_aw"]["reference"]:.4f}, quarter car '
                 f'{s["seat_aw"]["quarter_car"]:.4f}, optimum {s["seat_aw"]["optimum"]:.4f} m/s^2 '
                 f'(frequency domain, {s["speed_kmh"]:g} km/h, {s["design_road"]})')
    for label, aw in s.get('bags_aw', {}).items():
        lines.append(f'bag {label:<8}a_w {aw:.4f} m/s^2')
    lines.append(f'made in {result["elapsed_s"]:.1f} s')
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort report`` (the paper's figures and tables in one command) to ``sub``."""
    p = sub.add_parser(
        'report', help=VERBS['report'],
        description='Runs the suite once (modes, road fit, optimize with sensitivity maps and speed sweep, '
                    'frequency responses, time-domain rides of the reference and the optimum, recorded bags) '
                    'and writes DIR/report.md (linking the PNG figures in DIR), DIR/report.html (the same, '
                    'figures embedded) and DIR/report.json (every number shown, and the ridecomfort commands '
                    'that reproduce the tables).')
    add_vehicle_option(p)
    add_road_option(p, 'iso:C', deprecated=())
    p.add_argument('--speed-kmh', type=speed_kmh, default=30.0, help='operating speed, km/h (default 30)')
    p.add_argument('--bag', action='append', type=bag_spec, metavar='[LABEL=]PATH',
                   help='a recorded drive to add (bag directory, metadata.yaml or .mcap); may be repeated, '
                        'e.g. --bag before=DIR1 --bag after=DIR2')
    drive_validation.add_options(p)
    p.add_argument('--out', required=True, metavar='DIR', help='output directory (created)')
    grid = SETTING_BY_NAME['grid']
    p.add_argument('--grid', type=number('the grid', minimum=grid.minimum, maximum=grid.maximum, integer=True),
                   metavar='N', help=f'optimiser grid points per design variable (default {DEFAULT_GRID})')
    p.add_argument('--speeds', type=speed_list, metavar='V1,V2,...',
                   help='speeds of the speed sweep, km/h (default 5,10,...,40)')
    p.add_argument('--duration-s', type=positive('the duration', 's', maximum=1e6), metavar='S',
                   help='length of the time histories, s (default 60 s on iso, the whole road for a file)')
    p.add_argument('--fs', type=ride_rate, default=DEFAULT_FS,
                   help=f'time-domain sample rate, Hz (default {DEFAULT_FS:g})')
    p.add_argument('--seed', type=seed, default=DEFAULT_SEED,
                   help=f'seed of the synthetic iso road of the time histories (default {DEFAULT_SEED})')
    p.add_argument('--design-class', type=design_class, metavar='CLASS',
                   help='ISO 8608 class the optimiser designs for (default: the class of iso:CLASS; '
                        'for a FILE, the spectrum fitted to it, G_d(n0) and w)')
    p.add_argument('--alpha', type=number('alpha', minimum=0.0, maximum=1.0), default=DEFAULT_ALPHA,
                   help=f'comfort weight of the objective (default {DEFAULT_ALPHA:g})')
    p.add_argument('--travel', type=positive('the allowable travel', 'm', maximum=1.0), default=ALLOWABLE_TRAVEL,
                   help=f'allowable suspension travel for 3 sigma, m (default {ALLOWABLE_TRAVEL:g})')
    p.add_argument('--force', action='store_true',
                   help='go on with a profile FILE that looks like mm read as m (a warning instead)')
    p.add_argument('--quick', action='store_true',
                   help=f'a fast draft: grid {QUICK["grid"]}, speeds '
                        f'{",".join(f"{v:g}" for v in QUICK["speeds"])}, {QUICK["duration_s"]:g} s rides '
                        '(explicit options win)')
    add_json_option(p)
    p.set_defaults(func=cmd_report, render=render_report)
