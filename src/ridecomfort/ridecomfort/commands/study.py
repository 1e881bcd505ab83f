"""``ridecomfort study SPEC.yaml --out DIR``: a design study as Dask tasks.

The cells are vehicles x roads x speeds x designs, run on a local or an existing cluster
(:mod:`ride_analysis.study`).
"""

from __future__ import annotations

from pathlib import Path
import shlex
import sys
from typing import TYPE_CHECKING

from ..arguments import add_cluster_options, add_json_option
from ..jsonio import table
from . import VERBS

if TYPE_CHECKING:
    from ride_analysis.study.run import StudyResult


def command_line(args) -> str:
    """Return the shell command line that reruns this study (kept in its results)."""
    parts = ['ridecomfort', 'study', args.spec, '--out', args.out]
    if args.scheduler:
        parts += ['--scheduler', args.scheduler]
    if args.workers:
        parts += ['--workers', str(args.workers)]
    if args.resume:
        parts.append('--resume')
    if args.no_figures:
        parts.append('--no-figures')
    return shlex.join(parts)


def cmd_study(args) -> StudyResult:
    """Run the study of ``SPEC.yaml`` into ``--out`` and return its summary.

    Failed tasks become one error line; the finished ones stay for ``--resume``.
    """
    from ride_analysis.study.run import run_study
    from ride_analysis.study.spec import load_spec
    spec = load_spec(args.spec)
    try:
        return run_study(spec, args.out, args.scheduler, args.workers, args.resume,
                         progress=sys.stderr.isatty(), command=command_line(args),
                         figures=not args.no_figures)
    except RuntimeError as exc:     # failed tasks: one line; the finished ones kept for --resume
        raise ValueError(*exc.args) from None


#: Most rows of the human table; a larger study shows each road and design over its vehicles.
MAX_ROWS = 40


def _short(road: str) -> str:
    return road if road.lower().startswith('iso:') else Path(road).name


def render_study(r: dict) -> str:
    """Render the study's designs as a table (grouped per road and design when large)."""
    s = r['spec']
    shape = ' x '.join(f'{len(s[k])} {k.removesuffix("_kmh")}'
                       for k in ('vehicles', 'roads', 'speeds_kmh', 'designs'))
    if r['method'] == 'time':
        shape += f' x {len(s["seeds"])} seeds'
    t = r['tasks']
    lines = [f'study {r["name"]} ({r["method"]} domain): {r["cells"]} cells ({shape}) on '
             f'{r["executor"]}, {r["elapsed_s"]:.1f} s; {t["computed"]} of {t["total"]} tasks '
             f'computed, {t["resumed"]} resumed', '']
    designs = r['designs']
    if len(designs) <= MAX_ROWS:
        rows = [(d['vehicle'], _short(d['road']), d['design'], f'{d["seat_aw_mean"]:.4f}',
                 f'{d["seat_aw_max"]:.4f}', f'{d["objective_mean"]:.4f}',
                 f'{d["feasible"]}/{d["cells"]}') for d in designs]
        head = ('vehicle', 'road', 'design', 'mean a_w [m/s^2]', 'max a_w', 'mean F', 'feasible')
        lines.append(table(head, rows, 'lllrrrr'))
    else:
        groups: dict[tuple[str, str], list[dict]] = {}
        for d in designs:
            groups.setdefault((d['road'], d['design']), []).append(d)
        rows = []
        for (road, design), ds in groups.items():
            best = min(ds, key=lambda d: d['seat_aw_mean'])
            aw = [d['seat_aw_mean'] for d in ds]
            rows.append((_short(road), design, len(ds), f'{min(aw):.4f}', f'{max(aw):.4f}',
                         best['vehicle'],
                         f'{sum(d["feasible"] for d in ds)}/{sum(d["cells"] for d in ds)}'))
        head = ('road', 'design', 'vehicles', 'mean a_w from', 'to [m/s^2]', 'lowest: vehicle',
                'feasible')
        lines.append(table(head, rows, 'llrrrll'))
    infeasible = [o for o in r['optimizations'] if o.get('infeasible')]
    if infeasible:
        lines.append(f'\n{len(infeasible)} optimisation(s) found no feasible design, e.g. '
                     f'{infeasible[0]["vehicle"]} on {_short(infeasible[0]["road"])}: '
                     f'{infeasible[0]["infeasible"]}')
    f = r['files']
    lines.append(f'\nwritten to {r["out"]}: {f["parquet"]}, {f["csv"]}, {f["json"]}, '
                 f'{len(f["figures"])} figures')
    return '\n'.join(lines)


def register(sub):
    """Add ``ridecomfort study`` (a design study on a Dask cluster) to ``sub``."""
    p = sub.add_parser(
        'study', help=VERBS['study'],
        description='Runs the cells of SPEC.yaml (vehicles, or a base vehicle with parameter '
                    'variations; roads iso:A..H or profile files; speeds; designs reference, '
                    'quarter_car, optimum, reoptimize; method frequency, or time with seeds; see '
                    'config/study_example.yaml) as Dask tasks, batched per vehicle, and writes '
                    'DIR/study.parquet, study.csv, study.json, the figures and the SPEC. Each '
                    'finished task is kept in DIR/parts: --resume computes only what is missing. '
                    'With --scheduler ADDRESS the workers must run this suite and see the SPEC\'s '
                    'profile files (the time domain reads them there).')
    p.add_argument('spec', metavar='SPEC.yaml',
                   help='the study (YAML; its paths are relative to its directory)')
    p.add_argument('--out', metavar='DIR', required=True, help='directory for the results')
    p.add_argument('--resume', action='store_true',
                   help='keep the tasks a previous run of this study finished in DIR; compute the '
                        'rest')
    p.add_argument('--no-figures', action='store_true', help='write the tables only')
    add_cluster_options(p)
    add_json_option(p)
    p.set_defaults(func=cmd_study, render=render_study)
