"""Suspension health across a fleet (``ridecomfort fleet health``).

Every drive is identified road-free, each vehicle against its own baseline.

Each bag is one Dask task (:mod:`ride_analysis.cluster`, as ``bag analyze-many``): road-free
identification of that drive alone (:func:`ride_analysis.roadfree.identify_road_free`; the bag
needs the body IMUs and the hub IMUs or the suspension travel), run where the workers are. The
vehicle is the bag's ``vehicle_id`` in metadata.yaml ``custom_data`` (the recorder's
``custom_data`` parameter writes it), else the name of the folder the bag is in; the date is the
bag's first message. A bag that cannot be identified is a failure with the reason; the others
go on.

Per vehicle and parameter, in the order of the drives' dates: the baseline is the vehicle's
first ``baseline_drives`` drives (their mean in logarithms, weighted by their variances), and
each drive's ``change`` is value / baseline - 1. Its 95 % interval combines the drive's
statistical interval with the baseline's uncertainty (the larger of the weighted mean's and the
baseline drives' own scatter). The sensors' calibration is the same on every drive of a vehicle,
so it cancels in the change: the statistical intervals (``interval_95_statistical``) are the
ones that count here. A parameter whose change interval lies wholly beyond +-``tolerance`` is an
alert.

Files (in ``out``): ``health.parquet`` and ``health.csv`` (:data:`HEALTH_COLUMNS`, one row per
drive and parameter, ordered by vehicle, date, parameter), ``alerts.csv`` and ``alerts.parquet`` (the
rows alerted, with the change interval and the tolerance), ``health_<vehicle>.png`` (per vehicle each
parameter against date with its intervals, the baseline and the tolerance band) and
``health.json`` (the summary, the failures, the warnings per drive).
"""

from __future__ import annotations

import contextlib
import datetime
import math
from pathlib import Path
import re
import time

import numpy as np

from halfcar_model.vehicle import SUSPENSION_NAMES
from ride_common.constants import NS_PER_S

from .identification import FIT_BAND
from .least_squares import Z_95

#: The health table's columns and types, in order (the issue's contract).
HEALTH_COLUMNS = (
    ('vehicle_id', str),
    ('bag', str),
    ('start_time', str),
    ('parameter', str),
    ('value', float),
    ('lo95', float),
    ('hi95', float),
    ('baseline', float),
    ('change', float),
)
#: alerts.csv: the health columns and the change's interval against the tolerance.
ALERT_COLUMNS = HEALTH_COLUMNS + (('change_lo95', float), ('change_hi95', float), ('tolerance', float))
TOLERANCE = 0.1
BASELINE_DRIVES = 3


def bag_location(path) -> Path:
    """Return where the bag is.

    It is the directory of a metadata.yaml or of a file of a bag directory, else the path itself (a
    bag directory, or a bare .mcap).
    """
    p = Path(path).absolute()
    if p.name == 'metadata.yaml' or (p.is_file() and (p.parent / 'metadata.yaml').is_file()):
        return p.parent
    return p


def bag_identity(path, custom_data=None, start_ns=None) -> tuple[str, int | None]:
    """Return a bag's (vehicle id, first message time in ns).

    The vehicle id is metadata.yaml ``custom_data`` ``vehicle_id``, else the folder the bag is in
    (read from the bag unless ``custom_data`` is given).
    """
    if custom_data is None:
        from ride_bag import BagReader

        with BagReader(path) as bag:
            custom_data, start_ns = bag.custom_data or {}, bag.start_ns
    vehicle = str(custom_data.get('vehicle_id') or '').strip()
    if not vehicle:
        vehicle = bag_location(path).parent.name or 'unknown'
    return vehicle, start_ns


def iso_time(ns: int | None) -> str | None:
    """UTC ISO 8601 of an epoch time in ns (None for None)."""
    if ns is None:
        return None
    t = datetime.datetime.fromtimestamp(ns // NS_PER_S, tz=datetime.timezone.utc)
    return t.replace(microsecond=(ns % NS_PER_S) // 1000).isoformat().replace('+00:00', 'Z')


def _failed(path: str, reason: str | None) -> dict:
    return {'bag': path, 'vehicle_id': None, 'start_ns': None, 'status': 'failed', 'error': reason}


def identify_one(path: str, vehicle, parameters, band, sensors: str) -> dict:
    """Run one bag's task: its vehicle, date and road-free identification.

    A bag that cannot be identified is a failed result naming the reason (the task itself never
    fails, so one bad bag stops nothing).
    """
    from .cluster import error_line
    from .roadfree import identify_road_free
    from .wheel_drive import read_wheel_drive

    out = _failed(path, None)
    # a bag's failure is that bag's result, not the fleet's
    try:
        wd = read_wheel_drive(path, None, sensors)
    except Exception as exc:
        out['error'] = error_line(exc)
        with contextlib.suppress(Exception):  # whose bag it was, where that can be read
            out['vehicle_id'], out['start_ns'] = bag_identity(path)
        return out
    out['vehicle_id'], out['start_ns'] = bag_identity(path, wd.custom_data, wd.start_ns)
    try:
        r = identify_road_free(vehicle, [wd], parameters, band)
    except Exception as exc:
        out['error'] = error_line(exc)
        return out
    out.update(
        status='ok',
        parameters=r.parameters,
        value=r.identified,
        interval=r.interval_95_statistical,
        log_sd=r.log_sd_statistical,
        fit_statistic=r.fit_statistic,
        sensor_gain={k: g['value'] for k, g in r.sensor_gain.items()},
        warnings=r.warnings,
    )
    return out


def baseline(values, log_sd) -> tuple[float, float]:
    """Return (baseline, its log standard deviation) of a vehicle's baseline drives.

    The baseline is the mean of the logarithms weighted by 1 / sd^2; its uncertainty the larger of
    the weighted mean's and the drives' own scatter about it (standard error).
    """
    x, s = np.log(np.asarray(values, dtype=float)), np.maximum(np.asarray(log_sd, dtype=float), 1e-12)
    w = 1.0 / s**2
    mean = float(np.sum(w * x) / np.sum(w))
    formal = math.sqrt(1.0 / float(np.sum(w)))
    scatter = float(np.std(x, ddof=1) / math.sqrt(x.size)) if x.size > 1 else 0.0
    return math.exp(mean), max(formal, scatter)


def health_rows(results: list[dict], baseline_drives: int, tolerance: float):
    """Return the health table, the alerts and the per-vehicle notes from the tasks' results."""
    ok = [r for r in results if r['status'] == 'ok']
    vehicles = sorted({r['vehicle_id'] for r in ok})
    rows, alerts, notes = [], [], []
    for vehicle in vehicles:
        drives = sorted((r for r in ok if r['vehicle_id'] == vehicle),
                        key=lambda r: (r['start_ns'] if r['start_ns'] is not None else -1, r['bag']))
        if len(drives) <= baseline_drives:
            notes.append(f'{vehicle}: {len(drives)} drive(s), not more than the {baseline_drives} '
                         'baseline drives: nothing to compare yet')
        names = list(dict.fromkeys(n for d in drives for n in d['parameters']))
        base = {}
        for name in names:
            first = [d for d in drives if name in d['value']][:baseline_drives]
            base[name] = baseline([d['value'][name] for d in first],
                                  [d['log_sd'][name] for d in first])
        for d in drives:
            for name in d['parameters']:
                value = d['value'][name]
                lo, hi = d['interval'][name]
                b, sd_b = base[name]
                change = value / b - 1.0
                sd = math.hypot(d['log_sd'][name], sd_b)
                row = {'vehicle_id': vehicle, 'bag': d['bag'], 'start_time': iso_time(d['start_ns']),
                       'parameter': name, 'value': value, 'lo95': lo, 'hi95': hi, 'baseline': b,
                       'change': change}
                rows.append(row)
                c_lo = math.exp(math.log1p(change) - Z_95 * sd) - 1.0
                c_hi = math.exp(math.log1p(change) + Z_95 * sd) - 1.0
                if c_lo > tolerance or c_hi < -tolerance:
                    alerts.append({**row, 'change_lo95': c_lo, 'change_hi95': c_hi,
                                   'tolerance': tolerance})
    return rows, alerts, notes


def alert_summary(alerts: list[dict]) -> list[dict]:
    """Per vehicle and parameter alerted: the first and the latest alert, and how many drives."""
    out: dict[tuple[str, str], dict] = {}
    for a in alerts:
        key = (a['vehicle_id'], a['parameter'])
        s = out.setdefault(key, {'vehicle_id': a['vehicle_id'], 'parameter': a['parameter'],
                                 'drives': 0, 'first': a['start_time'], 'first_bag': a['bag']})
        s['drives'] += 1
        s.update(latest=a['start_time'], latest_bag=a['bag'], change=a['change'],
                 change_lo95=a['change_lo95'], change_hi95=a['change_hi95'])
    return list(out.values())


def _slug(text: str) -> str:
    return re.sub(r'[^A-Za-z0-9_.-]+', '_', text).strip('_') or 'vehicle'


def health_figures(rows: list[dict], alerts: list[dict], tolerance: float, out: Path) -> list[str]:
    """Draw one figure per vehicle.

    Each parameter against date, its 95 % intervals, the baseline and the tolerance band, the
    alerted drives in red.
    """
    import matplotlib
    from matplotlib.figure import Figure

    from .figure_style import COLORS, DPI, STYLE

    alerted = {(a['bag'], a['parameter']) for a in alerts}
    made = []
    with matplotlib.rc_context(STYLE):
        for vehicle in sorted({r['vehicle_id'] for r in rows}):
            mine = [r for r in rows if r['vehicle_id'] == vehicle]
            names = list(dict.fromkeys(r['parameter'] for r in mine))
            cols = 2 if len(names) > 1 else 1
            lines = math.ceil(len(names) / cols)
            fig = Figure(figsize=(5.2 * cols, 2.9 * lines + 0.6), dpi=DPI, layout='constrained')
            axes = fig.subplots(lines, cols, squeeze=False, sharex=True)
            for ax, name in zip(axes.ravel(), names):
                pts = [r for r in mine if r['parameter'] == name]
                when = [datetime.datetime.fromisoformat(r['start_time'].replace('Z', '+00:00'))
                        if r['start_time'] else datetime.datetime.fromtimestamp(0) for r in pts]
                b = pts[0]['baseline']
                ax.axhspan(b * (1 - tolerance), b * (1 + tolerance), color=COLORS['optimum'],
                           alpha=0.12, label=f'baseline +-{100 * tolerance:g} %')
                ax.axhline(b, color=COLORS['optimum'], lw=1.0)
                for flag, color in ((False, COLORS['reference']), (True, '#D55E00')):
                    sel = [i for i, r in enumerate(pts) if ((r['bag'], name) in alerted) == flag]
                    if sel:
                        y = np.array([pts[i]['value'] for i in sel])
                        err = np.array([[y[k] - pts[i]['lo95'], pts[i]['hi95'] - y[k]]
                                        for k, i in enumerate(sel)]).T
                        ax.errorbar([when[i] for i in sel], y, yerr=err, fmt='o', ms=4,
                                    color=color, capsize=2,
                                    label='alert' if flag else 'drive (95 %)')
                ax.set_title(name.replace('_', ' '))
                unit = 'N s/m' if 'damping' in name else 'N/m' if 'stiffness' in name else 'SI'
                ax.set_ylabel(unit)
                ax.legend(loc='best')
            for ax in axes.ravel()[len(names):]:
                ax.set_visible(False)
            fig.suptitle(f'{vehicle}: suspension against its own baseline')
            fig.autofmt_xdate()
            name = f'health_{_slug(vehicle)}.png'
            fig.savefig(out / name, dpi=DPI, facecolor='white')
            made.append(name)
    return made


def fleet_health(paths=(), pattern: str | None = None, out=None, vehicle=None,
                 parameters=SUSPENSION_NAMES, band=FIT_BAND, sensors: str = 'auto',
                 baseline_drives: int = BASELINE_DRIVES, tolerance: float = TOLERANCE,
                 scheduler: str | None = None, workers: int | None = None,
                 progress: bool = False, figures: bool = True, spelling=None) -> dict:
    """Identify every bag of ``paths`` (and of ``pattern``) and write the health files into ``out``.

    Each bag is one task (see the module docstring); returns the summary. ``spelling`` (argument
    -> name) names the arguments in the drives' warnings in ``health.json`` as the front end does
    (:func:`ride_common.argument_error.spelled`).
    """
    from halfcar_model.vehicle import default_vehicle
    from ride_common.argument_error import prefixed, spelled
    from ride_common.jsonable import write_json

    from .cluster import executor
    from .fleet import bag_paths, per_bag
    from .provenance import provenance
    from .roadfree import check_road_free_parameters
    from .tables import write_table

    if not paths and not pattern:
        from halfcar_model.ride import RideArgumentError

        raise RideArgumentError('name the bags: PATH ... or glob PATTERN', ('glob',))
    if int(baseline_drives) < 1:
        raise ValueError(f'the baseline needs at least 1 drive, got {baseline_drives!r}')
    if not (0.0 < tolerance < 1.0):
        raise ValueError(f'the tolerance is a fraction between 0 and 1, got {tolerance!r}')
    vehicle = default_vehicle() if vehicle is None else vehicle
    names = check_road_free_parameters(vehicle, parameters)
    out = Path(out)
    t0 = time.perf_counter()
    with executor(scheduler, workers, progress) as ex:
        bags = bag_paths(ex, paths, pattern)
        results = per_bag(ex, bags, _failed, identify_one, vehicle, names, tuple(band), sensors)
        where, n_workers = ex.description, ex.workers
    elapsed = time.perf_counter() - t0
    rows, alerts, notes = health_rows(results, int(baseline_drives), tolerance)
    out.mkdir(parents=True, exist_ok=True)
    files = write_table(rows, dict(HEALTH_COLUMNS), out, 'health')
    alert_files = write_table(alerts, dict(ALERT_COLUMNS), out, 'alerts')
    files['alerts'], files['alerts_parquet'] = alert_files['csv'], alert_files['parquet']
    files['figures'] = health_figures(rows, alerts, tolerance, out) if figures and rows else []
    ok = [r for r in results if r['status'] == 'ok']
    summary = {
        'bags': len(results), 'ok': len(ok), 'failed': len(results) - len(ok),
        'vehicles': sorted({r['vehicle_id'] for r in ok}),
        'failures': [{'bag': r['bag'], 'error': r['error']} for r in results if r['status'] != 'ok'],
        'alerts': alert_summary(alerts), 'alert_rows': len(alerts),
        'notes': notes,
        'warnings': [prefixed(f'{r["bag"]}: ', w) for r in ok for w in r['warnings']],
        'out': str(out), 'executor': where, 'workers': n_workers, 'elapsed_s': elapsed,
        'options': {'parameters': list(names), 'band_hz': list(band), 'wheel_sensors': sensors,
                    'baseline_drives': int(baseline_drives), 'tolerance': tolerance},
        'provenance': provenance(),
    }
    files['json'] = 'health.json'
    summary['files'] = files
    write_json(out / 'health.json', spelled({**summary, 'drives': results}, spelling or {}))
    return summary
