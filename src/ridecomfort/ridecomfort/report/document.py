"""The report document: one list of blocks, rendered as Markdown and as self-contained HTML.

Blocks are headings, paragraphs (with ``code`` and **bold** inline), bullet lists, tables
(numbered, with a caption line ``**Table N: ...**`` right above them), figures (numbered) and
code blocks. Every number in a table is a string formatted here from the run's data; the
tables as shown are kept in :attr:`Document.tables` for ``report.json``.
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
import re

from ride_common.constants import AXLES

from .designs import DESIGN_FILES, DESIGN_LABELS, DESIGNS, FRF_TABLE_HZ, TD_PLOTTED
from .formatting import DASH, fmt, pct_change, within, yes_no


class Document:
    """The report as a list of blocks, with the tables as shown kept for ``report.json``."""

    def __init__(self):
        self.blocks: list[tuple] = []
        self.tables: list[dict] = []
        self.figure_count = 0

    def h(self, level: int, text: str):
        """Add a heading of ``level`` (1: the title, 2: a section)."""
        self.blocks.append(('h', level, text))

    def p(self, text: str):
        """Add a paragraph (``code`` and **bold** inline)."""
        self.blocks.append(('p', text))

    def ul(self, items):
        """Add a bullet list of ``items``."""
        self.blocks.append(('ul', list(items)))

    def code(self, text: str):
        """Add a code block (shell commands)."""
        self.blocks.append(('code', text))

    def table(self, key: str, caption: str, headers, rows, note: str | None = None):
        """Add table ``key``, numbered, its cells as strings; ``note`` goes below it."""
        n = len(self.tables) + 1
        rows = [[str(c) for c in r] for r in rows]
        self.tables.append({'key': key, 'number': n, 'caption': caption, 'headers': list(headers), 'rows': rows})
        self.blocks.append(('table', n, caption, list(headers), rows, note))

    def ref(self, *keys) -> str:
        """Return 'Table N' / 'Tables N, M' naming tables already added (by key)."""
        numbers = [t['number'] for key in keys for t in self.tables if t['key'] == key]
        return ('Table ' if len(numbers) == 1 else 'Tables ') + ', '.join(map(str, numbers))

    def figure(self, made: dict, key: str):
        """Add figure ``key`` of ``made`` (key -> (file, caption)), numbered; nothing if it was not drawn."""
        if key not in made:
            return
        self.figure_count += 1
        filename, caption = made[key]
        self.blocks.append(('img', self.figure_count, filename, caption))

    # -- Markdown -------------------------------------------------------------------------------

    def markdown(self) -> str:
        """Render the document as Markdown linking the figure files."""
        out = []
        for b in self.blocks:
            kind = b[0]
            if kind == 'h':
                out.append('#' * b[1] + ' ' + b[2])
            elif kind == 'p':
                out.append(b[1])
            elif kind == 'ul':
                out.append('\n'.join(f'- {item}' for item in b[1]))
            elif kind == 'code':
                out.append('```bash\n' + b[1].rstrip('\n') + '\n```')
            elif kind == 'table':
                _, n, caption, headers, rows, note = b
                lines = [f'**Table {n}: {caption}**', '',
                         '| ' + ' | '.join(_cell(h) for h in headers) + ' |',
                         '|' + '|'.join(':---' if i == 0 else '---:' for i in range(len(headers))) + '|']
                lines += ['| ' + ' | '.join(_cell(c) for c in r) + ' |' for r in rows]
                if note:
                    lines += ['', note]
                out.append('\n'.join(lines))
            elif kind == 'img':
                _, n, filename, caption = b
                out.append(f'![Figure {n}]({filename})\n\n*Figure {n}: {caption}* (`{filename}`)')
        return '\n\n'.join(out) + '\n'

    # -- HTML -------------------------------------------------------------------------------------

    def html(self, image_dir: Path, title: str) -> str:
        """Render the document as one self-contained HTML page, the figures of ``image_dir`` embedded."""
        body = []
        for b in self.blocks:
            kind = b[0]
            if kind == 'h':
                level = b[1]
                body.append(f'<h{level} id="{_anchor(b[2])}">{_inline(b[2])}</h{level}>')
            elif kind == 'p':
                body.append(f'<p>{_inline(b[1])}</p>')
            elif kind == 'ul':
                body.append('<ul>' + ''.join(f'<li>{_inline(i)}</li>' for i in b[1]) + '</ul>')
            elif kind == 'code':
                body.append(f'<pre><code>{html.escape(b[1])}</code></pre>')
            elif kind == 'table':
                _, n, caption, headers, rows, note = b
                head = ''.join(f'<th>{_inline(h)}</th>' for h in headers)
                trs = ''.join('<tr>' + ''.join(f'<td>{_inline(c)}</td>' for c in r) + '</tr>' for r in rows)
                extra = f'<p class="note">{_inline(note)}</p>' if note else ''
                body.append(f'<table><caption>Table {n}: {_inline(caption)}</caption><thead><tr>{head}</tr></thead>'
                            f'<tbody>{trs}</tbody></table>{extra}')
            elif kind == 'img':
                _, n, filename, caption = b
                data = base64.b64encode((image_dir / filename).read_bytes()).decode('ascii')
                body.append(f'<figure><img src="data:image/png;base64,{data}" alt="Figure {n}: {html.escape(caption)}">'
                            f'<figcaption>Figure {n}: {_inline(caption)} (<code>{html.escape(filename)}</code>)'
                            f'</figcaption></figure>')
        return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
                f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
                f'<title>{html.escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n'
                + '\n'.join(body) + '\n</body>\n</html>\n')


CSS = """
body { font-family: -apple-system, 'Segoe UI', 'DejaVu Sans', Arial, sans-serif; max-width: 1180px; margin: 2em auto;
       padding: 0 1.2em; color: #1a1a1a; line-height: 1.45; font-size: 15px; }
h1 { border-bottom: 2px solid #0072B2; padding-bottom: .2em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: .15em; margin-top: 2em; }
table { border-collapse: collapse; margin: 1em 0; font-size: 14px; }
caption { caption-side: top; text-align: left; font-weight: bold; padding-bottom: .4em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; }
th { background: #f0f4f8; text-align: center; }
td { text-align: right; font-variant-numeric: tabular-nums; }
td:first-child { text-align: left; }
tbody tr:nth-child(even) { background: #fafafa; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #e5e5e5; }
figcaption { font-style: italic; color: #333; margin-top: .3em; }
pre { background: #f6f8fa; padding: .8em; overflow-x: auto; font-size: 13px; }
code { font-family: 'DejaVu Sans Mono', Menlo, Consolas, monospace; font-size: 92%; }
p.note { font-size: 13px; color: #444; margin-top: -.5em; }
"""


def _cell(text: str) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def _anchor(text: str) -> str:
    return re.sub(r'[^a-z0-9]+', '-', text.lower()).strip('-')


def _inline(text: str) -> str:
    """Return ``text`` as escaped HTML with `code` and **bold**."""
    parts = re.split(r'(`[^`]+`)', str(text))
    out = []
    for part in parts:
        if part.startswith('`') and part.endswith('`') and len(part) > 1:
            out.append(f'<code>{html.escape(part[1:-1])}</code>')
        else:
            esc = html.escape(part)
            out.append(re.sub(r'\*\*(.+?)\*\*', r'<strong>\1</strong>', esc))
    return ''.join(out)


# -- the content ----------------------------------------------------------------------------------

def build_document(run, made: dict) -> Document:
    """Return the report's document from a finished run and the figures it drew (``made``)."""
    d = Document()
    data = run.data
    prov = data['provenance']
    p = run.problem
    d.h(1, 'Ride comfort report')
    road = (f'synthetic ISO 8608 class {run.road_what} road (`iso:{run.road_what}`, seed {run.args.seed}) and, for '
            f'comparison, the shipped measured road' if run.kind == 'iso' else f'the profile file `{run.road_what}`')
    d.p(f'Vehicle `{run.vehicle_file}`; road: {road}; speed {p.speed_kmh:g} km/h; designs optimised for '
        f'{run.design_road["label"]}. Made on {prov["created_utc"]} by')
    d.code(prov['command'])
    _summary(d, run)

    _section_vehicle(d, run, made)
    _section_road(d, run, made)
    _section_frequency(d, run, made)
    _section_time(d, run, made)
    _section_sensitivity(d, run, made)
    _section_speed(d, run, made)
    _section_road_vs_seat(d, run, made)
    _section_bags(d, run, made)
    from .drive_validation import section as section_validation
    section_validation(d, run, made)
    _section_method(d, run)
    return d


def _summary(d: Document, run):
    opt = run.data['optimize']
    aw = {n: opt[n]['metrics']['seat_aw'] for n in DESIGNS}
    td = run.data['time_domain']['designs']
    items = [
        f'**Seat a_w** (frequency domain, {run.problem.speed_kmh:g} km/h, {run.design_road["label"]}): reference '
        f'{aw["reference"]:.4f} m/s² → half-car optimum **{aw["optimum"]:.4f} m/s²** '
        f'({pct_change(aw["optimum"], aw["reference"])}); quarter-car route {aw["quarter_car"]:.4f} m/s² '
        f'({pct_change(aw["quarter_car"], aw["reference"])}).',
        f'**Objective** F (reference = 1): optimum {opt["optimum"]["objective"]:.4f}, quarter-car route '
        f'{opt["quarter_car"]["objective"]:.4f}.',
        f'**Time domain** over {run.road_text if run.kind == "file" else "the synthetic road"}: seat a_w reference '
        f'{td["reference"]["seat_aw"]:.4f} → optimum {td["optimum"]["seat_aw"]:.4f} m/s² '
        f'({pct_change(td["optimum"]["seat_aw"], td["reference"]["seat_aw"])}).',
    ]
    ref = opt['reference']
    if ref['violated']:
        items.append(f'The reference design violates: {", ".join(ref["violated"])}.')
    if not opt['optimum']['feasible']:
        items.append(f'**No feasible design**: {opt.get("infeasible", "")}')
    elif opt['optimum']['binding']:
        items.append(f'Binding at the optimum: {", ".join(opt["optimum"]["binding"])}.')
    for label, b in run.data.get('bags', {}).items():
        items.append(f'Bag **{label}**: a_w {b["aw"]:.4f} m/s², MTVV {b["mtvv"]:.4f} m/s² '
                     f'({", ".join(b["comfort"]) or DASH}).')
    d.h(2, 'Summary')
    d.ul(items)


def _section_vehicle(d: Document, run, made):
    data = run.data
    d.h(2, '1. Vehicle and modes')
    d.p(f'Parameters from `{run.vehicle_file}` (`{data["commands"]["params"]}`); modes from the eigenvalues of the '
        f'state matrix (`{data["commands"]["modes"]}`).')
    rows = [[name, data['vehicle_symbols'][name], fmt(value, '.6g'), data['vehicle_units'][name]]
            for name, value in data['vehicle'].items()]
    d.table('vehicle', 'vehicle parameters (SI, axle values)', ['parameter', 'symbol', 'value', 'unit'], rows)
    rows = []
    for i, m in enumerate(data['modes']['modes'], 1):
        rows.append([str(i), fmt(m['frequency_hz'], '.3f'), fmt(m['damping_ratio'], '.3f'),
                     fmt(m['damped_frequency_hz'], '.3f'), m['dominant_dof'],
                     fmt(100 * m['energy_share'][m['dominant_dof']], '.1f')])
    d.table('modes', 'modes of the reference vehicle', ['mode', 'f_n [Hz]', 'ζ [–]', 'f_d [Hz]', 'dominant DOF',
                                                       'its kinetic energy share [%]'], rows)
    cons = data['optimize']['constraints']
    fb, zb = cons['natural_frequency_hz'], cons['damping_ratio']
    rows = []
    for name in DESIGNS:
        for side in AXLES:
            a = data['optimize'][name]['metrics']['axles'][side]
            rows.append([f'{DESIGN_LABELS[name]}, {side}', fmt(a['natural_frequency_hz'], '.3f'),
                         within(a['natural_frequency_hz'], fb), fmt(a['damping_ratio'], '.3f'),
                         within(a['damping_ratio'], zb),
                         fmt(data['modes']['axles'][side]['sprung_mass_kg'], '.2f')])
    d.table('axles', f'axle natural frequency and damping ratio against the {fb[0]:g}–{fb[1]:g} Hz and '
                     f'{zb[0]:g}–{zb[1]:g} bands',
            ['design, axle', 'f [Hz]', f'in {fb[0]:g}–{fb[1]:g} Hz', 'ζ [–]', f'in {zb[0]:g}–{zb[1]:g}',
             'sprung mass [kg]'], rows,
            note='f = √(k/m_s)/(2π), ζ = c/(2√(k m_s)) with the static sprung mass on the axle; the reference row '
                 'equals `ridecomfort modes` (axles).')
    d.figure(made, 'axles')


def _fit_rows(fits: dict) -> list[list[str]]:
    """Rows of the road-fit table: one column per road."""
    keys = list(fits)
    spec = [
        ('length [m]', lambda f: fmt(f['length_m'], '.1f')),
        ('samples', lambda f: str(f['samples'])),
        ('spacing [m]', lambda f: fmt(f['spacing_m'], '.6g')),
        ('band used, low [cycles/m]', lambda f: fmt(f['n_range'][0], '.4g')),
        ('band used, high [cycles/m]', lambda f: fmt(f['n_range'][1], '.4g')),
        ('G_d(n0), w free [m³]', lambda f: fmt(f['Gd_n0'], '.4e')),
        ('w (free fit) [–]', lambda f: fmt(f['w'], '.4f')),
        ('class (w free)', lambda f: f['iso_class']),
        ('G_d(n0), w = 2 [m³]', lambda f: fmt(f['Gd_n0_w2'], '.4e')),
        ('class (w = 2): the ISO 8608 class', lambda f: f['iso_class_w2']),
        ('R² (w free)', lambda f: fmt(f['r2'], '.4f')),
        ('R² (w = 2)', lambda f: fmt(f['r2_w2'], '.4f')),
        ('Welch segment [m] × segments', lambda f: f'{f["welch"]["segment_m"]:.2f} × {f["welch"]["segments"]}'),
    ]
    return [[label] + [fn(fits[k]) for k in keys] for label, fn in spec]


def _section_road(d: Document, run, made):
    data = run.data
    m = data['measured_road']
    d.h(2, '2. Road')
    fits = {}
    if 'synthetic_road' in data:
        s = data['synthetic_road']
        gen = s['generator']
        d.p(f'**Synthetic road** (the road of the time histories): ISO 8608 class {s["nominal"]["iso_class"]} '
            f'(G_d(n0) = {s["nominal"]["Gd_n0"]:.4g} m³, w = {s["nominal"]["w"]:g}), generated by '
            f'`ridecomfort simulate --road iso:{run.road_what}` with method {gen["method"]}, **seed {gen["seed"]}**, '
            f'spacing v/fs = {gen["spacing_m"]:.6g} m over {gen["band"][0]:g}–{gen["band"][1]:.4g} cycles/m, '
            f'{s["length_m"]:.1f} m (the ride plus the wheelbase). Its fit is the one `simulate --json` reports '
            f'under `road`.')
        fits[f'synthetic class {s["nominal"]["iso_class"]} (seed {gen["seed"]})'] = {**s, 'length_m': s['length_m']}
    d.p(f'**Measured road** ({m["role"]}): `{m["file"]}`, read, de-averaged '
        f'(mean {m["fit"]["mean_elevation_m"]:.4f} m) '
        f'and detrended (grade {m["fit"]["grade_percent"]:.4f} %) as ISO 8608 describes; the fit is '
        f'`{data["commands"]["road_fit"]}`. Method: {m["fit"]["method"]}, over the part of the ISO band '
        f'0.011–2.83 cycles/m the record resolves.')
    fits[f'measured ({Path(m["file"]).name})'] = {**m['fit'], 'length_m': m['length_m']}
    d.table('road_fit', 'ISO 8608 fits of the roads', ['quantity'] + list(fits), _fit_rows(fits))
    d.figure(made, 'road_profile')
    d.figure(made, 'road_psd_synthetic')
    d.figure(made, 'road_psd_measured')
    dr = run.design_road
    if dr['kind'] == 'fit':
        d.p(f'**Design spectrum**: the optimiser, the frequency-domain curves and the synthetic road of the speed '
            f'sweep use the free fit of this file: G_d(n0) = {dr["Gd_n0"]!r} m³, w = {dr["w"]!r} '
            f'(`ridecomfort optimize --gd ... --w ...`; `--design-class` chooses an ISO class instead).')
    else:
        d.p(f'**Design spectrum**: ISO 8608 class {dr["iso_class"]} (G_d(n0) = {run.problem.road.gd_n0:.4g} m³, '
            f'w = {run.problem.road.w:g}), for the optimiser and the frequency-domain curves.')


def _section_frequency(d: Document, run, made):
    data, opt = run.data, run.data['optimize']
    d.h(2, '3. Frequency response before and after optimisation')
    d.p(f'Three designs from one optimisation (`{data["commands"]["optimize"]}`): the reference (the vehicle file), '
        f'the quarter-car route (each axle optimised on its own quarter car, then evaluated on the half car) and '
        f'the half-car optimum; every value evaluated on the half car at {run.problem.speed_kmh:g} km/h on '
        f'{run.design_road["label"]}. The designs are written as vehicle files '
        + ', '.join(f'`{data["design_files"][n]}`' for n in DESIGN_FILES) + '.')
    rows = []
    P = {n: opt[n]['parameters'] for n in DESIGNS}
    M = {n: opt[n]['metrics'] for n in DESIGNS}
    for label, key in (('k_f, front stiffness [N/m]', 'front_suspension_stiffness'),
                       ('k_r, rear stiffness [N/m]', 'rear_suspension_stiffness'),
                       ('c_f, front damping [N s/m]', 'front_suspension_damping'),
                       ('c_r, rear damping [N s/m]', 'rear_suspension_damping')):
        rows.append([label] + [fmt(P[n][key], '.1f') for n in DESIGNS])
    for side in AXLES:
        rows.append([f'{side} axle f [Hz]']
                    + [fmt(M[n]['axles'][side]['natural_frequency_hz'], '.4f') for n in DESIGNS])
        rows.append([f'{side} axle ζ [–]']
                    + [fmt(M[n]['axles'][side]['damping_ratio'], '.4f') for n in DESIGNS])
    rows.append(['objective F [–]'] + [fmt(opt[n]['objective'], '.4f') for n in DESIGNS])
    rows.append(['seat a_w [m/s²]'] + [fmt(M[n]['seat_aw'], '.4f') for n in DESIGNS])
    for side in AXLES:
        rows.append([f'{side} RDL rms [–]'] + [fmt(M[n][f'{side}_rdl_rms'], '.4f') for n in DESIGNS])
    for side in AXLES:
        rows.append([f'{side} RDL 3σ [–]'] + [fmt(M[n][f'{side}_rdl_3sigma'], '.4f') for n in DESIGNS])
    for side in AXLES:
        rows.append([f'{side} deflection 3σ [mm]'] + [fmt(1e3 * M[n][f'{side}_deflection_3sigma'], '.3f')
                                                      for n in DESIGNS])
    rows.append(['feasible'] + [yes_no(opt[n]['feasible']) for n in DESIGNS])
    rows.append(['binding constraints'] + [', '.join(opt[n]['binding']) or DASH for n in DESIGNS])
    rows.append(['violated constraints'] + [', '.join(opt[n]['violated']) or DASH for n in DESIGNS])
    cons = opt['constraints']
    d.table('designs', 'the three designs (frequency domain)', ['quantity'] + [DESIGN_LABELS[n] for n in DESIGNS], rows,
            note=f'Constraints: axle f {cons["natural_frequency_hz"][0]:g}–{cons["natural_frequency_hz"][1]:g} Hz, '
                 f'ζ {cons["damping_ratio"][0]:g}–{cons["damping_ratio"][1]:g}, 3σ deflection ≤ '
                 f'{1e3 * cons["deflection_3sigma_max_m"]:g} mm, 3σ RDL ≤ {cons["rdl_3sigma_max"]:g}. Objective '
                 f'F = α a_w/a_w,0 + (1−α)/2 (RDL_f/RDL_f,0 + RDL_r/RDL_r,0), α = {opt["alpha"]:g}; '
                 f'{opt["evaluations"]:,} evaluations, grid {opt["grid"]}.')
    frf = data['frequency_domain']['frf_table']
    rows = []
    for i, fz in enumerate(FRF_TABLE_HZ):
        rows.append([fmt(fz, 'g')] + [fmt(frf[n]['seat_accel'][i], '.2f') for n in DESIGNS])
    d.table('frf', f'|H| of the seat acceleration per metre of front-wheel road [(m/s²)/m] at '
                   f'{run.problem.speed_kmh:g} km/h', ['f [Hz]'] + [DESIGN_LABELS[n] for n in DESIGNS], rows,
            note='`ridecomfort frf --vehicle FILE --speed-kmh V --freqs ' + ','.join(f'{x:g}' for x in FRF_TABLE_HZ)
                 + ' --json` with each design\'s vehicle file (section 9).')
    d.figure(made, 'frequency_response')


def _section_time(d: Document, run, made):
    td = run.data['time_domain']
    R = td['designs']
    ref = R['reference']
    d.h(2, '4. Time histories before and after optimisation')
    over = run.road_text if run.kind == 'file' else 'the synthetic road of section 2'
    d.p(f'Time-domain rides of each design over {over} '
        f'at {ref["speed_kmh"]:g} km/h: {ref["duration_s"]:g} s at {ref["fs_hz"]:g} Hz, by the code of '
        f'`ridecomfort simulate` (exact first-order-hold state space, starting at rest in static equilibrium). '
        f'The seat values are ISO 2631-1 with the digital W_k; the running RMS is linear with τ = '
        f'{td["running_rms_tau_s"]:g} s (its maximum is the MTVV). The figure shows '
        + ' and '.join(DESIGN_LABELS[n] for n in TD_PLOTTED) + '; the table all three.')
    rows = [
        ['seat a_w [m/s²]'] + [fmt(R[n]['seat_aw'], '.4f') for n in DESIGNS],
        ['seat MTVV [m/s²]'] + [fmt(R[n]['seat_mtvv'], '.4f') for n in DESIGNS],
        ['seat VDV [m/s^1.75]'] + [fmt(R[n]['seat_vdv'], '.4f') for n in DESIGNS],
        ['seat crest factor [–]'] + [fmt(R[n]['seat']['crest_factor'], '.3f') for n in DESIGNS],
        ['seat acceleration rms [m/s²]'] + [fmt(R[n]['seat_accel_rms'], '.4f') for n in DESIGNS],
        ['seat acceleration max |x| [m/s²]'] + [fmt(R[n]['seat_accel_max'], '.4f') for n in DESIGNS],
        ['comfort (ISO 2631-1 Annex C)'] + [' / '.join(R[n]['comfort']) or DASH for n in DESIGNS],
        ['front RDL rms [–]'] + [fmt(R[n]['front_rdl_rms'], '.4f') for n in DESIGNS],
        ['rear RDL rms [–]'] + [fmt(R[n]['rear_rdl_rms'], '.4f') for n in DESIGNS],
        ['rear RDL max |x| [–]'] + [fmt(R[n]['rear_rdl_max'], '.4f') for n in DESIGNS],
        ['rear lift-off fraction [–]'] + [fmt(R[n]['rdl']['rear']['lift_off_fraction'], '.4f') for n in DESIGNS],
        ['front deflection rms [mm]'] + [fmt(1e3 * R[n]['front_deflection_rms'], '.3f') for n in DESIGNS],
        ['rear deflection rms [mm]'] + [fmt(1e3 * R[n]['rear_deflection_rms'], '.3f') for n in DESIGNS],
        ['rear deflection max |x| [mm]'] + [fmt(1e3 * R[n]['rear_deflection_max'], '.3f') for n in DESIGNS],
        ['rear max within travel'] + [yes_no(R[n]['deflection']['rear']['max_within_travel']) for n in DESIGNS],
    ]
    d.table('time_domain', 'time-domain rides (`ridecomfort simulate`)',
            ['quantity'] + [DESIGN_LABELS[n] for n in DESIGNS], rows)
    d.figure(made, 'time_histories')


def _section_sensitivity(d: Document, run, made):
    s = run.data['optimize']['sensitivity']
    import numpy as np
    d.h(2, '5. Sensitivity maps')
    d.p('Seat a_w and RMS relative dynamic load over front/rear stiffness at the optimum\'s damping, and over '
        'front/rear damping at the optimum\'s stiffness (`ridecomfort optimize --sensitivity`). Each map spans the '
        'box the frequency and damping-ratio constraints admit; hatched cells violate the 3σ deflection or RDL '
        'constraint.')
    rows = []
    for which, unit, scale, spec in (('stiffness', 'N/m', 1.0, '.0f'), ('damping', 'N s/m', 1.0, '.1f')):
        m = s[which]
        x, y = m[m['x']], m[m['y']]
        aw = np.asarray(m['seat_aw'])
        i, j = np.unravel_index(np.argmin(aw), aw.shape)
        rows.append([which, f'{fmt(x[0], spec)}–{fmt(x[-1], spec)} {unit}',
                     f'{fmt(y[0], spec)}–{fmt(y[-1], spec)} {unit}',
                     fmt(float(aw.min()), '.4f'), fmt(float(aw.max()), '.4f'),
                     f'{fmt(x[i], spec)}, {fmt(y[j], spec)}',
                     fmt(float(np.min(m['rear_rdl_rms'])), '.4f'), fmt(float(np.max(m['rear_rdl_rms'])), '.4f'),
                     fmt(100 * float(np.mean(m['response_feasible'])), '.1f')])
    d.table('sensitivity', 'the sensitivity maps', ['map', 'front range', 'rear range', 'a_w min [m/s²]',
                                                     'a_w max [m/s²]', 'a_w minimum at (front, rear)',
                                                     'rear RDL rms min', 'rear RDL rms max', 'feasible [%]'], rows)
    d.figure(made, 'sensitivity_stiffness')
    d.figure(made, 'sensitivity_damping')


def _section_speed(d: Document, run, made):
    sw = run.data['optimize']['speed_sweep']
    v = sw['speeds_kmh']
    d.h(2, '6. Seat a_w against speed')
    mroad = sw['measured_time_domain']['road']
    sroad = sw['iso_time_domain']['road']
    d.p(f'Seat a_w from 5 to 40 km/h (here {", ".join(f"{x:g}" for x in v)} km/h) for the three designs: time-domain '
        f'rides at {sw["measured_time_domain"]["fs_hz"]:g} Hz over the measured road `{mroad["file"]}` '
        f'({mroad["length_m"]:.0f} m at {mroad["spacing_m"]:g} m) and over a synthetic road of the design spectrum '
        f'(method {sroad["method"]}, seed {sroad["seed"]}, {sroad["length_m"]:.0f} m at {sroad["spacing_m"]:g} m), '
        f'and the frequency-domain value on the design spectrum (paper Table 3).')
    for key, title in (('measured_time_domain', 'measured road, time domain'),
                       ('iso_time_domain', 'synthetic road, time domain'),
                       ('iso_frequency_domain', 'design spectrum, frequency domain')):
        rows = [[fmt(speed, 'g')] + [fmt(sw[key]['seat_aw'][n][i], '.4f') for n in DESIGNS]
                for i, speed in enumerate(v)]
        d.table(f'speed_{key}', f'seat a_w [m/s²] against speed: {title}',
                ['speed [km/h]'] + [DESIGN_LABELS[n] for n in DESIGNS], rows)
    d.figure(made, 'speed_sweep')


def _section_road_vs_seat(d: Document, run, made):
    checks = run.data['frequency_domain']['checks']
    d.h(2, '7. Road acceleration against seat acceleration')
    d.p('The vertical acceleration PSD of the road under the front wheel, (2πf)⁴ G_q(f), against the seat '
        'acceleration PSD of each design (frequency domain, design spectrum). Seat PSD peaks: '
        + ', '.join(f'{DESIGN_LABELS[n]} {checks[n]["seat_accel_psd_peak_hz"]:.2f} Hz' for n in DESIGNS) + '.')
    d.figure(made, 'road_vs_seat')
    d.figure(made, 'road_vs_seat_zoom')


def _section_bags(d: Document, run, made):
    d.h(2, '8. Recorded drives (bags)')
    bags = run.data.get('bags')
    if not bags:
        d.p('No bag given. Add recorded drives with `--bag LABEL=PATH` (repeatable), e.g. the demo\'s '
            '`--bag before=out/demo-<time>/bag_before --bag after=out/demo-<time>/bag_after`.')
        return
    d.p('Each bag analysed by `ridecomfort bag analyze` (the seat `sensor_msgs/Imu` ordered by header stamps, '
        'ISO 2631-1 with the digital W_k; RDL and deflection from `/vehicle/axles` and `/vehicle/static_tire_load`).')
    labels = list(bags)

    def get(b, *keys):
        for k in keys:
            if not isinstance(b, dict) or k not in b:
                return None
            b = b[k]
        return b
    spec = [
        ('path', lambda b: f'`{b["path"]}`'),
        ('Imu topic', lambda b: b['imu_topic']),
        ('duration [s]', lambda b: fmt(b['duration_s'], '.3f')),
        ('samples', lambda b: str(b['samples'])),
        ('sample rate [Hz]', lambda b: fmt(b['fs_hz'], '.6g')),
        ('seat a_w [m/s²]', lambda b: fmt(b['aw'], '.4f')),
        ('seat MTVV [m/s²]', lambda b: fmt(b['mtvv'], '.4f')),
        ('seat VDV [m/s^1.75]', lambda b: fmt(b['vdv'], '.4f')),
        ('crest factor [–]', lambda b: fmt(b['crest_factor'], '.3f')),
        ('MTVV / a_w [–]', lambda b: fmt(b['mtvv_ratio'], '.3f')),
        ('basic method sufficient', lambda b: yes_no(b['basic_method_sufficient'])),
        ('comfort (ISO 2631-1 Annex C)', lambda b: ' / '.join(b['comfort']) or DASH),
        ('front RDL rms [–]', lambda b: fmt(get(b, 'rdl', 'front', 'rms'), '.4f')),
        ('rear RDL rms [–]', lambda b: fmt(get(b, 'rdl', 'rear', 'rms'), '.4f')),
        ('rear lift-off', lambda b: yes_no(get(b, 'rdl', 'rear', 'lift_off'))),
        ('front deflection 3σ [mm]', lambda b: fmt(_mm(get(b, 'deflection', 'front', 'three_sigma')), '.3f')),
        ('rear deflection 3σ [mm]', lambda b: fmt(_mm(get(b, 'deflection', 'rear', 'three_sigma')), '.3f')),
        ('rear max within travel', lambda b: yes_no(get(b, 'deflection', 'rear', 'max_within_travel'))),
        ('gaps / duplicates / out of order', lambda b: f'{b["stamps"]["gaps"]} / {b["stamps"]["duplicates"]} / '
                                                       f'{b["stamps"]["out_of_order"]}'),
    ]
    rows = [[label] + [fn(bags[k]) for k in labels] for label, fn in spec]
    d.table('bags', 'ISO 2631-1 and ride safety of the recorded drives', ['quantity'] + labels, rows)
    for label, b in bags.items():
        for w in b.get('warnings', []) + b.get('problems', []):
            d.p(f'Bag {label}: {w}')
    d.figure(made, 'bag_histories')


def _mm(x):
    return None if x is None else 1e3 * x


def _section_method(d: Document, run):
    data, opt, prov = run.data, run.data['optimize'], run.data['provenance']
    p = run.problem
    m = data['measured_road']
    td = data['time_domain']['designs']['reference']
    sw = opt['speed_sweep']
    d.h(2, '9. How this was computed')
    items = [
        ('**Parameter file**: ' + (', '.join(f'`{path}` (sha256 `{digest[:16]}…`)'
                                              for path, digest in prov['vehicle_sha256'].items())
                                    if prov['vehicle_sha256'] else f'{prov["vehicle_file"]}') + '; the designs: ')
        + ', '.join(f'`{data["design_files"][n]}`' for n in DESIGN_FILES) + ' (exact floats).',
        '**Road**: ' + (f'synthetic `iso:{run.road_what}` from seed {run.args.seed} (generator '
                        f'{data["synthetic_road"]["generator"]["method"]}, spacing v/fs); '
                        if run.kind == 'iso' else '')
        + f'measured `{m["file"]}` (sha256 `{prov["measured_road_sha256"][:16]}…`), '
          f'de-averaged and detrended, not '
          f'resampled{"" if m["fit"]["resampled"] is None else " (resampled)"}, no high-pass; ISO 8608 fit by '
          f'{m["fit"]["method"]} in {m["fit"]["n_range"][0]:.4g}–{m["fit"]["n_range"][1]:.4g} cycles/m '
          f'(requested 0.011–2.83).',
        f'**Design spectrum**: {run.design_road["label"]}: G_d(n0) = {p.road.gd_n0!r} m³, w = {p.road.w!r}, '
        f'n0 = {p.road.n0:g} cycles/m; rear wheel input delayed by L/v = {run.vehicle.wheelbase / p.speed:.4f} s.',
        f'**Frequency domain**: {p.lines} log-spaced lines over {p.band_hz[0]:g}–{p.band_hz[1]:g} Hz; seat a_w with '
        f'the exact ISO 2631-1 W_k ({opt["weighting"]}) over 0.5–80 Hz; RMS by the trapezoidal rule in ln f. '
        f'The curves of the frequency-response and road-against-seat figures are on the same grid '
        f'(their a_w equals the table\'s: '
        + ', '.join(f'{data["frequency_domain"]["checks"][n]["seat_aw_from_curve"]:.6f}' for n in DESIGNS) + ').',
        f'**Optimiser**: grid {opt["grid"]} per variable ({opt["grid"] ** 4:,} half-car candidates in (f, ζ) '
        f'coordinates) plus SLSQP refinement; quarter-car route for comparison; α = {opt["alpha"]:g}; '
        f'{opt["evaluations"]:,} evaluations in {opt["elapsed_s"]:.2f} s.',
        f'**Time domain**: `ridecomfort simulate` at {td["fs_hz"]:g} Hz, {td["duration_s"]:g} s; digital W_k '
        f'(max magnitude error {td["seat"]["filter_max_error"]:.2e} over {td["seat"]["band_hz"][0]:g}–'
        f'{td["seat"]["band_hz"][1]:g} Hz); running RMS linear, τ = 1 s.',
        f'**Speed sweep**: time domain at {sw["measured_time_domain"]["fs_hz"]:g} Hz; synthetic road seed '
        f'{sw["iso_time_domain"]["road"]["seed"]}, spacing {sw["iso_time_domain"]["road"]["spacing_m"]:g} m, as long '
        f'as the measured road.',
        '**Software**: ' + ', '.join(f'{k} {v}' for k, v in prov['versions'].items() if v)
        + (f'; git {prov["git"]["commit"][:12]}'
           + (f' with {prov["git"]["modified_files"]} modified tracked file(s)'
              if prov['git']['modified_files'] else '')
           if prov.get('git') else '') + f'; {prov["platform"]}.',
        '**Timing**: ' + ', '.join(f'{k} {v:.1f} s' for k, v in data['timing_s'].items()) + '.',
    ]
    d.ul(items)
    c = data['commands']
    speed_tables = ('speed_measured_time_domain', 'speed_iso_time_domain', 'speed_iso_frequency_domain')
    lines = [f'# run in {prov["cwd"]}',
             f'{c["params"]}    # {d.ref("vehicle")}',
             f'{c["modes"]}    # {d.ref("modes")}, {d.ref("axles")} (reference)',
             f'{c["road_fit"]}    # {d.ref("road_fit")}, measured road']
    if run.kind == 'iso':
        lines.append(f'{c["simulate_reference"]}    # {d.ref("road_fit")}, synthetic road (under "road")')
    lines.append(f'{c["optimize"]}    # {d.ref("axles", "designs", "sensitivity", *speed_tables)}')
    for n in DESIGNS:
        lines.append(f'{c[f"frf_{n}"]}    # {d.ref("frf")}, {DESIGN_LABELS[n]}')
    for n in DESIGNS:
        lines.append(f'{c[f"simulate_{n}"]}    # {d.ref("time_domain")}, {DESIGN_LABELS[n]}')
    for label in data.get('bags', {}):
        lines.append(f'{c[f"bag_{label}"]}    # {d.ref("bags")}, {label}')
    d.p('**Commands that reproduce the tables** (each prints the JSON the tables were formatted from):')
    d.code('\n'.join(lines))
    notes = []
    other = [x for x in sw['speeds_kmh'] if x not in sw['cli_speeds_kmh']]
    if other:
        notes.append(f'`ridecomfort optimize --speed-sweep` computes '
                     f'{", ".join(f"{x:g}" for x in sw["cli_speeds_kmh"])} '
                     f'km/h; the speeds {", ".join(f"{x:g}" for x in other)} come from the same '
                     '`suspension_optimizer.speed_sweep.speed_sweep` at the speeds asked for '
                     '(each speed is independent).')
    if not sw['same_as_optimize_cli']:
        notes.append(f'The measured-road column of the speed sweep drives `{run.road_what}`, '
                     'which `ridecomfort optimize '
                     '--speed-sweep` cannot (it drives the shipped road): it is `speed_sweep(problem, designs, '
                     'road_file=FILE)` of the same problem.')
    notes.append('The report as a whole: the command at the top. Every number it shows is in `report.json`.')
    d.ul(notes)
