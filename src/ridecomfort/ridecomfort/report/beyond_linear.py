"""The report's nonlinear section: the linear and the nonlinear model over the same rough road.

The reference design (the vehicle file) rides a rough road -- ISO 8608 class
:data:`ROUGH_CLASS` at :data:`ROUGH_SPEED_KMH`, where the wheels do leave the ground -- once
with the nonlinear model (the file's elements; tyres that cannot pull if it has none) and once
with the linear model, on the same samples: the code of ``ridecomfort simulate --model
nonlinear`` (:func:`ride_analysis.summaries.simulate_ride`), whose command line the section
prints. The figure shows the total tyre load and the suspension deflection of both models per
axle over the window with the most lift-off, lift-off intervals shaded; the table the event
statistics (:func:`comfort_eval.events.axle_safety`) and the RDL of both models.

Three hooks in :mod:`.build`: :func:`compute_nonlinear` after the run, :func:`draw_nonlinear`
after the figures, :func:`section_nonlinear` after the document (placed before its last
section, "How this was computed").
"""

from __future__ import annotations

from pathlib import Path
import time

import numpy as np

from ride_common.constants import AXLES

from .formatting import fmt, num

#: The rough road and speed of the comparison (the issue's "class E at 40 km/h").
ROUGH_CLASS = 'E'
ROUGH_SPEED_KMH = 40.0
#: Ride length when the report gives none, s.
DURATION_S = 20.0
#: Length of the window the figure shows, s.
WINDOW_S = 3.0
FIGURE_FILE = 'nonlinear_tire_load.png'
COLORS = {'nonlinear': '#0072B2', 'linear': '#E69F00', 'lift_off': '#D55E00'}


def compute_nonlinear(run) -> None:
    """Ride the reference design over the rough road with both models.

    Into ``run.data['nonlinear']`` (the ``simulate`` result, its command) and
    ``run.arrays['nonlinear']`` (the series drawn).
    """
    from halfcar_model.elements import nonlinear_model_elements
    from halfcar_model.vehicle import load_vehicle_model
    from ride_analysis.summaries import simulate_ride
    from road_profile.roads import parse_road
    t0 = time.perf_counter()
    a = run.args
    model = load_vehicle_model(a.vehicle, a.node, 'nonlinear')
    elements = nonlinear_model_elements(model.elements)
    duration = a.duration_s or DURATION_S
    road = parse_road(f'iso:{ROUGH_CLASS}')
    simulated = simulate_ride(model.vehicle, road, ROUGH_SPEED_KMH, a.fs, duration, a.seed,
                              elements=elements)
    drive, result = simulated.drive, simulated.as_dict()
    argv = ['simulate', *run.vehicle_argv('reference'), '--model', 'nonlinear',
            '--road', road.text, '--speed-kmh', num(ROUGH_SPEED_KMH), '--fs', num(a.fs),
            '--seed', str(a.seed), '--duration-s', num(duration), '--json']
    run.command('simulate_nonlinear', argv)
    ride, linear = drive.ride, drive.linear_ride
    series = {'t': ride.t}
    for axle in AXLES:
        G = float(getattr(model.vehicle, f'{axle}_static_load'))
        e = elements.axle(axle)
        series[axle] = {
            'tire_load_nonlinear': ride.events[f'{axle}_tire_force'],
            'tire_load_linear': G + linear.outputs[f'{axle}_tire_load'],
            'deflection_nonlinear': ride.outputs[f'{axle}_deflection'],
            'deflection_linear': linear.outputs[f'{axle}_deflection'],
            'lifted': ride.events[f'{axle}_tire_contact'] == 0.0,
            'static_load': G,
            'bump_travel': e.bump_stop_travel if e.has_bump_stop else None,
            'rebound_travel': e.rebound_stop_travel if e.has_rebound_stop else None}
    run.arrays['nonlinear'] = series
    run.data['nonlinear'] = {'road': road.text, 'speed_kmh': ROUGH_SPEED_KMH,
                             'duration_s': duration, 'fs_hz': a.fs, 'seed': a.seed,
                             'result': result, 'window_s': list(_window(series, a.fs))}
    run.data.setdefault('timing_s', {})['nonlinear model'] = time.perf_counter() - t0


def _window(series: dict, fs: float) -> tuple[float, float]:
    """Return the WINDOW_S window, s, with the most lift-off samples on both axles (the first if none)."""
    t = series['t']
    n = min(t.size, max(2, int(round(WINDOW_S * fs))))
    lifted = np.sum([series[axle]['lifted'] for axle in AXLES], axis=0, dtype=float)
    counts = np.convolve(lifted, np.ones(n), mode='valid')
    i = int(np.argmax(counts)) if counts.size else 0
    return float(t[i]), float(t[min(i + n - 1, t.size - 1)])


def _intervals(mask: np.ndarray, t: np.ndarray):
    """Return the (start, end) times of the runs of True in ``mask`` (each sample covers dt)."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    dt = t[1] - t[0] if t.size > 1 else 0.0
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return [(t[i], t[j - 1] + dt) for i, j in zip(starts, ends)]


def draw_nonlinear(run, out: Path) -> dict:
    """Draw the figure in the report's style and return its ``made`` entries (key -> (file, caption)).

    One row of tyre load and one of deflection per axle over the window.
    """
    if 'nonlinear' not in run.arrays:
        return {}
    from .figures import STYLE, Figures
    figs = Figures(run, out)
    with figs.matplotlib.rc_context(STYLE):
        _draw(figs, run.arrays['nonlinear'], run.data['nonlinear'])
    return figs.made


def _draw(figs, s: dict, info: dict):
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    t = s['t']
    lo, hi = info['window_s']
    sel = (t >= lo) & (t <= hi)
    fig = figs.new(12, 9)
    axes = fig.subplots(4, 1, sharex=True)
    safety = info['result']['safety']
    for k, axle in enumerate(AXLES):
        a = s[axle]
        load_ax, defl_ax = axes[2 * k], axes[2 * k + 1]
        for ax in (load_ax, defl_ax):
            for start, end in _intervals(a['lifted'][sel], t[sel]):
                ax.axvspan(start, end, color=COLORS['lift_off'], alpha=0.18, linewidth=0,
                           zorder=0)
        for ax, key, scale in ((load_ax, 'tire_load', 1e-3), (defl_ax, 'deflection', 1e3)):
            ax.plot(t[sel], scale * a[f'{key}_linear'][sel], color=COLORS['linear'],
                    linewidth=1.0)
            ax.plot(t[sel], scale * a[f'{key}_nonlinear'][sel], color=COLORS['nonlinear'],
                    linewidth=1.3)
        load_ax.axhline(0.0, color='0.3', linewidth=0.8)
        load_ax.axhline(1e-3 * a['static_load'], color='0.5', linewidth=0.8, linestyle=':')
        load_ax.set_ylabel(f'{axle} tyre load [kN]')
        for travel, sign in ((a['bump_travel'], -1), (a['rebound_travel'], 1)):
            if travel is not None:
                defl_ax.axhline(sign * 1e3 * travel, color='0.3', linewidth=0.9, linestyle='--')
        defl_ax.set_ylabel(f'{axle} deflection [mm]')
        e = safety[axle]
        load_ax.set_title(f'{axle}: off the ground {100 * e["lift_off_fraction"]:.1f} % of the '
                          f'ride in {e["lift_off_events"]} lift-offs (linear estimate, RDL ≤ −1: '
                          f'{100 * e["lift_off_fraction_linear"]:.1f} %); RDL rms '
                          f'{e["rdl_rms"]:.3f} nonlinear, {e["rdl_rms_linear"]:.3f} linear',
                          fontsize=10, loc='left')
    axes[-1].set_xlim(lo, hi)
    axes[-1].set_xlabel('time [s]')
    handles = [Line2D([], [], color=COLORS['nonlinear'], linewidth=2, label='nonlinear model'),
               Line2D([], [], color=COLORS['linear'], linewidth=2, label='linear model'),
               Patch(color=COLORS['lift_off'], alpha=0.25,
                     label='wheel off the ground (nonlinear)'),
               Line2D([], [], color='0.5', linestyle=':', label='static load')]
    if any(s[axle][f'{kind}_travel'] is not None for axle in AXLES
           for kind in ('bump', 'rebound')):
        handles.append(Line2D([], [], color='0.3', linestyle='--', label='stop contact travel'))
    fig.legend(handles=handles, loc='outside lower center', ncol=len(handles), frameon=False)
    road = info['road'].split(':')[1]
    fig.suptitle(f'Linear against nonlinear model: reference design, {info["speed_kmh"]:g} km/h '
                 f'over a synthetic class {road} road (seed {info["seed"]}), '
                 f'{lo:.1f}–{hi:.1f} s of {info["duration_s"]:g} s at {info["fs_hz"]:g} Hz')
    figs.save(fig, 'nonlinear', FIGURE_FILE,
              'Total tyre load and suspension deflection of the reference design per axle, '
              'nonlinear model (the elements of the vehicle file, or tyres that cannot pull if it '
              'has none) against the linear model on the same rough road; shaded: the wheel off '
              f'the ground in the nonlinear model; the {WINDOW_S:g} s with the most lift-off.')


def section_nonlinear(d, run, made) -> None:
    """Add the section to the document ``d``, before its last section (the method section)."""
    if 'nonlinear' not in run.data:
        return
    start = len(d.blocks)
    info = run.data['nonlinear']
    r = info['result']
    s = r['safety']
    d.h(2, 'Beyond the linear model: lift-off and stops')
    present = '; '.join(f'{axle}: {", ".join(e).replace("_", " ") or "none"}'
                        for axle, e in s['elements'].items())
    d.p(f'The reference design over a synthetic ISO 8608 class {info["road"].split(":")[1]} road '
        f'(seed {info["seed"]}) at {info["speed_kmh"]:g} km/h, {info["duration_s"]:g} s at '
        f'{info["fs_hz"]:g} Hz, with the nonlinear model (elements: {present}) and with the '
        f'linear model on the same samples. The linear model lets the tyre pull on the road; its '
        f'RDL ≤ −1 estimates the time off the ground, which the nonlinear model counts (the tyre '
        f'load is then exactly 0).')
    rows = [
        ['wheel off the ground, nonlinear [% of the ride]']
        + [fmt(100 * s[a]['lift_off_fraction'], '.2f') for a in AXLES],
        ['lift-off events']
        + [str(s[a]['lift_off_events']) for a in AXLES],
        ['longest lift-off [s]'] + [fmt(s[a]['longest_lift_off_s'], '.3f') for a in AXLES],
        ['RDL ≤ −1, linear estimate [% of the ride]']
        + [fmt(100 * s[a]['lift_off_fraction_linear'], '.2f') for a in AXLES],
        ['min tyre load, nonlinear [N]'] + [fmt(s[a]['min_tire_load_N'], '.1f') for a in AXLES],
        ['bump stop contact [% of the ride]']
        + [fmt(100 * s[a]['bump_stop_fraction'], '.2f') for a in AXLES],
        ['rebound stop contact [% of the ride]']
        + [fmt(100 * s[a]['rebound_stop_fraction'], '.2f') for a in AXLES],
        ['max stop force [N]'] + [fmt(s[a]['max_stop_force_N'], '.1f') for a in AXLES],
        ['RDL rms, nonlinear [–]'] + [fmt(s[a]['rdl_rms'], '.4f') for a in AXLES],
        ['RDL rms, linear [–]'] + [fmt(s[a]['rdl_rms_linear'], '.4f') for a in AXLES],
        ['deflection max |x|, nonlinear [mm]']
        + [fmt(1e3 * r[f'{a}_deflection_max'], '.2f') for a in AXLES],
    ]
    d.table('nonlinear', 'linear against nonlinear model on the rough road (`ridecomfort '
                         'simulate --model nonlinear`)', ['quantity', 'front', 'rear'], rows)
    d.figure(made, 'nonlinear')
    d.p('The command that prints these numbers:')
    d.code(run.data['commands']['simulate_nonlinear'])
    section = d.blocks[start:]
    del d.blocks[start:]
    last = max((i for i, b in enumerate(d.blocks) if b[0] == 'h' and b[1] == 2),
               default=len(d.blocks))
    d.blocks[last:last] = section
