"""Build the report: compute, draw, write ``report.md``, ``report.html`` and ``report.json``."""

from __future__ import annotations

import json
import os
from pathlib import Path
import time

from ride_common.jsonable import to_jsonable

from .compute import ReportRun, command_line
from .designs import DESIGNS
from .formatting import num

#: Figure files this command writes; stale ones from an earlier run into the same DIR are removed.
FIGURE_FILES = ('axles.png', 'road_profile.png', 'road_psd_synthetic.png', 'road_psd_measured.png',
                'frequency_response.png', 'time_histories.png', 'sensitivity_stiffness.png',
                'sensitivity_damping.png', 'speed_sweep.png', 'road_vs_seat_psd.png', 'road_vs_seat_psd_zoom.png',
                'bag_time_histories.png', 'nonlinear_tire_load.png')


def canonical_argv(args) -> list[str]:
    """Return the ``ridecomfort report`` command line that makes this report, every option spelled out."""
    kind = args.road.kind
    argv = ['report']
    for path in args.vehicle or ():
        argv += ['--vehicle', path]
    if args.node != 'halfcar_model':
        argv += ['--node', args.node]
    argv += ['--road', args.road.text, '--speed-kmh', num(args.speed_kmh),
             '--grid', str(args.grid), '--speeds', ','.join(f'{v:g}' for v in args.speeds), '--fs', num(args.fs)]
    if kind == 'iso':
        argv += ['--seed', str(args.seed)]
    if args.duration_s is not None:
        argv += ['--duration-s', num(args.duration_s)]
    if args.design_class:
        argv += ['--design-class', args.design_class]
    argv += ['--alpha', num(args.alpha), '--travel', num(args.travel)]
    if args.force:
        argv.append('--force')
    for label, path in args.bags:
        argv += ['--bag', f'{label}={path}']
    from .drive_validation import argv as validation_argv
    return argv + validation_argv(args) + ['--out', str(args.out)]


def build_report(args, out: Path) -> dict:
    """Compute, draw and write the report into ``out``; return the files and the summary.

    Figures of an earlier run into the same directory are removed first; ``report.json`` holds
    every number shown.
    """
    t0 = time.perf_counter()
    args.argv = canonical_argv(args)
    run = ReportRun(args, out).run()
    from .beyond_linear import compute_nonlinear, draw_nonlinear, section_nonlinear
    compute_nonlinear(run)
    from ride_common.argument_error import spelled
    # the libraries' notes (e.g. of the bags) name the verb's flags, or the suite's for an argument it has none for
    run.data = spelled(run.data, getattr(args, 'argument_flags', {}))
    for name in FIGURE_FILES:
        stale = out / name
        if stale.exists():
            stale.unlink()
    from .figures import Figures
    t_fig = time.perf_counter()
    made = Figures(run, out).draw_all()
    made.update(draw_nonlinear(run, out))
    run.data['timing_s']['figures'] = time.perf_counter() - t_fig
    from .document import build_document
    doc = build_document(run, made)
    section_nonlinear(doc, run, made)
    md_path, html_path, json_path = out / 'report.md', out / 'report.html', out / 'report.json'
    md_path.write_text(doc.markdown(), encoding='utf-8')
    html_path.write_text(doc.html(out, 'Ride comfort report'), encoding='utf-8')
    elapsed = time.perf_counter() - t0
    figures = [{'key': key, 'file': filename, 'caption': caption} for key, (filename, caption) in made.items()]
    opt = run.data['optimize']
    summary = {
        'speed_kmh': run.problem.speed_kmh, 'design_road': run.design_road['label'], 'road': run.road_text,
        'seat_aw': {n: opt[n]['metrics']['seat_aw'] for n in DESIGNS},
        'objective': {n: opt[n]['objective'] for n in DESIGNS},
        'seat_aw_time_domain': {n: run.data['time_domain']['designs'][n]['seat_aw'] for n in DESIGNS},
    }
    if run.data.get('bags'):
        summary['bags_aw'] = {label: b['aw'] for label, b in run.data['bags'].items()}
    document = {
        'report': {'command': command_line(args.argv), 'out': str(out), 'road': run.road_text,
                   'speed_kmh': args.speed_kmh, 'grid': args.grid, 'speeds_kmh': args.speeds, 'fs_hz': args.fs,
                   'seed': args.seed if run.kind == 'iso' else None, 'duration_s': args.duration_s,
                   'bags': [{'label': label, 'path': path} for label, path in args.bags],
                   'elapsed_s': elapsed},
        'summary': summary,
        'figures': figures,
        'tables': doc.tables,
        **run.data,
    }
    json_path.write_text(json.dumps(to_jsonable(document), indent=1) + '\n', encoding='utf-8')
    return {'out': str(out), 'report_md': str(md_path), 'report_html': str(html_path), 'report_json': str(json_path),
            'figures': [str(out / f['file']) for f in figures], 'summary': summary, 'elapsed_s': elapsed,
            'html_bytes': os.path.getsize(html_path)}
