"""Design studies: vehicles x roads x speeds x designs as Dask tasks (``ridecomfort study``).

A SPEC (YAML) names the product to compute (keys: :data:`SPEC_KEYS`)::

    vehicles:                       # files, or a base file with parameter variations
      - emorv.yaml
      - {base: emorv.yaml, vary: {body_mass: [380.0, 420.0, 500.0]}, label: payload}
    roads: [iso:B, iso:C, measured.txt]     # ISO 8608 classes or profile files
    speeds_kmh: [10, 20, 30, 40]
    designs: [reference, quarter_car, optimum, reoptimize]
    method: frequency               # or time (with seeds: [0, 1, 2] and time: {fs_hz, duration_s})
    optimizer: {speed_kmh: 30, road: iso:C, grid: 12}    # the design point and optimiser settings

Paths are relative to the SPEC's directory. ``vary`` is a full factorial over its keys (names
of :data:`halfcar_model.vehicle.PARAMETERS`); ``set`` fixes parameters of the base.

Designs: ``reference`` (the vehicle as its file says), ``quarter_car`` and ``optimum`` (the
quarter-car route and the half-car optimum of ``ridecomfort optimize`` at the design point:
``optimizer.road`` at ``optimizer.speed_kmh``, default iso:C at 30 km/h), ``reoptimize`` (the
half-car optimum of the same optimiser on each road of the study, at the design speed). Every
design is then evaluated in every cell (road x speed) exactly as the CLI evaluates it:

* ``method: frequency``: the optimiser's batched frequency-domain evaluation, all designs of a
  vehicle at once per road and speed; a cell's values are those of
  ``ridecomfort optimize --vehicle V --road R --speed-kmh S`` for its design (its ``reference``
  entry for the reference; ``response`` gives the same RMS values of a design's vehicle file),
  the objective against the vehicle's reference in the same cell;
* ``method: time``: a time-domain ride per design, speed and seed (``ridecomfort simulate``:
  :func:`ridecomfort.pipelines.simulate_ride`), the objective against the reference design's
  ride on the same road.

Tasks: one optimisation per vehicle (design point) and per vehicle x road (``reoptimize``),
and one evaluation task per vehicle x road (per vehicle x road x speed in the time domain)
that depends on them. Each finished task is saved at once under ``DIR/parts/`` by a key
hashed from its inputs; ``--resume`` loads those and computes only the missing ones. The
results are the same numbers wherever the tasks run (:mod:`ridecomfort.cluster`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import os
from pathlib import Path
import shutil
import time
from typing import Any

from ride_common.constants import AXLES

#: Keys of a SPEC.
SPEC_KEYS = ('vehicles', 'roads', 'speeds_kmh', 'designs', 'method', 'seeds', 'optimizer', 'time',
             'name')
DESIGNS = ('reference', 'quarter_car', 'optimum', 'reoptimize')
METHODS = ('frequency', 'time')
VEHICLE_KEYS = ('base', 'vary', 'set', 'label')
#: Optimiser settings a SPEC may give (``optimizer:``): the optimiser's table without the road,
#: which is ``road: iso:CLASS|FILE`` (the design road) or, for the cells, the study's roads.
ROAD_SETTINGS = ('road_class', 'road_gd_n0', 'road_w')
#: ``time:`` keys: sample rate (Hz), ride duration on ISO roads (s; a file road is driven
#: whole), road synthesis method, tyre enveloping length (m).
TIME_KEYS = ('fs_hz', 'duration_s', 'synthesis', 'envelope_m')
TIME_DEFAULTS = {'fs_hz': 1000.0, 'duration_s': None, 'synthesis': 'spectral', 'envelope_m': None}
#: Bumped when a saved task's content changes meaning: old parts are then recomputed.
PART_FORMAT = 1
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


class SpecError(ValueError):
    """A SPEC that cannot be run; the message is one line naming the key or value."""


# -- the SPEC ------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class StudyVehicle:
    label: str
    vehicle: Any                        # halfcar_model.vehicle.Vehicle
    source: str                         # the file (absolute path)
    varied: dict                        # parameter -> value of this variant


@dataclasses.dataclass(frozen=True)
class StudyRoad:
    """A road as the SPEC names it (``label``), its source (files absolute) and the optimiser
    settings that describe its spectrum (a class, or the ISO 8608 fit of a file)."""

    label: str
    source: Any                         # road_profile.roads.RoadSource
    settings: dict
    info: dict


@dataclasses.dataclass(frozen=True)
class StudySpec:
    path: str
    text: str
    name: str
    vehicles: tuple[StudyVehicle, ...]
    roads: tuple[StudyRoad, ...]
    speeds_kmh: tuple[float, ...]
    designs: tuple[str, ...]
    method: str
    seeds: tuple[int, ...]
    optimizer: dict                     # optimiser settings without the road
    design_road: StudyRoad
    time: dict
    varied: tuple[str, ...]             # the varied parameter names, in SPEC order

    @property
    def design_speed_kmh(self) -> float:
        from suspension_optimizer.problem import DEFAULTS
        return self.optimizer.get('speed_kmh', DEFAULTS['speed_kmh'])

    def describe(self) -> dict:
        """The resolved SPEC (what ran), for study.json."""
        return {
            'spec_file': self.path, 'name': self.name, 'method': self.method,
            'vehicles': [{'label': v.label, 'file': v.source, 'varied': v.varied,
                          'parameters': v.vehicle.as_dict()} for v in self.vehicles],
            'roads': [{'label': r.label, 'source': r.source.text, **r.info} for r in self.roads],
            'speeds_kmh': list(self.speeds_kmh), 'designs': list(self.designs),
            'seeds': list(self.seeds) if self.method == 'time' else None,
            'optimizer': {**_plain(self.optimizer), 'road': self.design_road.label,
                          'speed_kmh': self.design_speed_kmh},
            'time': dict(self.time) if self.method == 'time' else None,
            'varied': list(self.varied),
        }


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def load_spec(path) -> StudySpec:
    """Read and check a SPEC file (see the module docstring); :class:`SpecError` names the
    first unknown key or bad value."""
    import yaml
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise SpecError(f'{path}: cannot read the SPEC ({exc.strerror or exc})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        problem = getattr(exc, 'problem', None) or exc
        raise SpecError(f'{path}: not valid YAML{where} ({problem})') from None
    return parse_spec(data, path.resolve().parent, str(path), text)


def parse_spec(data, base_dir, source: str = 'SPEC', text: str = '') -> StudySpec:
    """A SPEC from its mapping ``data``; relative paths are taken from ``base_dir``."""
    base_dir = Path(base_dir)

    def fail(where: str, what: str):
        raise SpecError(f'{source}: {where}: {what}' if where else f'{source}: {what}')

    if not isinstance(data, dict):
        fail('', 'a SPEC is a mapping with the keys ' + ', '.join(SPEC_KEYS))
    for key in data:
        if key not in SPEC_KEYS:
            fail('', f'unknown key {key!r} (known: {", ".join(SPEC_KEYS)})')
    for key in ('vehicles', 'roads', 'speeds_kmh'):
        if key not in data:
            fail('', f'missing key {key!r}')
    method = data.get('method', 'frequency')
    if method not in METHODS:
        fail('method', f'unknown method {method!r} (frequency or time)')
    if method != 'time':
        for key in ('seeds', 'time'):
            if key in data:
                fail(key, 'only with method: time')
    vehicles, varied = _parse_vehicles(data['vehicles'], base_dir, fail)
    roads = _parse_roads(_nonempty_list(data['roads'], 'roads', fail), base_dir, fail, 'roads')
    speeds = _parse_speeds(data['speeds_kmh'], fail)
    designs = _parse_designs(data.get('designs', list(DESIGNS)), fail)
    seeds = _parse_seeds(data.get('seeds', [0]), fail) if method == 'time' else ()
    optimizer, design_road = _parse_optimizer(data.get('optimizer') or {}, base_dir, fail)
    timecfg = _parse_time(data.get('time') or {}, fail) if method == 'time' else {}
    spec = StudySpec(path=str(source), text=text, name=str(data.get('name') or Path(source).stem),
                     vehicles=vehicles, roads=roads, speeds_kmh=speeds, designs=designs,
                     method=method, seeds=seeds, optimizer=optimizer, design_road=design_road,
                     time=timecfg, varied=varied)
    _check_problem(spec, fail)
    return spec


def _nonempty_list(value, where, fail) -> list:
    if not isinstance(value, list) or not value:
        fail(where, f'expected a non-empty list, got {value!r}')
    return value


def _number(value, where, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        fail(where, f'expected a finite number, got {value!r}')
    return float(value)


def _vehicle_path(value, base_dir: Path, where, fail) -> Path:
    if not isinstance(value, str) or not value.strip():
        fail(where, f'expected a vehicle file, got {value!r}')
    path = (base_dir / value).resolve()
    if not path.is_file():
        fail(where, f'no such vehicle file {value!r} (paths are relative to the SPEC\'s '
                    'directory)')
    return path


def _parse_vehicles(value, base_dir: Path, fail):
    from halfcar_model.vehicle import PARAMETER_NAMES, load_vehicle, vehicle_from_mapping
    entries = _nonempty_list(value, 'vehicles', fail)
    out, varied, labels = [], [], set()
    known = ', '.join(PARAMETER_NAMES)

    def add(label, vehicle, path, variant):
        if label in labels:
            fail('vehicles', f'two vehicles are labelled {label!r} (give one a label:)')
        labels.add(label)
        out.append(StudyVehicle(label, vehicle, str(path), variant))

    for i, entry in enumerate(entries):
        where = f'vehicles[{i}]'
        if isinstance(entry, str):
            path = _vehicle_path(entry, base_dir, where, fail)
            try:
                vehicle = load_vehicle(path)
            except ValueError as exc:
                fail(where, str(exc))
            add(path.stem, vehicle, path, {})
            continue
        if not isinstance(entry, dict):
            fail(where, 'expected a vehicle file or {base: FILE, vary: {key: [values]}}, '
                        f'got {entry!r}')
        for key in entry:
            if key not in VEHICLE_KEYS:
                fail(where, f'unknown key {key!r} (known: {", ".join(VEHICLE_KEYS)})')
        if 'base' not in entry:
            fail(where, "missing key 'base' (the vehicle file the variations start from)")
        path = _vehicle_path(entry['base'], base_dir, f'{where}.base', fail)
        try:
            base = load_vehicle(path)
        except ValueError as exc:
            fail(f'{where}.base', str(exc))
        fixed = {}
        for key, v in (entry.get('set') or {}).items():
            if key not in PARAMETER_NAMES:
                fail(f'{where}.set', f'unknown vehicle parameter {key!r} (known: {known})')
            fixed[key] = _number(v, f'{where}.set.{key}', fail)
        vary = entry.get('vary') or {}
        if not isinstance(vary, dict):
            fail(f'{where}.vary', f'expected a mapping of parameter: [values], got {vary!r}')
        grid = {}
        for key, values in vary.items():
            if key not in PARAMETER_NAMES:
                fail(f'{where}.vary', f'unknown vehicle parameter {key!r} (known: {known})')
            values = _nonempty_list(values, f'{where}.vary.{key}', fail)
            grid[key] = [_number(v, f'{where}.vary.{key}[{k}]', fail)
                         for k, v in enumerate(values)]
            if len(set(grid[key])) != len(grid[key]):
                fail(f'{where}.vary.{key}', 'a value is listed twice')
            if key not in varied:
                varied.append(key)
        stem = str(entry.get('label') or path.stem)
        for combo in itertools.product(*grid.values()):
            variant = dict(zip(grid, combo))
            label = ' '.join([stem] + [f'{k}={v:g}' for k, v in variant.items()])
            values = {**base.as_dict(), **fixed, **variant}
            try:
                vehicle = vehicle_from_mapping(values, f'{where} ({label})')
            except ValueError as exc:
                fail('', str(exc))
            add(label, vehicle, path, variant)
    return tuple(out), tuple(varied)


def _parse_roads(entries, base_dir: Path, fail, where) -> tuple[StudyRoad, ...]:
    out, seen = [], set()
    for i, entry in enumerate(entries):
        road = _parse_road(entry, base_dir, fail, f'{where}[{i}]')
        if road.source.text in seen:
            fail(where, f'{entry!r} is listed twice')
        seen.add(road.source.text)
        out.append(road)
    return tuple(out)


def _parse_road(entry, base_dir: Path, fail, where) -> StudyRoad:
    from road_profile.roads import RoadSource, parse_road
    if not isinstance(entry, str):
        fail(where, f'expected iso:CLASS or a profile file, got {entry!r}')
    try:
        source = parse_road(entry)
    except ValueError as exc:
        fail(where, str(exc))
    if source.kind == 'iso':
        return StudyRoad(source.text, source, {'road_class': source.what},
                         {'iso_class': source.what})
    path = (base_dir / source.what).resolve()
    if not path.is_file():
        fail(where, f'no such road file {entry!r} (paths are relative to the SPEC\'s directory)')
    from road_profile.analysis import analyze_road_file
    try:
        fit = analyze_road_file(str(path))[1]
    except ValueError as exc:
        fail(where, str(exc))
    # the design spectrum of a profile file, as ``ridecomfort optimize --road FILE`` takes it
    return StudyRoad(entry, RoadSource('file', str(path)),
                     {'road_gd_n0': fit['Gd_n0'], 'road_w': fit['w']},
                     {'file': str(path), 'Gd_n0': fit['Gd_n0'], 'w': fit['w']})


def _parse_speeds(value, fail) -> tuple[float, ...]:
    from suspension_optimizer.problem import SETTING_BY_NAME
    speeds = []
    for i, v in enumerate(_nonempty_list(value, 'speeds_kmh', fail)):
        try:
            speeds.append(SETTING_BY_NAME['speed_kmh'].normalize(v))
        except ValueError as exc:
            fail(f'speeds_kmh[{i}]', str(exc))
    if len(set(speeds)) != len(speeds):
        fail('speeds_kmh', 'a speed is listed twice')
    return tuple(speeds)


def _parse_designs(value, fail) -> tuple[str, ...]:
    designs = _nonempty_list(value, 'designs', fail)
    for d in designs:
        if d not in DESIGNS:
            fail('designs', f'unknown design {d!r} (known: {", ".join(DESIGNS)})')
    if len(set(designs)) != len(designs):
        fail('designs', 'a design is listed twice')
    return tuple(designs)


def _parse_seeds(value, fail) -> tuple[int, ...]:
    seeds = _nonempty_list(value, 'seeds', fail)
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2 ** 63:
            fail(f'seeds[{i}]', f'expected a whole number >= 0, got {s!r}')
    if len(set(seeds)) != len(seeds):
        fail('seeds', 'a seed is listed twice')
    return tuple(seeds)


def _parse_optimizer(value, base_dir: Path, fail):
    from suspension_optimizer.problem import SETTING_BY_NAME
    if not isinstance(value, dict):
        fail('optimizer', f'expected a mapping of optimiser settings, got {value!r}')
    known = ['road'] + [name for name in SETTING_BY_NAME if name not in ROAD_SETTINGS]
    settings = {}
    for key, v in value.items():
        if key not in known:
            fail('optimizer', f'unknown key {key!r} (known: {", ".join(known)})')
        if key == 'road':
            continue
        try:
            settings[key] = SETTING_BY_NAME[key].normalize(v)
        except ValueError as exc:
            fail(f'optimizer.{key}', str(exc))
    road = _parse_road(value.get('road', 'iso:C'), base_dir, fail, 'optimizer.road')
    return settings, road


def _parse_time(value, fail) -> dict:
    from halfcar_model.ride import MAX_RIDE_SAMPLES
    from ride_common.constants import MAX_RIDE_FS, MIN_RIDE_FS
    if not isinstance(value, dict):
        fail('time', f'expected a mapping of {", ".join(TIME_KEYS)}, got {value!r}')
    out = dict(TIME_DEFAULTS)
    for key, v in value.items():
        if key not in TIME_KEYS:
            fail('time', f'unknown key {key!r} (known: {", ".join(TIME_KEYS)})')
        if key == 'synthesis':
            if v not in ('spectral', 'harmonic'):
                fail('time.synthesis', f'unknown synthesis {v!r} (spectral or harmonic)')
            out[key] = v
        elif v is None and key in ('duration_s', 'envelope_m'):
            out[key] = None
        else:
            out[key] = _number(v, f'time.{key}', fail)
    if not MIN_RIDE_FS <= out['fs_hz'] <= MAX_RIDE_FS:
        fail('time.fs_hz', f'must be {MIN_RIDE_FS:g}..{MAX_RIDE_FS:g} Hz, got {out["fs_hz"]!r}')
    duration = out['duration_s']
    if duration is not None and not 0 < duration * out['fs_hz'] <= MAX_RIDE_SAMPLES:
        fail('time.duration_s', f'must be > 0 s and at most {MAX_RIDE_SAMPLES:,} samples, '
                                f'got {duration!r}')
    if out['envelope_m'] is not None and not 0 < out['envelope_m'] <= 10:
        fail('time.envelope_m', f'must be > 0 and <= 10 m, got {out["envelope_m"]!r}')
    return out


def _check_problem(spec: StudySpec, fail) -> None:
    """The optimiser's own checks (e.g. grid x lines within one sweep) before any task runs."""
    from suspension_optimizer.problem import problem_from_settings
    try:
        problem_from_settings(spec.vehicles[0].vehicle, design_settings(spec, spec.design_road))
    except ValueError as exc:
        fail('optimizer', str(exc))


def design_settings(spec: StudySpec, road: StudyRoad, speed_kmh: float | None = None) -> dict:
    """The optimiser settings of a cell (or, without ``speed_kmh``, of the design speed)."""
    s = {**spec.optimizer, **road.settings}
    if speed_kmh is not None:
        s['speed_kmh'] = speed_kmh
    return s


# -- the tasks (run on the workers: plain functions of plain arguments) --------------------------

def optimize_task(vehicle, settings: dict) -> dict:
    """The ``ridecomfort optimize`` designs of ``vehicle`` under ``settings``: the reference,
    quarter-car and half-car optimum reports at that operating point, and why none is feasible
    if so."""
    from suspension_optimizer.optimize import optimize
    from suspension_optimizer.problem import problem_from_settings
    result = optimize(problem_from_settings(vehicle, settings))
    out = {name: design.as_dict() for name, design in result.designs.items()}
    return {**out, 'infeasible': result.infeasible, 'evaluations': result.evaluations}


def _design_parameters(vehicle, point: dict | None, reoptimized: dict | None, designs) -> dict:
    from halfcar_model.vehicle import SUSPENSION_NAMES
    out = {}
    for name in designs:
        if name == 'reference':
            out[name] = {key: float(getattr(vehicle, key)) for key in SUSPENSION_NAMES}
        elif name == 'reoptimize':
            out[name] = dict(reoptimized['optimum']['parameters'])
        else:
            out[name] = dict(point[name]['parameters'])
    return out


def _design_row(name: str, params: dict, vehicle, violated, objective, feasible) -> dict:
    from suspension_optimizer.evaluation import axle_properties
    row = {'design': name, 'objective': float(objective), 'feasible': bool(feasible),
           'violated': ','.join(violated), **{k: float(v) for k, v in params.items()}}
    for side in AXLES:
        f, zeta = axle_properties(params[f'{side}_suspension_stiffness'],
                                  params[f'{side}_suspension_damping'],
                                  getattr(vehicle, f'{side}_sprung_mass'))
        row[f'{side}_natural_frequency_hz'], row[f'{side}_damping_ratio'] = float(f), float(zeta)
    return row


def _violated(margins: dict, i: int | None = None) -> list[str]:
    # the optimiser's feasibility test (Assessment.feasible): a margin below -1e-9 is violated
    return sorted(name for name, m in margins.items() if float(m if i is None else m[i]) < -1e-9)


def frequency_cells(vehicle, settings: dict, speeds, designs, point, reoptimized) -> list[dict]:
    """The cells of one vehicle on one road (``settings``: the optimiser settings with the
    road): every design at every speed, all designs of a speed in one batched evaluation
    (the optimiser's own, so each value is what ``ridecomfort optimize`` reports)."""
    import numpy as np
    from comfort_eval.safety import gaussian_lift_off_fraction
    from suspension_optimizer.optimize import _assess, reference_metrics
    from suspension_optimizer.problem import problem_from_settings
    params = _design_parameters(vehicle, point, reoptimized, designs)
    names = list(params)
    k_f, k_r, c_f, c_r = (np.array([params[n][key] for n in names]) for key in
                          ('front_suspension_stiffness', 'rear_suspension_stiffness',
                           'front_suspension_damping', 'rear_suspension_damping'))
    rows = []
    for speed in speeds:
        problem = problem_from_settings(vehicle, {**settings, 'speed_kmh': speed})
        reference = reference_metrics(problem)
        metrics, assessment = _assess(problem, reference, k_f, c_f, k_r, c_r)
        feasible = assessment.feasible
        for i, name in enumerate(names):
            m = {key: float(value[i]) for key, value in metrics.items()}
            row = {'speed_kmh': float(speed), 'seed': None, 'seat_aw': m['seat_aw'],
                   'seat_mtvv': None, 'seat_vdv': None}
            for side in AXLES:
                row[f'{side}_rdl_rms'] = m[f'{side}_rdl_rms']
                row[f'{side}_rdl_3sigma'] = 3 * m[f'{side}_rdl_rms']
                row[f'{side}_lift_off_fraction'] = float(
                    gaussian_lift_off_fraction(m[f'{side}_rdl_rms']))
                row[f'{side}_deflection_rms'] = m[f'{side}_deflection_rms']
                row[f'{side}_deflection_3sigma'] = 3 * m[f'{side}_deflection_rms']
            row.update(_design_row(name, params[name], vehicle, _violated(assessment.margins, i),
                                   assessment.objective[i], feasible[i]))
            rows.append(row)
    return rows


def time_cells(vehicle, settings: dict, road_text: str, speed: float, designs, seeds,
               timecfg: dict, point, reoptimized) -> list[dict]:
    """The cells of one vehicle on one road at one speed in the time domain: a ride per design
    and seed (a file road is driven whole, once), ``ridecomfort simulate`` for each, the
    objective against the reference design's ride over the same road."""
    from road_profile.roads import parse_road
    from suspension_optimizer.evaluation import assess_half_car
    from suspension_optimizer.optimize import _with_bounds
    from suspension_optimizer.problem import problem_from_settings
    from .summaries import simulate_ride
    road = parse_road(road_text)
    params = _design_parameters(vehicle, point, reoptimized, designs)
    reference_params = _design_parameters(vehicle, None, None, ['reference'])['reference']
    problem = problem_from_settings(vehicle, {**settings, 'speed_kmh': speed})
    rows = []
    for seed in (seeds if road.kind == 'iso' else [None]):
        def ride(p):
            result = simulate_ride(vehicle.replace(**p), road, speed, timecfg['fs_hz'],
                                   timecfg['duration_s'], 0 if seed is None else seed,
                                   timecfg['synthesis'], timecfg['envelope_m'])
            metrics = {'seat_aw': result.seat.aw}
            for side in AXLES:
                metrics[f'{side}_rdl_rms'] = result.rdl[side].rms
                metrics[f'{side}_deflection_rms'] = result.deflection[side].rms
            return result, metrics
        reference = ride(reference_params)[1]
        for name, p in params.items():
            result, m = ride(p)
            kf, cf = p['front_suspension_stiffness'], p['front_suspension_damping']
            kr, cr = p['rear_suspension_stiffness'], p['rear_suspension_damping']
            a = _with_bounds(problem, assess_half_car(problem, m, reference, kf, cf, kr, cr),
                             {'front': (kf, cf), 'rear': (kr, cr)})
            row = {'speed_kmh': float(speed), 'seed': seed, 'seat_aw': float(result.seat.aw),
                   'seat_mtvv': float(result.seat.mtvv), 'seat_vdv': float(result.seat.vdv)}
            for side in AXLES:
                rdl, defl = result.rdl[side], result.deflection[side]
                row[f'{side}_rdl_rms'] = float(rdl.rms)
                row[f'{side}_rdl_3sigma'] = 3 * float(rdl.rms)
                row[f'{side}_lift_off_fraction'] = float(rdl.lift_off_fraction)
                row[f'{side}_deflection_rms'] = float(defl.rms)
                row[f'{side}_deflection_3sigma'] = float(defl.three_sigma)
            row.update(_design_row(name, p, vehicle, _violated(a.margins), a.objective,
                                   a.feasible))
            rows.append(row)
    return rows


# -- the plan -------------------------------------------------------------------------------------

@dataclasses.dataclass
class Task:
    """One task of the plan: ``fn(*args)`` where an argument that is a :class:`Task` stands for
    its result. ``uses``: the (vehicle, road) indices of the SPEC whose cells it computes (road
    None: the design point); more than one when vehicles or roads of the SPEC coincide."""

    key: str
    kind: str                           # 'optimize' or 'cells'
    fn: Any
    args: tuple
    uses: list = dataclasses.field(default_factory=list)
    speeds: tuple = ()

    @property
    def deps(self) -> list['Task']:
        return [a for a in self.args if isinstance(a, Task)]


def _key(kind: str, payload) -> str:
    text = json.dumps({'format': PART_FORMAT, 'kind': kind, 'payload': payload}, sort_keys=True,
                      default=lambda o: o.as_dict() if hasattr(o, 'as_dict') else repr(o))
    return f'{kind}-{hashlib.sha256(text.encode()).hexdigest()[:24]}'


def plan_tasks(spec: StudySpec) -> list[Task]:
    """Every task of the study, each after the tasks it depends on (keys are unique)."""
    tasks: dict[str, Task] = {}

    def add(key: str, kind: str, fn, args: tuple, use: tuple, speeds: tuple = ()) -> Task:
        task = tasks.setdefault(key, Task(key, kind, fn, args, speeds=speeds))
        if use not in task.uses:
            task.uses.append(use)
        return task

    def optimization(i: int, road: StudyRoad, road_index) -> Task:
        v = spec.vehicles[i].vehicle
        settings = design_settings(spec, road)
        key = _key('optimize', {'vehicle': v.as_dict(), 'settings': _plain(settings)})
        return add(key, 'optimize', optimize_task, (v, settings), (i, road_index))

    for i, sv in enumerate(spec.vehicles):
        v = sv.vehicle
        point = None
        if {'quarter_car', 'optimum'} & set(spec.designs):
            point = optimization(i, spec.design_road, None)
        for j, road in enumerate(spec.roads):
            reopt = optimization(i, road, j) if 'reoptimize' in spec.designs else None
            settings = design_settings(spec, road)
            common = {'vehicle': v.as_dict(), 'settings': _plain(settings),
                      'designs': list(spec.designs), 'point': point.key if point else None,
                      'reoptimized': reopt.key if reopt else None}
            if spec.method == 'frequency':
                speeds = spec.speeds_kmh
                key = _key('cells', {**common, 'method': 'frequency', 'speeds': list(speeds)})
                args = (v, settings, speeds, spec.designs, point, reopt)
                add(key, 'cells', frequency_cells, args, (i, j), speeds)
                continue
            for speed in spec.speeds_kmh:
                key = _key('cells', {**common, 'method': 'time', 'road': road.source.text,
                                     'speed': speed, 'seeds': list(spec.seeds), 'time': spec.time})
                args = (v, settings, road.source.text, speed, spec.designs, spec.seeds, spec.time,
                        point, reopt)
                add(key, 'cells', time_cells, args, (i, j), (speed,))
    return list(tasks.values())


# -- running it ----------------------------------------------------------------------------------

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


def run_study(spec: StudySpec, out, scheduler: str | None = None, workers: int | None = None,
              resume: bool = False, progress: bool = False, command: str | None = None,
              figures: bool = True) -> dict:
    """Run (or, with ``resume``, finish) the study into directory ``out``; the study.json summary.

    Writes ``study.parquet``, ``study.csv`` (one row per cell, :data:`CELL_COLUMNS` plus the
    varied parameters), ``study.json``, ``spec.yaml`` (the SPEC as given), the figures (unless
    ``figures`` is false), and ``parts/`` (each finished task, for ``--resume``)."""
    from .cluster import error_line, executor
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
        handles = {}
        for key, task in needed.items():
            args = [a if not isinstance(a, Task) else handles[a.key] if a.key in handles
                    else done[a.key] for a in task.args]
            handles[key] = ex.submit(key, task.fn, *args)
        for handle, result, error in ex.completed(list(handles.values())) if needed else ():
            if error is not None:
                failures.append((handle.key, error))
                continue
            _save_part(parts, handle.key, result)
            done[handle.key] = result
        if needed:
            where, n_workers = ex.description, ex.workers
    elapsed = time.perf_counter() - t0
    if failures:
        key, error = failures[0]
        raise RuntimeError(f'{len(failures)} of {len(needed)} tasks failed (first: {key}: '
                           f'{error_line(error)}); the finished ones are kept in {parts}: rerun '
                           'with --resume')
    rows = cell_rows(spec, plan, done)
    summary = {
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
    summary['files'] = write_outputs(spec, rows, summary, out, figures)
    return summary


def cell_rows(spec: StudySpec, plan: list[Task], done: dict) -> list[dict]:
    """The study's table: one row per cell (x seed), in SPEC order (vehicles, roads, speeds,
    designs, seeds), whatever order the tasks finished in."""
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
    """Per vehicle, road and design: seat a_w over the speeds (mean, max) and how many cells
    meet every constraint."""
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


def provenance(command: str | None = None) -> dict:
    """Software versions and the checkout, to reproduce the study."""
    import platform
    from importlib.metadata import PackageNotFoundError, version
    from .provenance import SUITE_PACKAGES, git_revision
    versions = {'python': platform.python_version()}
    for name in ('numpy', 'scipy', 'numba', 'dask', 'distributed', 'pyarrow', 'matplotlib',
                 'PyYAML', *SUITE_PACKAGES):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return {'created_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'command': command,
            'cwd': os.getcwd(), 'versions': versions,
            'git': git_revision(Path(__file__).resolve().parent),
            'platform': platform.platform()}


# -- outputs ------------------------------------------------------------------------------------

def write_table(rows: list[dict], types: dict, out: Path, stem: str) -> dict:
    """``stem.parquet`` (typed columns, nulls where a value does not apply) and ``stem.csv``
    (numbers as Python's shortest round-trip repr, empty for null). Returns the file names."""
    import csv
    import pyarrow as pa
    import pyarrow.parquet as pq
    arrow = {str: pa.string(), float: pa.float64(), int: pa.int64(), bool: pa.bool_()}
    names = list(types)
    schema = pa.schema([(name, arrow[types[name]]) for name in names])
    table = pa.Table.from_pylist([{n: r.get(n) for n in names} for r in rows], schema=schema)
    pq.write_table(table, out / f'{stem}.parquet')
    with open(out / f'{stem}.csv', 'w', newline='', encoding='utf-8') as f:
        w = csv.writer(f)
        w.writerow(names)
        for r in rows:
            w.writerow(['' if r.get(n) is None else repr(r[n]) if isinstance(r[n], float)
                        else str(r[n]).lower() if isinstance(r[n], bool) else r[n] for n in names])
    return {'parquet': f'{stem}.parquet', 'csv': f'{stem}.csv'}


def write_outputs(spec: StudySpec, rows: list[dict], summary: dict, out: Path,
                  figures: bool = True) -> dict:
    from ride_common.jsonable import write_json
    from .study_figures import study_figures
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
