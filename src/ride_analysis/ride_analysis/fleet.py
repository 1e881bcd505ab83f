"""Fleet bag analysis (``ridecomfort bag analyze-many``): every bag one Dask task.

Each task is exactly ``ridecomfort bag analyze`` (:func:`comfort_eval.bag_analysis.analyze_bag`)
of one bag, run where the workers are: the bags are read there, so their paths must name the
same files on every worker (a shared or replicated file system). Paths are made absolute on
the client; a ``--glob`` pattern is expanded on a worker (``**`` spans directories). A bag
that cannot be analysed (missing, damaged, no Imu topic) is a failed row with the reason; the
others go on. The table (:data:`FLEET_COLUMNS`, one row per bag in the order given) holds the
per-drive ISO 2631-1 results and the ride-safety statistics; ``fleet.json`` summarises it.
"""

from __future__ import annotations

import glob as globbing
import hashlib
import os
from pathlib import Path
import statistics
import time

from ride_common.constants import AXLES, GRAVITY

#: The fleet table's columns and types, in order.
FLEET_COLUMNS = (
    ('bag', str), ('name', str), ('status', str), ('error', str),
    ('kind', str), ('complete', bool), ('bag_duration_s', float), ('message_count', int),
    ('imu_topic', str), ('timing', str), ('samples', int), ('fs_hz', float),
    ('duration_s', float), ('seat_aw', float), ('seat_mtvv', float), ('seat_vdv', float),
    ('crest_factor', float), ('comfort', str),
    ('stamp_duplicates', int), ('stamp_out_of_order', int), ('stamp_gaps', int),
    ('stamp_gap_time_s', float),
    ('rides', int), ('evaluated_s', float), ('left_out_s', float), ('stamp_jitter', float),
    ('resample_method', str), ('vertical_method', str), ('vertical_axis', str), ('tilt_deg', float),
    ('total_value', float),
    ('front_rdl_rms', float), ('front_rdl_max_abs', float), ('front_lift_off_fraction', float),
    ('rear_rdl_rms', float), ('rear_rdl_max_abs', float), ('rear_lift_off_fraction', float),
    ('front_deflection_rms', float), ('front_deflection_max_abs', float),
    ('front_deflection_3sigma', float), ('front_within_travel', bool),
    ('rear_deflection_rms', float), ('rear_deflection_max_abs', float),
    ('rear_deflection_3sigma', float), ('rear_within_travel', bool),
    ('warnings', str), ('problems', str),
)


def bag_name(path: str) -> str:
    """Return a drive's short name.

    The bag directory's (of a metadata.yaml or a directory), else the file's stem.
    """
    p = Path(path)
    if p.name == 'metadata.yaml':
        return p.parent.name
    return p.name if p.is_dir() or not p.suffix else p.stem


def expand_glob(pattern: str) -> list[str]:
    """Return the paths matching ``pattern`` (``**`` recursive), sorted; run where the bags are."""
    return sorted(globbing.glob(pattern, recursive=True))


def _failed(path: str, reason: str) -> dict:
    row = {'bag': path, 'name': bag_name(path), 'status': 'failed', 'error': reason}
    return {name: row.get(name) for name, _ in FLEET_COLUMNS}


def analyze_one(path: str, imu_topic: str | None = None, axis: str = 'z',
                weighting: str | None = None, travel: float | None = None, options=None,
                spelling=None) -> dict:
    """Return one bag's row of the fleet table.

    ``options`` is the seat's :class:`comfort_eval.bag_analysis.SeatOptions`; a bag that cannot be
    analysed is a 'failed' row naming the reason (the task itself never fails, so one bad bag stops
    nothing). ``spelling`` (argument -> name) names the arguments in its warnings as the front end
    does (:func:`ride_common.argument_error.spelled`).
    """
    from comfort_eval.bag_analysis import SeatOptions, analyze_bag
    from comfort_eval.safety import ALLOWABLE_TRAVEL
    from ride_common.argument_error import spelled

    from .cluster import error_line
    try:
        # the row holds what `bag analyze --json` says of the bag
        r = analyze_bag(path, imu_topic, axis, weighting,
                        ALLOWABLE_TRAVEL if travel is None else travel, options=options or SeatOptions()).as_dict()
    except Exception as exc:        # a bag's failure is that bag's result, not the fleet's
        return _failed(path, error_line(exc))
    b, st = r['bag'], r['stamps']
    row = {
        'bag': path, 'name': bag_name(path), 'status': 'ok', 'error': None, 'kind': b['kind'],
        'complete': bool(b['complete']), 'bag_duration_s': float(b['duration_s']),
        'message_count': int(b['message_count']), 'imu_topic': r['imu_topic'],
        'timing': r['timing'], 'samples': int(r['samples']), 'fs_hz': float(r['fs_hz']),
        'duration_s': float(r['duration_s']), 'seat_aw': float(r['aw']),
        'seat_mtvv': float(r['mtvv']), 'seat_vdv': float(r['vdv']),
        'crest_factor': float(r['crest_factor']), 'comfort': ' / '.join(r['comfort']),
        'stamp_duplicates': int(st['duplicates']), 'stamp_out_of_order': int(st['out_of_order']),
        'stamp_gaps': int(st['gaps']), 'stamp_gap_time_s': float(st['gap_time_s']),
        'rides': int(st['rides']), 'evaluated_s': float(st['evaluated_s']), 'left_out_s': float(st['left_out_s']),
        'stamp_jitter': float(st['jitter']), 'resample_method': st['resample_method'],
        'vertical_method': r['vertical']['method'], 'vertical_axis': r['vertical']['axis'],
        'tilt_deg': float(r['vertical']['tilt_deg']), 'total_value': float(r['total_value']),
        'warnings': ' | '.join(spelled(r.get('warnings', []), spelling or {})),
        'problems': ' | '.join(r.get('problems', [])),
    }
    for axle in AXLES:
        q = r.get('rdl', {}).get(axle)
        if q:
            row[f'{axle}_rdl_rms'] = float(q['rms'])
            row[f'{axle}_rdl_max_abs'] = float(q['max_abs'])
            row[f'{axle}_lift_off_fraction'] = float(q['lift_off_fraction'])
        d = r.get('deflection', {}).get(axle)
        if d:
            row[f'{axle}_deflection_rms'] = float(d['rms'])
            row[f'{axle}_deflection_max_abs'] = float(d['max_abs'])
            row[f'{axle}_deflection_3sigma'] = float(d['three_sigma'])
            row[f'{axle}_within_travel'] = bool(d['within_travel'])
    return {name: row.get(name) for name, _ in FLEET_COLUMNS}


def _task_key(index: int, path: str) -> str:
    return f'bag-{index:06d}-{hashlib.sha256(path.encode()).hexdigest()[:12]}'


def bag_paths(ex, paths, pattern: str | None) -> list[str]:
    """Return the bags of ``paths`` and of ``pattern``, each once, in the order given.

    ``paths`` are made absolute here, ``pattern`` is expanded where the executor ``ex`` runs its
    tasks.
    """
    bags = [os.path.abspath(p) for p in paths]
    if pattern:
        matched = ex.run(expand_glob, os.path.abspath(pattern))
        if not matched:
            from halfcar_model.ride import RideArgumentError

            raise RideArgumentError(f'no file matches glob {pattern} on the workers', ('glob',))
        bags += matched
    return list(dict.fromkeys(bags))


def per_bag(ex, bags: list[str], failed, fn, *args) -> list:
    """Run ``fn(bag, *args)`` as one task per bag on ``ex``, the results in the bags' order.

    A task that could not run (e.g. its worker) is ``failed(bag, reason)``.
    """
    from .cluster import error_line
    handles = [ex.submit(_task_key(i, p), fn, p, *args) for i, p in enumerate(bags)]
    index = {h.key: i for i, h in enumerate(handles)}
    results = [None] * len(bags)
    for handle, result, error in ex.completed(handles):
        i = index[handle.key]
        # an error here is the task's (e.g. a worker that could not run it), not the bag's
        results[i] = result if error is None else failed(bags[i], error_line(error))
    return results


def analyze_many(paths=(), pattern: str | None = None, out=None, scheduler: str | None = None,
                 workers: int | None = None, imu_topic: str | None = None, axis: str = 'z',
                 weighting: str | None = None, travel: float | None = None,
                 progress: bool = False, options=None, spelling=None) -> dict:
    """Analyse every bag of ``paths`` (and of ``pattern``) as one task each.

    ``options`` is the seat's :class:`comfort_eval.bag_analysis.SeatOptions`, as for ``bag
    analyze``, ``spelling`` as for :func:`analyze_one`; write ``fleet.parquet``, ``fleet.csv`` and
    ``fleet.json`` into ``out``; the summary.
    """
    import dataclasses

    from comfort_eval.bag_analysis import SeatOptions
    options = options or SeatOptions()
    from ride_common.jsonable import write_json

    from .cluster import executor
    from .provenance import provenance
    from .tables import write_table
    if not paths and not pattern:
        from halfcar_model.ride import RideArgumentError

        raise RideArgumentError('name the bags: PATH ... or glob PATTERN', ('glob',))
    out = Path(out)
    t0 = time.perf_counter()
    with executor(scheduler, workers, progress) as ex:
        bags = bag_paths(ex, paths, pattern)
        rows = per_bag(ex, bags, _failed, analyze_one, imu_topic, axis, weighting, travel, options,
                       spelling)
        where, n_workers = ex.description, ex.workers
    elapsed = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    summary = fleet_summary(rows)
    summary.update({'out': str(out), 'executor': where, 'workers': n_workers, 'elapsed_s': elapsed,
                    'options': {'imu_topic': imu_topic, 'axis': axis, 'weighting': weighting,
                                'travel_m': travel, **dataclasses.asdict(options)},
                    'provenance': provenance()})
    files = write_table(rows, dict(FLEET_COLUMNS), out, 'fleet')
    files['json'] = 'fleet.json'
    summary['files'] = files
    write_json(out / 'fleet.json', {**summary, 'rows': rows})
    return summary


def fleet_summary(rows: list[dict]) -> dict:
    """Return the counts, the failures with their reasons, and the spread of the drives' results."""
    ok = [r for r in rows if r['status'] == 'ok']
    summary = {'bags': len(rows), 'ok': len(ok), 'failed': len(rows) - len(ok),
               'failures': [{'bag': r['bag'], 'error': r['error']}
                            for r in rows if r['status'] != 'ok']}
    if ok:
        aw = [r['seat_aw'] for r in ok]
        worst = sorted(ok, key=lambda r: r['seat_aw'], reverse=True)[:5]
        summary['seat_aw'] = {'min': min(aw), 'median': statistics.median(aw), 'max': max(aw),
                              'worst': [{'bag': r['bag'], 'seat_aw': r['seat_aw']} for r in worst]}
        summary['seat_vdv_max'] = max(r['seat_vdv'] for r in ok)
        summary['drive_hours'] = sum(r['duration_s'] for r in ok) / 3600
        comfort: dict[str, int] = {}
        for r in ok:
            comfort[r['comfort']] = comfort.get(r['comfort'], 0) + 1
        summary['comfort'] = comfort
        summary['beyond_travel'] = [r['bag'] for r in ok if any(
            r.get(f'{a}_within_travel') is False for a in AXLES)]
        summary['lift_off'] = [r['bag'] for r in ok if any(
            (r.get(f'{a}_lift_off_fraction') or 0) > 0 for a in AXLES)]
    return summary


def synthetic_drive_bag(path, duration_s: float = 60.0, fs: float = 200.0, seed: int = 0,
                        aw_target: float = 0.5, axles: bool = True) -> Path:
    """Write a synthetic drive as the recorder would (a rosbag2 directory).

    It holds the seat sensor_msgs/Imu (gravity + band-limited noise scaled so that the unweighted
    RMS is ``aw_target`` m/s^2), and with ``axles`` the /vehicle/axles JointState (suspension
    deflection, total tyre load) and the latched static tyre loads. For trying ``analyze-many`` and
    for the benchmarks; no physics.
    """
    import numpy as np

    from comfort_eval.bag_analysis import AXLES_TOPIC, DEFAULT_IMU_TOPIC, STATIC_LOAD_TOPIC
    from ride_bag import BagWriter, qos
    from ride_bag.cdr.encode import imu_messages, joint_state_messages
    from ride_common.names import BASE_FRAME, SEAT_FRAME, suspension_joint, tire_joint
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs))
    t0_ns = 1_700_000_000_000_000_000 + seed * 10**12
    stamps = t0_ns + np.round(np.arange(n) * (1e9 / fs)).astype(np.int64)
    kernel = np.ones(10) / 10

    def smooth():
        # noise through a moving average: most of the power below ~fs/20, where W_k is near 1
        return np.convolve(rng.standard_normal(n + 9), kernel, mode='valid')

    z = smooth()
    z *= aw_target / np.std(z)
    acc = np.zeros((n, 3))
    acc[:, 2] = GRAVITY + z
    with BagWriter(path) as w:
        w.add_topic(DEFAULT_IMU_TOPIC, 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        if axles:
            w.add_topic(AXLES_TOPIC, 'sensor_msgs/msg/JointState',
                        offered_qos=[qos.default_offer()])
            w.add_topic(STATIC_LOAD_TOPIC, 'sensor_msgs/msg/JointState',
                        offered_qos=[qos.default_offer(durability='transient_local')])
            static = np.array([2800.0, 3000.0])
            names = [tire_joint(a) for a in AXLES]
            loads = joint_state_messages([t0_ns], names, effort=static[None, :])
            w.write(STATIC_LOAD_TOPIC, loads[0], t0_ns)
        imu = imu_messages(stamps, acc, frame_id=SEAT_FRAME)
        js = None
        if axles:
            deflection = 0.008 * np.column_stack([smooth(), 1.1 * smooth()])
            load = static * (1 + 0.25 * np.column_stack([smooth(), smooth()]))
            names = [suspension_joint(a) for a in AXLES] + \
                [tire_joint(a) for a in AXLES]
            position = np.column_stack([deflection, np.zeros((n, 2))])
            effort = np.column_stack([np.zeros((n, 2)), load])
            js = joint_state_messages(stamps, names, position=position, effort=effort,
                                      frame_id=BASE_FRAME)
        for i in range(n):
            w.write(DEFAULT_IMU_TOPIC, imu[i], int(stamps[i]) + 50_000)
            if js is not None:
                w.write(AXLES_TOPIC, js[i], int(stamps[i]) + 60_000)
    return Path(path)
