"""Running a design study.

It covers the plan's tasks on an executor (each finished one saved at once, for ``resume``), the
cell table, the summaries and the files of the study's directory.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
from pathlib import Path
import shutil
import time
from typing import Any

from ride_common.argument_error import ArgumentNote

from ..provenance import provenance
from ..tables import write_table
from .spec import StudySpec
from .tasks import Task, plan_tasks

#: The folder of the finished tasks, inside the study's directory.
PARTS_DIR = 'parts'
#: The cell table's columns and types, in order (the varied parameters follow ``vehicle``).
CELL_COLUMNS = (
    ('vehicle', str), ('road', str), ('speed_kmh', float), ('design', str), ('method', str),
    ('seed', int), ('seat_aw', float), ('seat_mtvv', float), ('seat_vdv', float),
    ('front_rdl_rms', float), ('rear_rdl_rms', float),
    ('front_rdl_3sigma', float), ('rear_rdl_3sigma', float),
    ('front_lift_off_fraction', float), ('rear_lift_off_fraction', float),
    ('front_deflection_rms', float), ('rear_deflection_rms', float),
    ('front_deflection_3sigma', float), ('rear_deflection_3sigma', float),
    ('objective', float), ('feasible', bool), ('violated', str),
    ('front_suspension_stiffness', float), ('rear_suspension_stiffness', float),
    ('front_suspension_damping', float), ('rear_suspension_damping', float),
    ('front_natural_frequency_hz', float), ('front_damping_ratio', float),
    ('rear_natural_frequency_hz', float), ('rear_damping_ratio', float),
    ('designed_for_road', str), ('designed_for_speed_kmh', float),
)


def _save_part(parts: Path, key: str, result) -> None:
    """Write one task's result atomically (a run killed mid-write leaves no half file)."""
    tmp = parts / f'.{key}.{os.getpid()}.tmp'
    tmp.write_text(json.dumps({'key': key, 'result': result}), encoding='utf-8')
    os.replace(tmp, parts / f'{key}.json')


def _load_parts(parts: Path, keys) -> dict:
    done = {}
    for key in keys:
        path = parts / f'{key}.json'
        try:
            data = json.loads(path.read_text(encoding='utf-8'))
        except (OSError, ValueError):
            continue                    # missing or damaged: computed again
        if isinstance(data, dict) and data.get('key') == key and 'result' in data:
            done[key] = data['result']
    return done


@dataclasses.dataclass(frozen=True, kw_only=True)
class StudyResult:
    """The result of :func:`run_study`.

    :meth:`as_dict` is the ``ridecomfort study --json`` document and ``study.json``, keys in the
    order of the fields.

    Attributes
    ----------
    name : str
        The study's name (the SPEC's ``name``, else its file's stem).
    out : str
        The study's directory.
    method : str
        ``frequency`` or ``time``.
    cells : int
        Rows of the cell table (cells x designs, x seeds in the time domain).
    tasks : dict
        ``total`` tasks of the plan, ``computed`` in this run, ``resumed`` from ``parts/``.
    cells_computed : int
        Rows computed in this run.
    executor : str
        Where the tasks ran (or that nothing was left to compute).
    workers : int
        Worker processes (0: nothing computed).
    elapsed_s : float
        Wall time of the tasks, s.
    optimizations : list of dict
        Per optimisation: the vehicle, road, speed (km/h), whether it is the design point, the
        ``quarter_car`` and ``optimum`` designs (parameters, objective, feasible), and
        ``infeasible`` when no design met the constraints.
    designs : list of dict
        Per vehicle, road and design: the mean and largest seat a_w (m/s^2), the mean
        objective, the feasible cells.
    spec : dict
        The SPEC as run (vehicles, roads, speeds, designs, seeds, settings).
    provenance : dict
        Software versions, the checkout, the command, to reproduce the study.
    files : dict
        The files written, relative to ``out``.
    """

    name: str
    out: str
    method: str
    cells: int
    tasks: dict[str, int]
    cells_computed: int
    executor: str
    workers: int
    elapsed_s: float
    optimizations: list[dict]
    designs: list[dict]
    spec: dict
    provenance: dict
    files: dict

    def as_dict(self) -> dict:
        """Return the ``study --json`` document, the fields in order."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


def run_study(spec: StudySpec, out, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, progress: bool = False, command: str | None = None,
              figures: bool = True) -> StudyResult:
    """Run (or, with ``resume``, finish) the study into directory ``out``.

    Returns its summary (what study.json holds).

    Writes ``study.parquet``, ``study.csv`` (one row per cell, :data:`CELL_COLUMNS` plus the
    varied parameters), ``study.json``, ``spec.yaml`` (the SPEC as given), the figures (unless
    ``figures`` is false), and ``parts/`` (each finished task, for ``--resume``).
    """
    from ..cluster import error_line, executor
    out = Path(out)
    parts = out / PARTS_DIR
    if parts.exists() and not resume:
        shutil.rmtree(parts)
    parts.mkdir(parents=True, exist_ok=True)
    plan = plan_tasks(spec)
    done = _load_parts(parts, [t.key for t in plan]) if resume else {}
    resumed = set(done)
    needed: dict[str, Task] = {}

    def need(task: Task):
        if task.key in done or task.key in needed:
            return
        for dep in task.deps:
            need(dep)
        needed[task.key] = task

    for task in plan:
        if task.kind == 'cells':
            need(task)
    t0 = time.perf_counter()
    failures = []
    where, n_workers = 'nothing to compute (all resumed)', 0
    # no cluster is started when every task was resumed
    with executor(scheduler, workers, progress) if needed else contextlib.nullcontext() as ex:
        if ex is not None:
            handles: dict[str, Any] = {}
            for key, task in needed.items():
                args = [a if not isinstance(a, Task) else handles[a.key] if a.key in handles
                        else done[a.key] for a in task.args]
                handles[key] = ex.submit(key, task.fn, *args)
            for handle, result, error in ex.completed(list(handles.values())):
                if error is not None:
                    failures.append((handle.key, error))
                    continue
                _save_part(parts, handle.key, result)
                done[handle.key] = result
            where, n_workers = ex.description, ex.workers
    elapsed = time.perf_counter() - t0
    if failures:
        key, error = failures[0]
        raise RuntimeError(ArgumentNote(f'{len(failures)} of {len(needed)} tasks failed (first: {key}: '
                                        f'{error_line(error)}); the finished ones are kept in {parts}: rerun '
                                        'with ', 'resume'))
    rows = cell_rows(spec, plan, done)
    summary: dict[str, Any] = {
        'name': spec.name, 'out': str(out), 'method': spec.method,
        'cells': len(rows),
        'tasks': {'total': len(plan), 'computed': len(needed),
                  'resumed': len(resumed & {t.key for t in plan})},
        'cells_computed': sum(len(done[k]) for k, t in needed.items() if t.kind == 'cells'),
        'executor': where, 'workers': n_workers, 'elapsed_s': elapsed,
        'optimizations': optimization_summary(spec, plan, done),
        'designs': design_summary(spec, rows),
        'spec': spec.describe(),
        'provenance': provenance(command),
    }
    return StudyResult(**summary, files=write_outputs(spec, rows, summary, out, figures))


def cell_rows(spec: StudySpec, plan: list[Task], done: dict) -> list[dict]:
    """Return the study's table.

    One row per cell (x seed), in SPEC order (vehicles, roads, speeds, designs, seeds), whatever
    order the tasks finished in.
    """
    design_speed = spec.design_speed_kmh
    rows = []
    for task in plan:
        if task.kind != 'cells':
            continue
        for i, j in task.uses:
            sv, road = spec.vehicles[i], spec.roads[j]
            varied = {k: float(getattr(sv.vehicle, k)) for k in spec.varied}
            for cell in done[task.key]:
                row = {'vehicle': sv.label, **varied, 'road': road.label, 'method': spec.method,
                       **cell}
                d = cell['design']
                row['designed_for_road'] = {'reference': '', 'reoptimize': road.label}.get(
                    d, spec.design_road.label)
                row['designed_for_speed_kmh'] = None if d == 'reference' else design_speed
                rows.append(row)
    order = {name: k for k, name in enumerate(spec.designs)}
    vehicles = {v.label: k for k, v in enumerate(spec.vehicles)}
    roads = {r.label: k for k, r in enumerate(spec.roads)}
    speeds = {s: k for k, s in enumerate(spec.speeds_kmh)}
    rows.sort(key=lambda r: (vehicles[r['vehicle']], roads[r['road']], speeds[r['speed_kmh']],
                             order[r['design']], -1 if r['seed'] is None else r['seed']))
    return [{name: row.get(name) for name in columns(spec)} for row in rows]


def columns(spec: StudySpec) -> list[str]:
    """Return the cell table's columns: the first, the varied parameters, then the rest."""
    names = [name for name, _ in CELL_COLUMNS]
    return names[:1] + list(spec.varied) + names[1:]


def optimization_summary(spec: StudySpec, plan: list[Task], done: dict) -> list[dict]:
    """Each optimisation (design point, re-optimisation per road) with its designs."""
    out = []
    for task in plan:
        if task.kind != 'optimize' or task.key not in done:
            continue
        r = done[task.key]
        for i, j in task.uses:
            road = spec.design_road if j is None else spec.roads[j]
            entry = {'vehicle': spec.vehicles[i].label, 'road': road.label,
                     'speed_kmh': spec.design_speed_kmh, 'design_point': j is None}
            for name in ('quarter_car', 'optimum'):
                entry[name] = {k: r[name][k] for k in ('parameters', 'objective', 'feasible')}
            if r.get('infeasible'):
                entry['infeasible'] = r['infeasible']
            out.append(entry)
    return out


def design_summary(spec: StudySpec, rows: list[dict]) -> list[dict]:
    """Summarise per vehicle, road and design.

    Seat a_w over the speeds (mean, max) and how many cells meet every constraint.
    """
    groups: dict[tuple, list[dict]] = {}
    for r in rows:
        groups.setdefault((r['vehicle'], r['road'], r['design']), []).append(r)
    out = []
    for (vehicle, road, design), rs in groups.items():
        aw = [r['seat_aw'] for r in rs]
        out.append({'vehicle': vehicle, 'road': road, 'design': design, 'cells': len(rs),
                    'seat_aw_mean': sum(aw) / len(aw), 'seat_aw_max': max(aw),
                    'objective_mean': sum(r['objective'] for r in rs) / len(rs),
                    'feasible': sum(bool(r['feasible']) for r in rs)})
    return out


def write_outputs(spec: StudySpec, rows: list[dict], summary: dict, out: Path,
                  figures: bool = True) -> dict:
    """Write the table, the SPEC, ``study.json`` and (with ``figures``) the figures into ``out``; their file names."""
    from ride_common.jsonable import write_json

    from .plots import study_figures
    types = dict(CELL_COLUMNS)
    types = {name: types.get(name, float) for name in columns(spec)}
    files = write_table(rows, types, out, 'study')
    if spec.text:
        (out / 'spec.yaml').write_text(spec.text, encoding='utf-8')
        files['spec'] = 'spec.yaml'
    files['figures'] = study_figures(spec, rows, out) if figures else []
    files['json'] = 'study.json'
    write_json(out / 'study.json', {**summary, 'files': files})
    return files
