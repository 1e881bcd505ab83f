"""The report's figures: matplotlib's object API on the Agg canvas (headless, no pyplot state).

Every figure draws arrays computed by :mod:`.compute` (the suite's own functions); nothing is
recomputed here except unit conversions (mm, kN/m) and the ISO 8608 class boundaries, which
are drawn from :data:`road_profile.iso8608.ROAD_CLASSES`.

Conventions: SI units on every axis (mm and kN/m where they read better), log axes for PSDs
and transfer functions, one colour per design in every figure (:data:`COLORS`), fonts of
at least 9 pt, figures about 8-11 in wide at 120 dpi.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ride_analysis.figure_style import COLORS, DPI, STYLE

from .designs import DESIGN_LABELS, DESIGNS, TD_PLOTTED

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.typing import LineStyleType

ROAD_COLORS = {'synthetic': '#009E73', 'measured': '#CC79A7', 'road_accel': '#8C564B'}
BAG_PALETTE = ('#009E73', '#CC79A7', '#56B4E9', '#D55E00', '#F0E442', '#999999')
#: Bag labels drawn in a design's colour (the demo's before/after drives).
BAG_DESIGN = {'before': 'reference', 'reference': 'reference', 'ref': 'reference', 'after': 'optimum',
              'optimum': 'optimum', 'optimised': 'optimum', 'optimized': 'optimum',
              'quarter_car': 'quarter_car', 'quarter-car': 'quarter_car'}


def bag_colors(labels) -> dict[str, str]:
    """Return a colour per bag label: its design's for a before/after label, else the next spare one."""
    out: dict[str, str] = {}
    spare = iter(BAG_PALETTE)
    for label in labels:
        design = BAG_DESIGN.get(label.lower())
        out[label] = COLORS[design] if design and COLORS[design] not in out.values() else next(spare, '#777777')
    return out


class Figures:
    """Draws the figures of a :class:`~.compute.ReportRun` into ``out``.

    ``made`` maps each figure's key to (file name, caption), in document order.
    """

    def __init__(self, run, out: Path):
        import matplotlib
        self.matplotlib = matplotlib
        from matplotlib.figure import Figure
        self.Figure = Figure
        self.run, self.out = run, Path(out)
        self.data, self.arrays = run.data, run.arrays
        self.made: dict[str, tuple[str, str]] = {}

    # -- plumbing ---------------------------------------------------------------------------------

    def new(self, width, height):
        """Return a new figure of ``width`` x ``height`` in at the report's dpi, constrained layout."""
        return self.Figure(figsize=(width, height), dpi=DPI, layout='constrained')

    def save(self, fig, key: str, filename: str, caption: str):
        """Write ``fig`` as ``filename`` into the output directory and list it under ``key``."""
        fig.savefig(self.out / filename, dpi=DPI, facecolor='white')
        self.made[key] = (filename, caption)

    def draw_all(self) -> dict:
        """Draw every figure the run has data for, in the report's style; return ``made``."""
        with self.matplotlib.rc_context(STYLE):
            self.axles()
            self.road_profiles()
            if 'synthetic_road' in self.arrays:
                self.road_psd('synthetic')
            self.road_psd('measured')
            self.frequency_response()
            self.time_histories()
            self.sensitivity('stiffness')
            self.sensitivity('damping')
            self.speed_sweep()
            self.road_vs_seat(zoom=False)
            self.road_vs_seat(zoom=True)
            if self.arrays.get('bags'):
                self.bag_histories()
            from .drive_validation import draw as validation
            validation(self)
        return self.made

    # -- section 1: axles against the constraint box --------------------------------------------------

    def axles(self):
        """Draw the designs' axle frequencies (Hz) and damping ratios against the constraint box."""
        opt = self.data['optimize']
        (f_lo, f_hi), (z_lo, z_hi) = opt['constraints']['natural_frequency_hz'], opt['constraints']['damping_ratio']
        fig = self.new(10, 5)
        ax = fig.add_subplot()
        ax.add_patch(self.matplotlib.patches.Rectangle((f_lo, z_lo), f_hi - f_lo, z_hi - z_lo, facecolor='#009E73',
                                                       alpha=0.12, edgecolor='#009E73', linewidth=1.2,
                                                       label=f'admissible: {f_lo:g}–{f_hi:g} Hz, ζ {z_lo:g}–{z_hi:g}'))
        fs, zs = [f_lo, f_hi], [z_lo, z_hi]
        for name in DESIGNS:
            axles = opt[name]['metrics']['axles']
            for side, marker in (('front', 'o'), ('rear', 's')):
                f, z = axles[side]['natural_frequency_hz'], axles[side]['damping_ratio']
                fs.append(f)
                zs.append(z)
                hollow = name == 'quarter_car'          # open markers: visible on top of the optimum's
                ax.plot(f, z, marker=marker, markersize=12 if hollow else 9, linestyle='none', color=COLORS[name],
                        markerfacecolor='none' if hollow else COLORS[name],
                        markeredgecolor=COLORS[name] if hollow else 'white', markeredgewidth=2.0 if hollow else 0.8,
                        zorder=4 if hollow else 3, label=f'{DESIGN_LABELS[name]}, {side} axle ({f:.3f} Hz, ζ {z:.3f})')
        f_pad, z_pad = 0.12 * (max(fs) - min(fs)), 0.12 * (max(zs) - min(zs))
        ax.set_xlim(min(fs) - f_pad, max(fs) + f_pad)
        ax.set_ylim(min(zs) - z_pad, max(zs) + z_pad)
        ax.set_xlabel('axle natural frequency f = √(k/m_s)/(2π) [Hz]')
        ax.set_ylabel('axle damping ratio ζ = c/(2√(k m_s)) [–]')
        fig.suptitle('Axle natural frequencies and damping ratios of the three designs')
        ax.legend(loc='center left', bbox_to_anchor=(1.02, 0.5), frameon=False)
        self.save(fig, 'axles', 'axles.png',
                  'Axle natural frequency and damping ratio of each design (front: circles, rear: squares; the '
                  'quarter-car route open) against the '
                  'admissible box of the constraints.')

    # -- section 2: roads -------------------------------------------------------------------------------

    def road_profiles(self):
        """Draw the road profiles used (elevation in mm over distance in m), as processed."""
        roads = []
        if 'synthetic_road' in self.arrays:
            roads.append(('synthetic', self.arrays['synthetic_road'], self.synthetic_title()))
        roads.append(('measured', self.arrays['measured_road'], self.measured_title()))
        fig = self.new(9, 2.9 * len(roads) + 0.6)
        axes = fig.subplots(len(roads), 1, squeeze=False)[:, 0]
        for ax, (kind, road, title) in zip(axes, roads):
            ax.plot(road['distance'], 1e3 * road['elevation'], color=ROAD_COLORS[kind], linewidth=0.8)
            ax.set_title(title, loc='left')
            ax.set_ylabel('elevation [mm]')
            ax.set_xlim(road['distance'][0], road['distance'][-1])
            ax.set_xlabel('distance along the road [m]')
        fig.suptitle('Road profiles after de-averaging and detrending (paper Fig. 3)')
        self.save(fig, 'road_profile', 'road_profile.png',
                  'The road profile(s) used, after de-averaging and detrending (paper Fig. 3).')

    def synthetic_title(self):
        """Return the synthetic road's title: class, generator, seed, spacing, length."""
        info = self.data['synthetic_road']
        gen = info['generator']
        return (f'synthetic ISO 8608 class {info["nominal"]["iso_class"]} road ({gen["method"]}, seed {gen["seed"]}, '
                f'spacing {1e3 * gen["spacing_m"]:.3g} mm, {info["length_m"]:.0f} m)')

    def measured_title(self):
        """Return the measured road's title: file, length, spacing and what was removed."""
        m = self.data['measured_road']
        fit = m['fit']
        return (f'measured road {Path(m["file"]).name} ({m["length_m"]:.0f} m at {fit["spacing_m"]:g} m; mean '
                f'{fit["mean_elevation_m"]:.3f} m and grade {fit["grade_percent"]:.3f} % removed)')

    def road_psd(self, kind: str):
        """Draw the ``kind`` road's (synthetic or measured) displacement PSD against the ISO 8608 classes."""
        from road_profile.iso8608 import ROAD_CLASSES
        if kind == 'synthetic':
            info, arr = self.data['synthetic_road'], self.arrays['synthetic_road']
            fit, pf, name = info, arr['fit'], f'synthetic class {info["nominal"]["iso_class"]} road'
        else:
            m = self.data['measured_road']
            fit, pf, name = m['fit'], self.arrays['measured_road']['fit'], f'measured road {Path(m["file"]).name}'
        fig = self.new(8.5, 5.6)
        ax = fig.add_subplot()
        n, G = pf.psd.n[1:], pf.psd.G[1:]
        keep = G > 0
        n, G = n[keep], G[keep]
        x_lo, x_hi = min(0.01, n[0]), n[-1] * 1.05
        shown = (n >= fit['n_range'][0]) & (n <= fit['n_range'][1])
        y_lo = 10 ** math.floor(math.log10(np.min(G[n <= min(x_hi, 10.0)])) - 0.5)
        y_hi = 10 ** math.ceil(math.log10(np.max(G[shown])) + 0.5)
        ax.set_xscale('log')
        ax.set_yscale('log')
        ax.set_xlim(x_lo, x_hi)
        ax.set_ylim(y_lo, y_hi)
        # ISO 8608 classes: bands between the class limits (w = 2), alternately shaded, labelled
        grid = np.geomspace(x_lo, x_hi, 200)
        n0 = fit['n0']
        names = list(ROAD_CLASSES)
        for i, cname in enumerate(names):
            c = ROAD_CLASSES[cname]
            lower = c.lower * (grid / n0) ** -2 if c.lower > 0 else np.full_like(grid, y_lo * 1e-3)
            upper = c.upper * (grid / n0) ** -2 if math.isfinite(c.upper) else np.full_like(grid, y_hi * 1e3)
            ax.fill_between(grid, lower, upper, color='0.55' if i % 2 else '0.85', alpha=0.18, linewidth=0,
                            zorder=0)
            if c.lower > 0:
                ax.plot(grid, lower, color='0.55', linewidth=0.7, zorder=1)
            # the letter where the class's centre line leaves the plot (top edge, else right edge)
            y_top = y_hi / 2.2
            n_top = n0 * math.sqrt(c.geometric_mean / y_top)
            if x_lo * 1.15 < n_top < x_hi / 1.35:
                at = (n_top, y_top)
            else:
                x_r = x_hi / 1.35
                at = (x_r, c.geometric_mean * (x_r / n0) ** -2)
            if x_lo < at[0] < x_hi and y_lo * 2 < at[1] < y_hi:
                ax.text(*at, cname, ha='center', va='center', fontsize=12, fontweight='bold', color='0.3',
                        zorder=7, bbox=dict(boxstyle='round,pad=0.15', facecolor='white', edgecolor='none',
                                            alpha=0.8))
        ax.plot(n, G, color=ROAD_COLORS[kind], linewidth=0.6, alpha=0.55, zorder=3,
                label=f'Welch PSD ({pf.psd.segments} segments of {pf.psd.segment_m:.0f} m, Hann)')
        ax.plot(pf.bands.center, pf.bands.G, 'o', color=ROAD_COLORS[kind], markeredgecolor='black',
                markersize=6, zorder=5, label=f'{pf.bands_name} band means (fitted)')
        lo, hi = fit['n_range']
        band = np.geomspace(lo, hi, 50)
        ax.plot(band, fit['Gd_n0'] * (band / n0) ** -fit['w'], color='black', linewidth=2.2, zorder=6,
                label=f'fit, w free: G_d(n0) = {fit["Gd_n0"]:.3e} m³, w = {fit["w"]:.3f}, class {fit["iso_class"]} '
                      f'(R² {fit["r2"]:.3f})')
        ax.plot(band, fit['Gd_n0_w2'] * (band / n0) ** -2.0, color='#D55E00', linewidth=1.8, linestyle='--',
                zorder=6, label=f'fit, w = 2: G_d(n0) = {fit["Gd_n0_w2"]:.3e} m³, class {fit["iso_class_w2"]} '
                                f'(R² {fit["r2_w2"]:.3f})')
        if kind == 'synthetic':
            nom = fit['nominal']
            ax.plot(grid, nom['Gd_n0'] * (grid / n0) ** -nom['w'], color='0.2', linewidth=1.0, linestyle=':',
                    zorder=4,
                    label=f'nominal class {nom["iso_class"]}: G_d(n0) = {nom["Gd_n0"]:.3e} m³, w = {nom["w"]:g}')
        for edge in (lo, hi):
            ax.axvline(edge, color='#B8860B', linewidth=0.9, linestyle='-.', zorder=2)
        ax.plot([], [], color='#B8860B', linestyle='-.', linewidth=0.9,
                label=f'band used: {lo:.4g}–{hi:.4g} cycles/m (ISO 0.011–2.83, as resolved)')
        ax.set_xlabel('spatial frequency n [cycles/m]')
        ax.set_ylabel('displacement PSD G_d(n) [m³]')
        ax.set_title(f'{name}: displacement PSD, ISO 8608 classes A–H (w = 2) shaded')
        ax.legend(loc='lower left')
        figno = '4' if kind == 'synthetic' or 'synthetic_road' not in self.arrays else '5'
        self.save(fig, f'road_psd_{kind}', f'road_psd_{kind}.png',
                  f'Displacement PSD of the {name} on log-log axes with the ISO 8608 class bands, the fitted '
                  f'lines, the band used and the class (paper Fig. {figno}).')

    # -- section 3: transfer function and PSDs ----------------------------------------------------------

    def frequency_response(self):
        """Draw the designs' seat acceleration |H| and PSDs over the optimiser's frequency grid."""
        c = self.arrays['frequency_domain']
        f = c['freq_hz']
        m = {name: self.data['optimize'][name]['metrics'] for name in DESIGNS}
        checks = self.data['frequency_domain']['checks']
        fig = self.new(11, 7.6)
        axes = fig.subplots(2, 2)
        panels = [
            (axes[0, 0], 'seat_accel_frf_abs', '|H| seat acceleration / front-wheel road [(m/s²)/m]',
             '(a) transfer characteristic of the seat acceleration',
             lambda n: f'{DESIGN_LABELS[n]}'),
            (axes[0, 1], 'seat_accel_psd', 'seat acceleration PSD [(m/s²)²/Hz]', '(b) seat acceleration PSD',
             lambda n: f'{DESIGN_LABELS[n]}: a_w = {m[n]["seat_aw"]:.4f} m/s²'),
            (axes[1, 0], 'front_tire_load_psd', 'front dynamic tyre load PSD [N²/Hz]',
             '(c) front dynamic tyre load PSD',
             lambda n: f'{DESIGN_LABELS[n]}: RDL rms {m[n]["front_rdl_rms"]:.4f} '
                       f'({checks[n]["front_tire_load_rms_n"]:.0f} N rms)'),
            (axes[1, 1], 'rear_tire_load_psd', 'rear dynamic tyre load PSD [N²/Hz]',
             '(d) rear dynamic tyre load PSD',
             lambda n: f'{DESIGN_LABELS[n]}: RDL rms {m[n]["rear_rdl_rms"]:.4f} '
                       f'({checks[n]["rear_tire_load_rms_n"]:.0f} N rms)'),
        ]
        for ax, key, ylabel, title, label in panels:
            for name in DESIGNS:
                ax.loglog(f, c[name][key], color=COLORS[name], label=label(name),
                          linestyle='--' if name == 'quarter_car' else '-')
            ax.set_xlim(f[0], f[-1])
            top = max(np.max(c[name][key]) for name in DESIGNS)
            ax.set_ylim(top * 1e-5, top * 3)
            ax.set_xlabel('frequency f [Hz]')
            ax.set_ylabel(ylabel)
            ax.set_title(title, loc='left')
            ax.legend(loc='lower center' if key == 'seat_accel_frf_abs' else 'lower left')
            ax.grid(True, which='minor', alpha=0.12)
        p = self.run.problem
        fig.suptitle(f'Before and after optimisation: {p.speed_kmh:g} km/h on {self.run.design_road["label"]} '
                     f'(paper Fig. 8)')
        self.save(fig, 'frequency_response', 'frequency_response.png',
                  'Transfer characteristic of the seat acceleration per metre of front-wheel road, and the PSDs '
                  'of the seat acceleration and the dynamic tyre loads of the three designs (paper Fig. 8 a–c).')

    # -- section 4: time histories ----------------------------------------------------------------------

    #: Length of the zoomed window of the time histories, s (around the worst second).
    ZOOM_S = 5.0

    def _history_panels(self, fig, series: dict, colors: dict, labels: dict, stats: dict, travel: float):
        """Draw four rows of time histories into ``fig`` and return the left column's axes.

        The rows are seat acceleration, running a_w, rear RDL, rear deflection: the whole ride on
        the left, a ZOOM_S window around the first series' MTVV on the right (when the ride is long
        enough). In each panel the trace with the larger RMS is drawn behind.
        """
        from matplotlib.lines import Line2D
        order = list(series)
        t_end = max(series[k]['t'][-1] for k in order)
        first = series[order[0]]
        zoom = t_end > 2.5 * self.ZOOM_S
        if zoom:
            i_peak = int(np.nanargmax(first['running_rms']))
            t_peak = float(first['t'][i_peak])          # the running window is the second before
            z0 = min(max(0.0, t_peak - 0.6 * self.ZOOM_S), max(0.0, t_end - self.ZOOM_S))
            window = (z0, z0 + self.ZOOM_S)
            grid = fig.subplots(4, 2, sharex='col', sharey='row', gridspec_kw={'width_ratios': [2.2, 1]})
            left, right = grid[:, 0], grid[:, 1]
        else:
            left, right = fig.subplots(4, 1, sharex=True), None
        rows = [('seat_accel', 'seat accel. [m/s²]', 1.0, lambda st: f'rms {st["seat_rms"]:.3f} m/s²', 'seat_rms'),
                ('running_rms', 'running a_w [m/s²]', 1.0,
                 lambda st: f'a_w {st["aw"]:.3f}, MTVV {st["mtvv"]:.3f} m/s²', 'aw'),
                ('rear_rdl', 'rear RDL [–]', 1.0, lambda st: f'rms {st["rdl_rms"]:.3f}', 'rdl_rms'),
                ('rear_deflection', 'rear deflection [mm]', 1e3,
                 lambda st: f'3σ {1e3 * st["defl_3sigma"]:.1f} mm', 'defl_3sigma')]
        for r, (key, ylabel, scale, text, rank) in enumerate(rows):
            present = [k for k in order if key in series[k]]
            # larger RMS behind, so that the smaller trace stays visible on top of it
            drawn = sorted(present, key=lambda k: -np.nan_to_num(stats[k][rank]))
            for ax in (left[r],) + ((right[r],) if zoom else ()):
                for k in drawn:
                    s_ = series[k]
                    t = s_['t'] if key in ('seat_accel', 'running_rms') else s_.get('axles_t', s_['t'])
                    if key == 'running_rms':
                        ax.plot(t, s_[key], color=colors[k], linewidth=1.5)
                        ax.axhline(stats[k]['aw'], color=colors[k], linewidth=1.0, linestyle=':')
                    else:
                        ax.plot(t, scale * s_[key], color=colors[k], linewidth=0.8 if ax is left[r] else 1.2)
                if key == 'rear_rdl':
                    ax.axhline(-1.0, color='#D55E00', linewidth=1.0, linestyle='--')
                if key == 'rear_deflection':
                    for sign in (1, -1):
                        ax.axhline(sign * 1e3 * travel, color='#D55E00', linewidth=1.0, linestyle='--')
            left[r].set_ylabel(ylabel)
            if not present:
                left[r].text(0.5, 0.5, 'not in the bag (/vehicle/axles, /vehicle/static_tire_load)',
                             transform=left[r].transAxes, ha='center', va='center', color='0.4')
                continue
            for i, k in enumerate(present):
                left[r].text(0.008, 0.96 - 0.17 * i, f'{labels[k]}: {text(stats[k])}', transform=left[r].transAxes,
                             ha='left', va='top', color=colors[k], fontsize=9, fontweight='bold',
                             bbox=dict(boxstyle='square,pad=0.15', facecolor='white', edgecolor='none', alpha=0.85))
            lo, hi = left[r].get_ylim()
            if key == 'running_rms':
                lo = 0.0
            left[r].set_ylim(lo, hi + 0.17 * len(present) / 0.8 * (hi - lo))      # room for the values
        left[-1].set_xlim(0, t_end)
        left[-1].set_xlabel('time [s]')
        if zoom:
            right[-1].set_xlim(*window)
            right[-1].set_xlabel('time [s]')
            right[0].set_title(f'zoom {window[0]:.1f}–{window[1]:.1f} s: the worst second', fontsize=10, loc='left')
            for ax in left:
                ax.axvspan(*window, color='#F0E442', alpha=0.25, linewidth=0, zorder=0)
        handles = [Line2D([], [], color=colors[k], linewidth=2.2, label=labels[k]) for k in order]
        handles += [Line2D([], [], color=colors[order[0]], linestyle=':', label='overall a_w'),
                    Line2D([], [], color='#D55E00', linestyle='--',
                           label=f'lift-off (RDL = −1); allowable travel ±{1e3 * travel:g} mm')]
        fig.legend(handles=handles, loc='outside lower center', ncol=len(handles), frameon=False)
        return left

    def time_histories(self):
        """Draw the plotted designs' time histories over the report's road (paper Fig. 10)."""
        td = self.data['time_domain']
        series = {n: self.arrays['time_domain'][n] for n in TD_PLOTTED}
        stats = {}
        for n in TD_PLOTTED:
            r = td['designs'][n]
            stats[n] = {'seat_rms': r['seat_accel_rms'], 'aw': r['seat_aw'], 'mtvv': r['seat_mtvv'],
                        'rdl_rms': r['rdl']['rear']['rms'], 'defl_3sigma': r['deflection']['rear']['three_sigma']}
        fig = self.new(12, 9)
        self._history_panels(fig, series, COLORS, DESIGN_LABELS, stats, td['allowable_travel_m'])
        ref = td['designs']['reference']
        road = Path(self.run.road_text).name if self.run.kind == 'file' else (
            f'synthetic class {self.run.road_what} road, seed {ref["road"]["generator"]["seed"]}')
        fig.suptitle(f'Time histories before and after optimisation (paper Fig. 10)\n'
                     f'{ref["speed_kmh"]:g} km/h over {road}, {ref["duration_s"]:g} s at {ref["fs_hz"]:g} Hz; '
                     f'running a_w: W_k-weighted, τ = 1 s (dotted: overall a_w)')
        self.save(fig, 'time_histories', 'time_histories.png',
                  'Seat acceleration, its running W_k-weighted RMS (τ = 1 s; dotted: overall a_w), rear relative '
                  'dynamic load and rear suspension deflection over the chosen road, reference against optimum '
                  '(paper Fig. 10).')

    # -- section 5: sensitivity maps ----------------------------------------------------------------------

    def sensitivity(self, which: str):
        """Draw the seat a_w and front and rear RDL rms maps over (front, rear) ``which`` (stiffness or damping)."""
        s = self.data['optimize']['sensitivity'][which]
        best = self.data['optimize']['sensitivity']['optimum']
        xk, yk = s['x'], s['y']
        scale, unit, sym = (1e-3, 'kN/m', 'k') if which == 'stiffness' else (1.0, 'N s/m', 'c')
        x, y = np.asarray(s[xk]) * scale, np.asarray(s[yk]) * scale
        feasible = np.asarray(s['response_feasible'], dtype=bool)
        fig = self.new(12, 4.8)
        axes = fig.subplots(1, 3)
        metrics = (('seat_aw', 'seat a_w [m/s²]', 'viridis'), ('front_rdl_rms', 'front RDL rms [–]', 'magma'),
                   ('rear_rdl_rms', 'rear RDL rms [–]', 'magma'))
        from matplotlib.lines import Line2D
        from matplotlib.patches import Patch
        for ax, (key, label, cmap) in zip(axes, metrics):
            Z = np.asarray(s[key]).T                    # rows: front (x) -> transpose so y is the rear value
            cf = ax.contourf(x, y, Z, levels=14, cmap=cmap)
            cl = ax.contour(x, y, Z, levels=cf.levels[1::2], colors='white', linewidths=0.6, alpha=0.8)
            ax.clabel(cl, fontsize=8.5, fmt='%.3f', inline=True)
            cb = fig.colorbar(cf, ax=ax, shrink=0.95, pad=0.02)
            cb.set_label(label)
            if not feasible.all():
                bad = (~feasible).T.astype(float)
                hs = ax.contourf(x, y, bad, levels=[0.5, 1.5], colors='none', hatches=['///'])
                hs.set_edgecolor('white')
                hs.set_linewidth(0)
                ax.contour(x, y, bad, levels=[0.5], colors='white', linewidths=1.8)
            ax.plot(best[xk] * scale, best[yk] * scale, marker='*', markersize=18, color=COLORS['optimum'],
                    markeredgecolor='white', markeredgewidth=1.3, linestyle='none', clip_on=False, zorder=10)
            ax.set_xlabel(f'front {which} {sym}_f [{unit}]')
            ax.set_ylabel(f'rear {which} {sym}_r [{unit}]')
            ax.set_title(label.split(' [')[0], loc='left')
            ax.grid(False)
        cons = self.data['optimize']['constraints']
        handles: list[Artist] = [Line2D([], [], marker='*', markersize=14, linestyle='none', color=COLORS['optimum'],
                          markeredgecolor='white',
                          label='half-car optimum' if self.data['optimize']['optimum']['feasible']
                          else 'half-car result: least-violating design (none is feasible)')]
        limits = (f'3σ deflection ≤ {1e3 * cons["deflection_3sigma_max_m"]:g} mm, 3σ RDL ≤ {cons["rdl_3sigma_max"]:g}')
        if feasible.all():
            handles.append(Patch(facecolor='none', edgecolor='none', label=f'whole map feasible ({limits})'))
        else:
            handles.append(Patch(facecolor='0.75', edgecolor='black', hatch='///',
                                 label=f'infeasible: violates {limits} '
                                       f'({100 * (1 - feasible.mean()):.0f} % of the map)'))
        fig.legend(handles=handles, loc='outside lower center', ncol=2, frameon=False)
        if which == 'stiffness':
            where = (f'k over f = {cons["natural_frequency_hz"][0]:g}–{cons["natural_frequency_hz"][1]:g} Hz, '
                     f'damping at the optimum (c_f {best["front_suspension_damping"]:.0f}, '
                     f'c_r {best["rear_suspension_damping"]:.0f} N s/m)')
            figno = '6'
        else:
            where = (f'c over ζ = {cons["damping_ratio"][0]:g}–{cons["damping_ratio"][1]:g}, stiffness at the optimum '
                     f'(k_f {best["front_suspension_stiffness"] / 1e3:.2f}, '
                     f'k_r {best["rear_suspension_stiffness"] / 1e3:.2f} kN/m)')
            figno = '7'
        fig.suptitle(f'Sensitivity to {which}: {where} (paper Fig. {figno})')
        self.save(fig, f'sensitivity_{which}', f'sensitivity_{which}.png',
                  f'Seat a_w and RMS relative dynamic load over (front, rear) {which}; the optimum is marked, '
                  f'hatched cells violate the 3σ deflection or RDL constraint (paper Fig. {figno}).')

    # -- section 6: speed sweep -------------------------------------------------------------------------

    def speed_sweep(self):
        """Draw the designs' seat a_w (m/s^2) against speed, per road and method (paper Fig. 15)."""
        sw = self.data['optimize']['speed_sweep']
        v = sw['speeds_kmh']
        fig = self.new(9, 5.6)
        ax = fig.add_subplot()
        styles: tuple[tuple[str, LineStyleType, str | None, str], ...] = (
                  ('measured_time_domain', '-', 'o', 'measured road, time domain'),
                  ('iso_time_domain', '--', 's', 'synthetic road, time domain'),
                  ('iso_frequency_domain', ':', None, 'ISO spectrum, frequency domain'))
        for name in DESIGNS:
            for key, ls, marker, _ in styles:
                ax.plot(v, sw[key]['seat_aw'][name], color=COLORS[name], linestyle=ls, marker=marker,
                        markersize=5, linewidth=1.8 if ls == '-' else 1.4)
        from matplotlib.lines import Line2D
        design_legend = ax.legend(handles=[Line2D([], [], color=COLORS[n], linewidth=2.5, label=DESIGN_LABELS[n])
                                           for n in DESIGNS], loc='upper left', title='design')
        ax.add_artist(design_legend)
        measured = Path(sw['measured_time_domain']['road']['file']).name
        labels = {'measured_time_domain': f'measured road ({measured}), time domain',
                  'iso_time_domain': f'synthetic road (seed {sw["iso_time_domain"]["road"]["seed"]}), time domain',
                  'iso_frequency_domain': 'design spectrum, frequency domain'}
        ax.legend(handles=[Line2D([], [], color='0.3', linestyle=ls, marker=mk, label=labels[key])
                           for key, ls, mk, _ in styles], loc='lower right', title='road and method')
        ax.set_xlabel('speed [km/h]')
        ax.set_ylabel('seat a_w (W_k) [m/s²]')
        ax.set_ylim(bottom=0)
        ax.set_xlim(0, max(v) * 1.05)
        ax.set_title('Seat a_w against speed, measured road against synthetic road (paper Fig. 15)')
        self.save(fig, 'speed_sweep', 'speed_sweep.png',
                  'Seat a_w against speed for the three designs: time domain over the measured road (solid) and '
                  'over a synthetic road of the design spectrum (dashed), frequency domain on the design spectrum '
                  '(dotted) (paper Fig. 15).')

    # -- section 7: road against seat acceleration ----------------------------------------------------

    def road_vs_seat(self, zoom: bool):
        """Draw the road's and the designs' seat acceleration PSDs together (``zoom``: the low frequencies only)."""
        c = self.arrays['frequency_domain']
        checks = self.data['frequency_domain']['checks']
        f = c['freq_hz']
        fig = self.new(8.5, 5.4)
        ax = fig.add_subplot()
        ax.plot(f, c['road_accel_psd'], color=ROAD_COLORS['road_accel'], linewidth=2.2,
                label='road (front wheel) vertical acceleration')
        for name in DESIGNS:
            ax.plot(f, c[name]['seat_accel_psd'], color=COLORS[name],
                    linestyle='--' if name == 'quarter_car' else '-',
                    label=f'seat, {DESIGN_LABELS[name]} (peak {checks[name]["seat_accel_psd_peak_hz"]:.2f} Hz)')
        ax.set_xlabel('frequency f [Hz]')
        ax.set_ylabel('acceleration PSD [(m/s²)²/Hz]')
        if zoom:
            lo, hi = 0.5, 10.0
            inside = (f >= lo) & (f <= hi)
            top = max(np.max(c[n]['seat_accel_psd'][inside]) for n in DESIGNS)
            ax.set_xlim(0, hi)
            ax.set_ylim(0, 1.25 * top)
            ax.set_title('Low-frequency zoom, linear axes (paper Fig. 14)')
            key, name, caption = 'road_vs_seat_zoom', 'road_vs_seat_psd_zoom.png', \
                'Low-frequency zoom of the figure above on linear axes: the body and seat modes (paper Fig. 14).'
        else:
            ax.set_xscale('log')
            ax.set_yscale('log')
            ax.set_xlim(f[0], f[-1])
            ax.grid(True, which='minor', alpha=0.12)
            top = max(np.max(c['road_accel_psd']), max(np.max(c[n]['seat_accel_psd']) for n in DESIGNS))
            ax.set_ylim(top * 1e-7, top * 3)
            ax.set_title('Road acceleration PSD against seat acceleration PSD (paper Fig. 13)')
            key, name, caption = 'road_vs_seat', 'road_vs_seat_psd.png', \
                'PSD of the road acceleration under the front wheel against the seat acceleration PSD of the three ' \
                'designs, frequency domain on the design spectrum (paper Fig. 13).'
        p = self.run.problem
        ax.legend(loc='upper right' if zoom else 'lower right',
                  title=f'{p.speed_kmh:g} km/h, {self.run.design_road["label"]}')
        self.save(fig, key, name, caption)

    # -- section 8: bags --------------------------------------------------------------------------------

    def bag_histories(self):
        """Draw the recorded bags' seat acceleration and running a_w time histories."""
        bags = self.data['bags']
        series = self.arrays['bags']
        colors = bag_colors(series)
        stats = {}
        for label, r in bags.items():
            stats[label] = {'seat_rms': r['unweighted_rms'], 'aw': r['aw'], 'mtvv': r['mtvv'],
                            'rdl_rms': r.get('rdl', {}).get('rear', {}).get('rms', math.nan),
                            'defl_3sigma': r.get('deflection', {}).get('rear', {}).get('three_sigma', math.nan)}
        fig = self.new(12, 9)
        axes = self._history_panels(fig, series, colors, {k: k for k in series}, stats,
                                    self.data['time_domain']['allowable_travel_m'])
        axes[0].set_ylabel('seat accel. − mean [m/s²]')
        axes[-1].set_xlabel('time since the first seat sample [s]')
        fig.suptitle('Recorded drives: ' + ', '.join(f'{k} ({Path(os.path.normpath(b["path"])).name})'
                                                     for k, b in bags.items()))
        self.save(fig, 'bag_histories', 'bag_time_histories.png',
                  'Seat acceleration (mean, i.e. gravity, removed), running W_k-weighted RMS (τ = 1 s), rear RDL '
                  'and rear deflection recorded in the bags.')

