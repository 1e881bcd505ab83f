"""A study's SPEC (YAML).

It has its keys read and checked into a :class:`StudySpec`, each error one line naming the key or
value (:class:`SpecError`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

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


class SpecError(ValueError):
    """A SPEC that cannot be run; the message is one line naming the key or value."""


@dataclasses.dataclass(frozen=True)
class StudyVehicle:
    """A vehicle of the SPEC: its label, the vehicle, its file and the parameters varied in it."""

    label: str
    vehicle: Any                        # halfcar_model.vehicle.Vehicle
    source: str                         # the file (absolute path)
    varied: dict                        # parameter -> value of this variant


@dataclasses.dataclass(frozen=True)
class StudyRoad:
    """A road as the SPEC names it, its source and the optimiser settings of its spectrum.

    The name is ``label``, files are absolute, the settings describe its spectrum by a class or the
    ISO 8608 fit of a file.
    """

    label: str
    source: Any                         # road_profile.roads.RoadSource
    settings: dict
    info: dict


@dataclasses.dataclass(frozen=True)
class StudySpec:
    """A study's SPEC as read and checked (see the module docstring)."""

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
        """Return the speed (km/h) of the design point: the optimiser's, else its default."""
        from suspension_optimizer.problem import DEFAULTS
        return self.optimizer.get('speed_kmh', DEFAULTS['speed_kmh'])

    def describe(self) -> dict:
        """Return the resolved SPEC (what ran), for study.json."""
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
    """Read and check a SPEC file (see the module docstring).

    :class:`SpecError` names the first unknown key or bad value.
    """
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
    """Return a SPEC from its mapping ``data``; relative paths are taken from ``base_dir``."""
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
    out: dict[str, Any] = dict(TIME_DEFAULTS)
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
    """Run the optimiser's own checks (e.g. grid x lines within one sweep) before any task runs."""
    from suspension_optimizer.problem import problem_from_settings
    try:
        problem_from_settings(spec.vehicles[0].vehicle, design_settings(spec, spec.design_road))
    except ValueError as exc:
        fail('optimizer', str(exc))


def design_settings(spec: StudySpec, road: StudyRoad, speed_kmh: float | None = None) -> dict:
    """Return the optimiser settings of a cell (or, without ``speed_kmh``, of the design speed)."""
    s = {**spec.optimizer, **road.settings}
    if speed_kmh is not None:
        s['speed_kmh'] = speed_kmh
    return s
