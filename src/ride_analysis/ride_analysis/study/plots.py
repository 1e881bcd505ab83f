"""The figures of a design study (``ridecomfort study``).

They use matplotlib's object API on the Agg canvas, in the report's style and design colours.

* ``aw_vs_speed_<road>.png``: seat a_w against speed on one road, a line per vehicle and design
  (time domain: the mean over the seeds);
* ``heatmap_<x>_<y>_<road>.png``: seat a_w over the varied vehicle parameters, a panel per
  design; two or more varied parameters: the first two (the others averaged), one: that
  parameter against speed, otherwise at the speed nearest the design speed. Cells that miss a
  constraint are hatched.
"""

from __future__ import annotations

from pathlib import Path
import re

import numpy as np

from ..figure_style import COLORS, DPI, STYLE

#: Design colours: the report's, and one for the per-road re-optimisation.
DESIGN_COLORS = {**COLORS, 'reoptimize': '#D55E00'}
LINESTYLES = ('-', '--', ':', '-.')
DESIGN_LABELS = {'reference': 'reference', 'quarter_car': 'quarter-car route',
                 'optimum': 'half-car optimum', 'reoptimize': 'optimum per road'}


def slug(text: str) -> str:
    """Return a file-name part for a road or parameter label."""
    name = Path(text).stem if not text.lower().startswith('iso:') else text.replace(':', '_')
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', name).strip('_') or 'road'


def _mean(values) -> float:
    return float(np.mean(values))


def study_figures(spec, rows: list[dict], out: Path) -> list[str]:
    """Draw every figure of the study into ``out``; the file names."""
    import matplotlib
    from matplotlib.figure import Figure
    made = []
    names = _unique_slugs([road.label for road in spec.roads])
    with matplotlib.rc_context(STYLE):
        on = {road.label: [r for r in rows if r['road'] == road.label] for road in spec.roads}
        for road in spec.roads:
            made.append(_aw_vs_speed(Figure, spec, on[road.label], road.label, names[road.label],
                                     out))
        if spec.varied:
            for road in spec.roads:
                name = _heat_map(Figure, spec, on[road.label], road.label, names[road.label], out)
                if name:
                    made.append(name)
    return made


def _unique_slugs(labels) -> dict:
    out, used = {}, set()
    for label in labels:
        name, k = slug(label), 2
        while name in used:
            name, k = f'{slug(label)}_{k}', k + 1
        used.add(name)
        out[label] = name
    return out


def _aw_vs_speed(Figure, spec, rows, road: str, road_slug: str, out: Path) -> str:
    fig = Figure(figsize=(8.5, 5.0), dpi=DPI, layout='constrained')
    ax = fig.add_subplot()
    many = len(spec.vehicles) > len(LINESTYLES)
    for k, sv in enumerate(spec.vehicles):
        for design in spec.designs:
            mine = [r for r in rows if r['vehicle'] == sv.label and r['design'] == design]
            speeds = sorted({r['speed_kmh'] for r in mine})
            aw = [_mean([r['seat_aw'] for r in mine if r['speed_kmh'] == s]) for s in speeds]
            label: str | None = DESIGN_LABELS[design]
            if many and k:
                label = None
            elif not many and len(spec.vehicles) > 1:
                label = f'{sv.label}: {label}'
            ax.plot(speeds, aw, color=DESIGN_COLORS[design], marker='o', markersize=3,
                    linestyle=('--' if design == 'reoptimize' else '-') if many else LINESTYLES[k],
                    alpha=0.45 if many else 1.0,
                    linewidth=1.0 if many else 1.6, label=label)
    method = 'frequency domain' if spec.method == 'frequency' else \
        f'time domain, mean of {len(spec.seeds)} seed(s)'
    ax.set(xlabel='speed [km/h]', ylabel='seat a_w (W_k) [m/s²]',
           title=f'Seat a_w against speed on {road} ({method})')
    ax.legend(loc='best', ncols=2 if len(ax.get_legend_handles_labels()[1]) > 6 else 1)
    name = f'aw_vs_speed_{road_slug}.png'
    fig.savefig(out / name, dpi=DPI, facecolor='white')
    return name


def _heat_map(Figure, spec, rows, road: str, road_slug: str, out: Path) -> str | None:
    keys = list(spec.varied)
    rows = [r for r in rows if all(r.get(k) is not None for k in keys)]
    varied_labels = {v.label for v in spec.vehicles if v.varied}
    rows = [r for r in rows if r['vehicle'] in varied_labels]
    if not rows:
        return None
    if len(keys) >= 2:
        x_key, y_key = keys[0], keys[1]
        target = min(spec.speeds_kmh, key=lambda s: abs(s - spec.design_speed_kmh))
        rows = [r for r in rows if r['speed_kmh'] == target]
        where = f'at {target:g} km/h'
        if len(keys) > 2:
            where += f', averaged over {", ".join(keys[2:])}'
    else:
        x_key, y_key = keys[0], 'speed_kmh'
        where = 'against speed'
    xs = sorted({r[x_key] for r in rows})
    ys = sorted({r[y_key] for r in rows})
    designs = list(spec.designs)
    fig = Figure(figsize=(min(4.2 * len(designs), 16), 4.2), dpi=DPI, layout='constrained')
    axes = fig.subplots(1, len(designs), squeeze=False)[0]
    grids = {}
    for d in designs:
        z, ok = np.full((len(ys), len(xs)), np.nan), np.ones((len(ys), len(xs)), dtype=bool)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                cell = [r for r in rows if r['design'] == d and r[x_key] == x and r[y_key] == y]
                if cell:
                    z[i, j] = _mean([r['seat_aw'] for r in cell])
                    ok[i, j] = all(r['feasible'] for r in cell)
        grids[d] = (z, ok)
    finite = np.concatenate([z[np.isfinite(z)] for z, _ in grids.values()])
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    image = None
    for ax, d in zip(axes, designs):
        z, ok = grids[d]
        image = ax.imshow(z, origin='lower', aspect='auto', cmap='viridis', vmin=vmin, vmax=vmax)
        for i, j in zip(*np.nonzero(~ok & np.isfinite(z))):
            ax.add_patch(_hatch(j, i))
        for i in range(len(ys)):
            for j in range(len(xs)):
                if np.isfinite(z[i, j]):
                    ax.text(j, i, f'{z[i, j]:.3f}', ha='center', va='center', fontsize=7,
                            color='white' if z[i, j] < (vmin + vmax) / 2 else 'black')
        ax.set_xticks(range(len(xs)), [f'{x:g}' for x in xs])
        ax.set_yticks(range(len(ys)), [f'{y:g}' for y in ys])
        ax.set(xlabel=x_key, ylabel=y_key if y_key != 'speed_kmh' else 'speed [km/h]',
               title=DESIGN_LABELS[d])
        ax.grid(False)
    fig.colorbar(image, ax=list(axes), label='seat a_w [m/s²]')
    fig.suptitle(f'Seat a_w over {x_key} and {y_key} on {road}, {where} '
                 '(hatched: a constraint missed)')
    name = f'heatmap_{x_key}_{y_key}_{road_slug}.png'
    fig.savefig(out / name, dpi=DPI, facecolor='white')
    return name


def _hatch(j, i):
    from matplotlib.patches import Rectangle
    return Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch='///', edgecolor='white',
                     linewidth=0)
