"""The robustness catalogue: every verb and numeric option of ``ridecomfort`` and the file
inputs (vehicle files, road profiles, acceleration CSVs, bags), each run as a real process of
``python -m ridecomfort.cli`` with a timeout and an address-space limit, two at a time; writes
``docs/robustness.md`` (every input with its outcome, and the totals).

    python tools/robustness.py [--out docs/robustness.md] [--jobs 2] [--only SUBSTRING]

Not part of the test suite (several minutes); the property tests next to each package are.

The contract for every input: one line ``ridecomfort <verb> ...: error: ...`` and exit
status 2, or a result; never a traceback, a hang, a blown memory limit, a Python warning
beside the line, or nonsense accepted. Each case says what nonsense is for it:

* ``error``: the input is nonsense (NaN, infinity, 1e300, a negative length, a damaged file
  whose content cannot be used...) and must be refused;
* ``result``: a valid input, which must give a result;
* ``either``: a legitimate edge (0 where it means something, a tiny positive number, a cut
  bag whose complete chunks survive): a refusal or a result.

A result is nonsense if it holds a null, NaN or infinite number (but for the keys a case
names as undefined, e.g. the crest factor of a zero signal) or fails the case's own check
(e.g. a bag with a corrupt chunk must not be called complete).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import datetime
import json
import math
import os
from pathlib import Path
import re
import resource
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from typing import Callable

ROOT = Path(__file__).resolve().parent.parent
SRC_PATH = os.pathsep.join(str(p) for p in sorted((ROOT / 'src').iterdir()) if p.is_dir())
#: Address space of one case, bytes: a case past it is a memory blow-up.
MEMORY_LIMIT = 4 << 30
TIMEOUT_S = 120.0
#: Result keys undefined (null) for a signal that is exactly zero: max|a|/a_w and the ratios to a_w
#: are 0/0 (documented in comfort_eval.metrics); a case lists them where its signal is zero.
ZERO_SIGNAL = ('crest_factor', 'mtvv_ratio', 'vdv_ratio')
#: Result keys whose null means "not asked for" (an option left off), never a lost number.
OPTION_ECHOES = ('highpass_m', 'resampled', 'envelope_m')
#: A seat IMU that measures z only (the suite's): its x and y are zero signals (paths in a result).
ZERO_AXES = tuple(f'axes.{a}.{k}' for a in 'xy' for k in ZERO_SIGNAL)
#: Result keys null by design where a record does not say them: a bag analysed without the
#: vehicle file does not know where the stops are (comfort_eval.events.STOP_KEYS, stops_from);
#: the linear model's RDL statistics exist for a nonlinear ride only.
NOT_RECORDED = ('stops_from', 'bump_stop_fraction', 'rebound_stop_fraction', 'stop_fraction', 'stop_events',
                'max_stop_force_N', 'linear_rdl', 'rdl_rms_linear', 'rdl_min_linear', 'rdl_max_abs_linear',
                'lift_off_fraction_linear',
                'loss')     # bag info: null = not counted (a bag that the ride_bag recorder did not write)
#: An RDL is a load over the static load: undefined for a static load of zero.
ZERO_STATIC_LOAD = ('rdl', 'rdl_rms', 'rdl_min', 'rdl_max_abs', 'rdl_3sigma')
PARSE_ONLY = ('import sys\nfrom ridecomfort.cli import build_parser\n'
              'build_parser().parse_args(sys.argv[1:])\nprint("{}")\n')


@dataclasses.dataclass
class Case:
    group: str
    label: str                       # the input as shown in the table
    argv: list[str]
    expect: str                      # 'error', 'result' or 'either'
    note: str = ''
    parse_only: bool = False         # verbs that start the ROS graph or a server: the parser only
    undefined: tuple[str, ...] = ()  # result keys allowed to be null
    check: Callable[[dict], str | None] | None = None
    timeout: float = TIMEOUT_S


@dataclasses.dataclass
class Outcome:
    kind: str                        # clean error, result, traceback, hang, memory, warning
    detail: str
    seconds: float
    nonsense: str = ''


def _limit():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))


def run_case(case: Case, workdir: Path) -> Outcome:
    env = {k: v for k, v in os.environ.items() if k != 'RIDECOMFORT_DEBUG'}
    env.update(PYTHONPATH=SRC_PATH, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID='95')
    command = [sys.executable, '-c', PARSE_ONLY] if case.parse_only else [sys.executable, '-m', 'ridecomfort.cli']
    start = time.monotonic()
    try:
        proc = subprocess.run([*command, *case.argv], capture_output=True, text=True, timeout=case.timeout,
                              env=env, cwd=workdir, preexec_fn=_limit, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return Outcome('hang', f'no answer in {case.timeout:g} s', time.monotonic() - start)
    seconds = time.monotonic() - start
    err = proc.stderr.strip()
    lines = err.splitlines()
    last = lines[-1] if lines else ''
    if 'MemoryError' in err or 'not enough memory' in err or proc.returncode < 0:
        return Outcome('memory', last or f'killed by signal {-proc.returncode}', seconds)
    if 'Traceback' in err or proc.returncode not in (0, 2):
        return Outcome('traceback', last or f'exit status {proc.returncode}', seconds)
    if re.search(r'\w+Warning\b', err):
        return Outcome('warning', next(line for line in lines if re.search(r'\w+Warning\b', line)), seconds)
    if proc.returncode == 2:
        errors = [line for line in lines if 'error:' in line]
        if len(errors) != 1 or errors[0] != last or not re.match(r'^ridecomfort( [\w -]+)?: error: ', last):
            return Outcome('traceback', f'not one error line: {err[:200]!r}', seconds)
        outcome = Outcome('clean error', last.split('error: ', 1)[1], seconds)
        if case.expect == 'result':
            outcome.nonsense = 'a valid input refused'
        return outcome
    try:
        result = json.loads(proc.stdout) if proc.stdout.strip() else {}
    except json.JSONDecodeError:
        result = {}
    outcome = Outcome('result', _summary(result), seconds)
    if case.expect == 'error':
        outcome.nonsense = 'nonsense accepted'
    else:
        bad = _non_finite(result, case.undefined + OPTION_ECHOES + NOT_RECORDED)
        if bad:
            outcome.nonsense = f'null/non-finite number at {bad}'
        elif case.check:
            outcome.nonsense = case.check(result) or ''
    return outcome


def _non_finite(value, undefined, where='') -> str | None:
    if isinstance(value, dict):
        for k, v in value.items():
            if k in undefined or f'{where}.{k}'.lstrip('.') in undefined:
                continue
            bad = _non_finite(v, undefined, f'{where}.{k}')
            if bad:
                return bad
    elif isinstance(value, list):
        for i, v in enumerate(value):
            bad = _non_finite(v, undefined, f'{where}[{i}]')
            if bad:
                return bad
    elif value is None or (isinstance(value, float) and not math.isfinite(value)):
        return where or 'result'
    return None


def _summary(result: dict) -> str:
    for key in ('seat_aw', 'aw', 'Gd_n0', 'body_mass', 'samples', 'message_count', 'iso_class'):
        if key in result:
            value = result[key]
            return f'{key} = {value:.4g}' if isinstance(value, float) else f'{key} = {value}'
    if 'optimum' in result:
        return f'optimum objective {result["optimum"].get("objective", 0):.4f}'
    if 'modes' in result:
        return f'{len(result["modes"])} modes'
    if 'freq_hz' in result:
        return f'{len(result["freq_hz"])} frequencies'
    return 'result' if result else 'accepted by the parser' if result == {} else 'result'


# -- the catalogue ----------------------------------------------------------------------------

SCALAR_VALUES = ['0', '-1', 'nan', 'inf', '-inf', '1e300', '-1e300', '1e-300', '99999999999999999999999',
                 '9' * 5000, 'abc', '', '--', '0x10']
LIST_VALUES = ['0,0', '-1,1', '1,0', 'nan,1', '1,inf', '1e300,1e301', '0.5,1', '1,2,3', ',', 'a,b', '1e-300,1']
#: (verb, option, value) whose value is a legitimate input: a result or a refusal, both fine.
EITHER = {
    ('simulate', '--seed', '0'), ('road generate', '--seed', '0'), ('graph', '--seed', '0'),
    ('report', '--seed', '0'), ('optimize', '--alpha', '0'), ('report', '--alpha', '0'),
    ('graph', '--length-m', '0'), ('view', '--port', '0'),
    ('optimize', '--gd', '0'),                      # documented: 0 = the class's level
    ('optimize', '--check-seed', '0'), ('validate', '--seed', '0'),
    ('optimize', '--check-designs', '0'),           # documented: only the three reported designs
    ('identify', '--gain-tolerance', '0'),          # an exact calibration of the sensor gains
    ('view', '--settle', '0'),                      # serve at once, without waiting for the clients
}
for flag in ('--kf-bounds', '--kr-bounds', '--cf-bounds', '--cr-bounds'):
    EITHER.add(('optimize', flag, '0,0'))           # documented: [0, 0] = implied by the constraints
RESULT_LISTS = {('frf', '--freqs'): {'0.5,1', '1,2,3'}, ('report', '--speeds'): {'0.5,1', '1,2,3'},
                ('evaluate', '--axis-factors'): {'1,2,3'}, ('validate', '--speeds-kmh'): {'1,2,3'},
                ('identify', '--speeds-kmh'): {'1,2,3'}, ('report', '--validate-speeds-kmh'): {'1,2,3'},
                ('evaluate', '--mounting-rpy'): {'1,2,3'}, ('bag analyze', '--mounting-rpy'): {'1,2,3'},
                ('bag analyze-many', '--mounting-rpy'): {'1,2,3'}}


def _verbs(parser, path=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _verbs(sub, path + (name,))
    if path and not any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
        yield path, parser


def numeric_options():
    """(verb path, option, takes a list) of every option of build_parser() that reads numbers."""
    from ridecomfort.cli import build_parser
    found = []
    for path, parser in _verbs(build_parser()):
        for action in parser._actions:
            if not action.option_strings or action.type is None:
                continue
            kinds = []
            for text in ('2', '0.01', '100', '1000', '0.5,1', '0.2,0.4', '1,2,3'):
                try:
                    value = action.type(text)
                except Exception:
                    continue
                values = list(value.values()) if isinstance(value, dict) else value
                if isinstance(values, (int, float)) and not isinstance(values, bool):
                    kinds.append('scalar')
                elif isinstance(values, (list, tuple)) and values and all(isinstance(v, (int, float))
                                                                           for v in values):
                    kinds.append('list')
            if kinds:
                found.append((path, action.option_strings[0], kinds[0] == 'list'))
    return found


class Files:
    """The input files of the catalogue, made in a temporary directory."""

    def __init__(self, root: Path):
        self.root = root
        self.labels: dict[str, str] = {}

    def path(self, name: str) -> str:
        p = str(self.root / name)
        self.labels[p] = f'<{name}>'
        return p

    def text(self, name: str, text: str) -> str:
        p = self.path(name)
        Path(p).write_text(text, encoding='utf-8')
        return p

    def data(self, name: str, data: bytes) -> str:
        p = self.path(name)
        Path(p).write_bytes(data)
        return p

    def sparse(self, name: str, size: int) -> str:
        p = self.path(name)
        with open(p, 'wb') as f:
            f.truncate(size)
        return p


def vehicle(body: str) -> str:
    return '/**:\n  ros__parameters:\n    vehicle:\n' + ''.join(f'      {line}\n' for line in body.splitlines())


def make_bag(path: Path, n: int = 600, static=(2500.0, 2600.0)):
    from sensor_msgs.msg import Imu, JointState

    from ride_bag import BagWriter
    from ride_common.timestamps import split_nanoseconds
    from ridecomfort_ros.messages import write_message
    t0 = 1_700_000_000_000_000_000
    with BagWriter(path, chunk_size=4096) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        w.add_topic('/vehicle/axles', 'sensor_msgs/msg/JointState')
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState')
        write_message(w, '/vehicle/static_tire_load', JointState(name=['front_tire', 'rear_tire'],
                                                                effort=list(static)), t0)
        for i in range(n):
            t = t0 + i * 5_000_000
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = split_nanoseconds(t)
            m.linear_acceleration.z = 9.80665 + 0.5 * math.sin(2 * math.pi * 4.0 * i / 200)
            write_message(w, '/vehicle/seat/imu', m, t)
            js = JointState(name=['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire'],
                            position=[0.01 * math.sin(i / 10), 0.01, 0.001, 0.001], velocity=[0.0] * 4,
                            effort=[100.0, 100.0, 2500.0 + 100 * math.sin(i / 7), 2600.0])
            js.header.stamp = m.header.stamp
            write_message(w, '/vehicle/axles', js, t)


def file_cases(f: Files) -> list[Case]:
    import numpy as np
    cases: list[Case] = []
    rng = np.random.default_rng(0)

    # -- vehicle files: params, modes, frf ------------------------------------------------------
    bomb = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip('abcdefgh', 'bcdefghi'):
        bomb.append(f'{name}: &{name} [' + ','.join([f'*{prev}'] * 9) + ']')
    dampings = ''.join(f'{n}: 0.0\n' for n in ('seat_damping', 'front_suspension_damping',
                                               'rear_suspension_damping', 'front_tire_damping', 'rear_tire_damping'))
    vehicles = {
        'billion laughs (381-byte alias bomb)': ('error', '\n'.join(bomb) + '\n'),
        'an alias inside the vehicle block': ('error', vehicle('body_mass: &m 420.0\nseat_mass: *m')),
        'a merge key <<': ('error', vehicle('<<: {body_mass: 420.0}')),
        'a duplicate key': ('error', vehicle('body_mass: 420.0\nbody_mass: 421.0')),
        'sexagesimal 7:00.0 (YAML 1.1: 420)': ('error', vehicle('body_mass: 7:00.0')),
        '1.8e3 (rcl: 1800.0)': ('result', vehicle('body_mass: 1.8e3')),
        '0x1.0p9 hex float (rcl: 512.0)': ('result', vehicle('body_mass: 0x1.0p9')),
        'an integer 420 (a ROS double refuses it)': ('error', vehicle('body_mass: 420')),
        'a 1e-9 kg body mass': ('error', vehicle('body_mass: 1.0e-9')),
        'a 1e30 kg body mass': ('error', vehicle('body_mass: 1.0e30')),
        'zero damping everywhere': ('error', vehicle(dampings)),
        'seat outside the wheelbase': ('error', vehicle('seat_position: 5.0')),
        '.nan': ('error', vehicle('body_mass: .nan')),
        '-.inf': ('error', vehicle('body_mass: -.inf')),
        '1e400 (strtod ERANGE: a string)': ('error', vehicle('body_mass: 1e400')),
        '1e-400 (strtod underflow: a string)': ('error', vehicle('body_mass: 1e-400')),
        '0x1p99999 (hex float overflow)': ('error', vehicle('body_mass: 0x1p99999')),
        'a 5000-digit number': ('error', vehicle('body_mass: ' + '1' * 5000)),
        '!!str 420.0': ('error', vehicle('body_mass: !!str 420.0')),
        '"420.0" quoted': ('error', vehicle('body_mass: "420.0"')),
        'true': ('error', vehicle('body_mass: true')),
        'a list [420.0, 1.0]': ('error', vehicle('body_mass: [420.0, 1.0]')),
        'an unknown key (typo)': ('error', vehicle('body_mas: 420.0')),
        'nested 10000 deep': ('error', 'a: ' + '[' * 10000 + ']' * 10000 + '\n'),
        'two YAML documents': ('error', vehicle('body_mass: 420.0') + '---\na: 1\n'),
        'empty': ('error', ''),
        'not YAML': ('error', '/**: [\n'),
        'no vehicle block': ('error', '/**:\n  ros__parameters:\n    other: 1.0\n'),
        '/**/** x30 wildcards (regex backtracking)': ('error', '/' + '/**' * 30 + '/halfcar_model:\n'
                                                      '  ros__parameters:\n    vehicle:\n      body_mass: 400.0\n'),
    }
    for i, (what, (expect, text)) in enumerate(vehicles.items()):
        path = f.text(f'vehicle{i}.yaml', text)
        node = ['--node', '/a' * 40 + '/x'] if 'wildcards' in what else []
        for verb in (['params', '--json'], ['modes', '--json'], ['frf', '--speed-kmh', '30', '--freqs', '1,2,5',
                                                                  '--json']):
            cases.append(Case('vehicle files', f'{verb[0]} --vehicle {what}', [*verb, '--vehicle', path, *node],
                              expect))
    for i in (0, 3, 8, 28):                     # refused before any node starts
        what = list(vehicles)[i]
        cases.append(Case('vehicle files', f'graph --vehicle {what}',
                          ['graph', '--vehicle', str(f.root / f'vehicle{i}.yaml'), '--out', f.path('graph_out'),
                           *(['--node', '/a' * 40 + '/x'] if 'wildcards' in what else [])], 'error'))
    for what, argv in {'binary': ['--vehicle', f.data('bin.yaml', b'\x00\xff\xfe\x80' * 16)],
                       'a sparse 5 MB file': ['--vehicle', f.sparse('huge.yaml', 5 << 20)],
                       'a missing file': ['--vehicle', f.path('missing.yaml')],
                       'a directory': ['--vehicle', str(f.root)],
                       'a node name of 2000 levels': ['--node', '/a' * 2000]}.items():
        # the shipped file's /** entry names every node: a deep name is still a node's name
        cases.append(Case('vehicle files', f'params {what}', ['params', '--json', *argv],
                          'either' if 'node' in what else 'error'))

    # -- road profile files: road fit, simulate, response, optimize -------------------------------
    def profile(name, x, z, head='distance_m,elevation_m'):
        return f.text(name, (head + '\n' if head else '') + ''.join(f'{a!r},{b!r}\n' for a, b in zip(x, z)))

    x = np.arange(2000) * 0.25
    z = rng.normal(0, 0.005, 2000).cumsum() * 0.1
    shipped = ROOT / 'src/road_profile/road_profile/data/measured_road_profile_1.txt'
    sx, sz = np.loadtxt(shipped).T
    roads = {
        'a valid 500 m profile': ('result', profile('road_ok.csv', x.tolist(), z.tolist())),
        '1 km spacing (100 samples)': ('either', profile('road_km.csv', (np.arange(100) * 1000.0).tolist(),
                                                         rng.normal(0, 0.01, 100).tolist())),
        'distances in mm read as m': ('error', profile('road_mm_x.csv', (sx * 1000).tolist(), sz.tolist())),
        'elevations in mm read as m': ('error', profile('road_mm_z.csv', sx.tolist(), (sz * 1000).tolist())),
        'elevations near 1e300': ('error', profile('road_1e300.csv', x.tolist(), (z * 1e302).tolist())),
        'elevations near 1e-300': ('either', profile('road_1e-300.csv', x.tolist(), (z * 1e-298).tolist())),
        'a flat road': ('either', profile('road_flat.csv', x.tolist(), [0.0] * 2000)),
        'distances near 1.7e308': ('error', profile('road_dmax.csv', [-1.7e308, 0.0, 1.7e308], [0.0, 0.01, 0.0])),
        'a NaN elevation': ('error', profile('road_nan.csv', x[:10].tolist(), [0.0] * 5 + [math.nan] + [0.0] * 4)),
        'decreasing distances': ('error', profile('road_dec.csv', [0.0, 1.0, 0.5, 2.0], [0.0] * 4)),
        'a duplicate distance': ('error', profile('road_dup.csv', [0.0, 1.0, 1.0, 2.0], [0.0] * 4)),
        'one sample': ('error', profile('road_one.csv', [0.0], [0.0])),
        'a header only': ('error', f.text('road_head.csv', 'distance_m,elevation_m\n')),
        'a missing column': ('error', f.text('road_col.csv', 'distance_m,elevation_m\n0,0\n1\n2,0\n')),
        'text in a cell': ('error', f.text('road_txt.csv', 'distance_m,elevation_m\n0,0\n1,abc\n2,0\n')),
        'no known header': ('error', f.text('road_hdr.csv', 'x,y\n0,0\n1,0\n')),
        'binary': ('error', f.data('road_bin.csv', b'\xff\xfe\x00\x01' * 64)),
        'a sparse 300 MB file': ('error', f.sparse('road_huge.csv', 300 << 20)),
        'a missing file': ('error', f.path('road_missing.csv')),
        'irregular spacing (resampled)': ('result', profile('road_irr.csv', np.sort(rng.uniform(0, 500, 2000)).tolist(),
                                                            z.tolist())),
    }
    for what, (expect, path) in roads.items():
        cases.append(Case('road files', f'road fit {what}', ['road', 'fit', path, '--json'],
                          'either' if expect == 'result' and 'irregular' in what else expect))
        sim_expect = 'result' if 'valid' in what or 'irregular' in what else expect
        flat = what in ('a flat road', 'elevations near 1e-300')    # the seat does not move: 0/0 ratios
        cases.append(Case('road files', f'simulate --road {what}',
                          ['simulate', '--road', path, '--speed-kmh', '30', '--duration-s', '5', '--json'],
                          'either' if sim_expect == 'result' and 'irregular' in what else sim_expect,
                          undefined=ZERO_SIGNAL if flat else ()))
        if what in ('a valid 500 m profile', 'distances in mm read as m', 'elevations near 1e300', 'binary',
                    'a sparse 300 MB file', '1 km spacing (100 samples)'):
            cases.append(Case('road files', f'response --road {what}',
                              ['response', '--road', path, '--speed-kmh', '30', '--json'],
                              'either' if expect == 'result' else expect))
            cases.append(Case('road files', f'optimize --road {what}',
                              ['optimize', '--road', path, '--grid', '4', '--json'],
                              'either' if expect == 'result' else expect))
    for what in ('distances in mm read as m', 'elevations near 1e300', 'binary', 'a missing file'):
        cases.append(Case('road files', f'graph --road {what}',    # refused before any node starts
                          ['graph', '--road', roads[what][1], '--out', f.path('graph_out')], 'error'))
    cases.append(Case('road files', 'road fit --resample-dx 1e-9 (544 G samples)',
                      ['road', 'fit', '--resample-dx', '1e-9', '--json'], 'error'))
    cases.append(Case('road files', 'simulate --road <1 km spacing> whole road (3.3 h ride)',
                      ['simulate', '--road', roads['1 km spacing (100 samples)'][1], '--speed-kmh', '30',
                       '--fs', '50', '--json'], 'either'))

    # -- acceleration CSVs: evaluate ----------------------------------------------------------------
    def accel(name, t, columns, head=None):
        names = head or 'time_s,' + ','.join(columns)
        rows = zip(t, *columns.values())
        return f.text(name, names + '\n' + ''.join(','.join(repr(float(v)) for v in row) + '\n' for row in rows))

    t = np.arange(10000) / 1000.0
    sine = np.sin(2 * math.pi * 4 * t)
    csvs = {
        'a valid 10 s record': ('result', accel('a_ok.csv', t, {'accel_m_s2': sine}), ()),
        'an x/y/z record': ('result', accel('a_xyz.csv', t, {'x': sine, 'y': sine, 'z': sine}), ()),
        'values near 1e308': ('error', accel('a_1e308.csv', t, {'accel_m_s2': sine * 1.7e308}), ()),
        'a zero signal (crest factor 0/0)': ('either', accel('a_zero.csv', t, {'accel_m_s2': 0 * t}), ZERO_SIGNAL),
        'nanosecond stamps (1 GHz)': ('error', accel('a_ns.csv', t * 1e-6, {'accel_m_s2': sine}), ()),
        'stamps 1e6 s apart': ('error', accel('a_slow.csv', t[:20] * 1e9, {'accel_m_s2': sine[:20]}), ()),
        'stamps near 1e300': ('error', accel('a_bigt.csv', t + 1e300, {'accel_m_s2': sine}), ()),
        'a NaN value': ('error', accel('a_nan.csv', t[:10], {'accel_m_s2': np.r_[sine[:5], math.nan, sine[6:10]]}),
                        ()),
        'decreasing stamps': ('error', accel('a_dec.csv', np.r_[t[:5], t[3], t[6:10]], {'accel_m_s2': sine[:10]}), ()),
        'a gap (read across)': ('result', accel('a_gap.csv', np.r_[t[:500], t[600:1100]],
                                                {'accel_m_s2': sine[:1000]}), ()),
        'stamps in ms with their own header': ('result', accel('a_ms.csv', 1000 * t, {'ax': sine, 'ay': sine,
                                                                                     'az': 9.81 + sine},
                                                               head='time,ax,ay,az'), ()),
        'two rides (the stamps start over)': ('result', accel('a_rides.csv', np.r_[t[:3000], t[:4000]],
                                                              {'accel_m_s2': np.r_[sine[:3000], sine[:4000]]}), ()),
        'jittered stamps (resampled)': ('result', accel('a_jit.csv', t + rng.uniform(-2e-5, 2e-5, t.size),
                                                        {'accel_m_s2': sine}), ()),
        'rows of fewer columns than the header': ('error', f.text('a_cols.csv', 'time_s,accel_m_s2\n0.0\n0.001\n'),
                                                  ()),
        'a header only': ('error', f.text('a_head.csv', 'time_s,accel_m_s2\n'), ()),
        'no time column': ('error', f.text('a_notime.csv', 'accel_m_s2\n1\n2\n'), ()),
        'one row': ('error', f.text('a_one.csv', 'time_s,accel_m_s2\n0,1\n'), ()),
        'binary': ('error', f.data('a_bin.csv', b'\xff\xfe\x00\x01' * 64), ()),
        'a sparse 2 GiB + 1 file': ('error', f.sparse('a_huge.csv', (2 << 30) + 1), ()),
        'a missing file': ('error', f.path('a_missing.csv'), ()),
    }
    for what, (expect, path, undefined) in csvs.items():
        cases.append(Case('acceleration CSVs', f'evaluate {what}', ['evaluate', path, '--json'], expect,
                          undefined=undefined))
    ok, xyz = csvs['a valid 10 s record'][1], csvs['an x/y/z record'][1]
    for what, argv, expect in (
            ('--axis-factors 1,1,1 on one column (would be ignored)', [ok, '--axis-factors', '1,1,1'], 'error'),
            ('--axis-factors inf,1,1', [xyz, '--axis-factors', 'inf,1,1'], 'error'),
            ('--axis-factors 1,1,1 on x/y/z', [xyz, '--axis-factors', '1,1,1'], 'result'),
            ('--weighting Wx (unknown)', [ok, '--weighting', 'Wx'], 'error'),
            ('--weighting Wf (0.1-0.5 Hz)', [ok, '--weighting', 'Wf'], 'result'),
            ('--column missing', [ok, '--column', 'nope'], 'error'),
            ('--columns time_s,x,y,z', [xyz, '--columns', 'time_s,x,y,z'], 'result'),
            ('--columns by number 1,2,3,4', [xyz, '--columns', '1,2,3,4'], 'result'),
            ('--columns with a missing name', [xyz, '--columns', 'time_s,x,y,w'], 'error'),
            ('--columns of three', [xyz, '--columns', 'time_s,x,y'], 'error'),
            ('--time-unit ms on seconds (a 1 MHz record)', [ok, '--time-unit', 'ms'], 'error'),
            ('--sample-rate 1000 over the time column', [ok, '--sample-rate', '1000'], 'either'),
            ('--units g on x/y/z', [xyz, '--units', 'g'], 'result'),
            ('--vertical y on x/y/z', [xyz, '--vertical', 'y'], 'result'),
            ('--vertical y on one column', [ok, '--vertical', 'y'], 'error'),
            ('--vertical mounting without --mounting-rpy', [xyz, '--vertical', 'mounting'], 'error'),
            ('--mounting-rpy 0.1,0.2,0.3 on x/y/z', [xyz, '--mounting-rpy', '0.1,0.2,0.3'], 'result')):
        cases.append(Case('acceleration CSVs', f'evaluate {what}', ['evaluate', *argv, '--json'], expect))

    # -- bags: bag info, bag analyze ------------------------------------------------------------------
    good = f.root / 'bag_ok'
    make_bag(good)
    f.labels[str(good)] = '<bag>'
    mcap = next(good.glob('*.mcap'))
    data = mcap.read_bytes()

    def variant(name, mutate=None, drop=None, meta=None):
        target = f.root / name
        shutil.copytree(good, target)
        m = next(target.glob('*.mcap'))
        if mutate:
            m.write_bytes(mutate(data))
        if drop == 'metadata':
            (target / 'metadata.yaml').unlink()
        elif drop == 'mcap':
            m.unlink()
        if meta is not None:
            (target / 'metadata.yaml').write_text(meta)
        f.labels[str(target)] = f'<{name}>'
        f.labels[str(m)] = f'<{name}/{m.name}>'
        return target, m

    def flip(at):
        return lambda d: d[:int(at * len(d))] + bytes([d[int(at * len(d))] ^ 0xFF]) + d[int(at * len(d)) + 1:]

    def not_complete(result):
        bag = result.get('bag', result)
        return None if bag.get('complete') is False else 'a damaged bag called complete'

    bags = [('a good bag', good, 'result', None)]
    for frac in (0.1, 0.5, 0.9, 0.999):
        d, m = variant(f'bag_cut{int(frac * 1000)}', lambda b, frac=frac: b[:int(frac * len(b))])
        bags += [(f'cut at {100 * frac:g} % (directory)', d, 'either', not_complete),
                 (f'cut at {100 * frac:g} % (bare .mcap)', m, 'either', not_complete)]
    from ride_bag.mcapfile import McapFile
    layout = McapFile(mcap)
    chunks = sorted((c.records_offset, c.records_offset + c.records_size) for c in layout.chunks)
    layout.close()
    for k in (1, len(chunks) // 2, len(chunks) - 1):
        lo, hi = chunks[k]
        at = (lo + hi) // 2 / len(data)
        d, m = variant(f'bag_flip{k}', flip(at))
        bags.append((f'a byte flipped inside chunk {k} of {len(chunks)} (CRC)', d, 'either', not_complete))
    at = (chunks[1][1] + 29) / len(data)       # a message index record: its offsets are checked, not CRC'd
    bags.append(('a byte flipped in a message index (no CRC; records intact)',
                 variant('bag_flipindex', flip(at))[0], 'either', None))
    bags += [('no metadata.yaml', variant('bag_nometa', drop='metadata')[0], 'either', not_complete),
             ('no .mcap file', variant('bag_nomcap', drop='mcap')[0], 'error', None),
             ('metadata.yaml not YAML', variant('bag_badmeta', meta='[: :')[0], 'either', not_complete),
             ('metadata.yaml with a number for the file list',
              variant('bag_meta7', meta='rosbag2_bagfile_information: {version: 9, storage_identifier: mcap, '
                                        'relative_file_paths: 7}')[0], 'either', not_complete),
             ('metadata.yaml naming sqlite3 beside .mcap files',
              variant('bag_metasql', meta='rosbag2_bagfile_information: {version: 9, storage_identifier: '
                                          'sqlite3}')[0], 'either', not_complete)]
    sql = f.root / 'bag_sqlite'
    sql.mkdir()
    (sql / 'bag_0.db3').write_bytes(b'SQLite format 3\0')
    f.labels[str(sql)] = '<bag_sqlite>'
    bags.append(('an sqlite3 bag', sql, 'error', None))
    from ride_bag.mcapfile import MAGIC
    bags.append(('a first record claiming 2^63 bytes', Path(f.data('claim.mcap', MAGIC + b'\x01' + struct.pack(
        '<Q', 2 ** 63 - 1) + b'\0' * 64)), 'error', None))
    header = struct.pack('<I', 4) + b'ros2' + struct.pack('<I', 0)
    chunk = struct.pack('<QQQI', 0, 1, 2 ** 62, 0) + struct.pack('<I', 4) + b'zstd' + struct.pack('<Q', 16) + b'\0' * 16
    bags.append(('a zstd chunk claiming 2^62 bytes', Path(f.data('zbomb.mcap', MAGIC + b'\x01' + struct.pack(
        '<Q', len(header)) + header + b'\x06' + struct.pack('<Q', len(chunk)) + chunk)), 'either', not_complete))
    bags += [('an empty directory', Path(f.root / 'bag_empty'), 'error', None),
             ('a text file', Path(f.text('notes.mcap', 'not a bag\n')), 'error', None),
             ('a missing path', Path(f.path('bag_missing')), 'error', None)]
    (f.root / 'bag_empty').mkdir()
    f.labels[str(f.root / 'bag_empty')] = '<bag_empty>'
    for what, path, expect, check in bags:
        for verb in ('info', 'analyze'):
            analyze_expect = expect
            if verb == 'analyze' and what.startswith('a zstd chunk'):
                analyze_expect = 'error'            # no message survives
            cases.append(Case('bags', f'bag {verb} {what}', ['bag', verb, str(path), '--json'], analyze_expect,
                              check=check if expect != 'result' else None,
                              undefined=('start_ns', 'end_ns', 'first_ns', 'last_ns') + ZERO_AXES))
    static = f.root / 'bag_static0'
    make_bag(static, static=(0.0, 2600.0))
    f.labels[str(static)] = '<bag_static0>'
    cases.append(Case('bags', 'bag analyze with a zero static tyre load', ['bag', 'analyze', str(static), '--json'],
                      'either', undefined=ZERO_STATIC_LOAD + ZERO_AXES))
    for what, argv, expect in (('--vertical -z (upside down)', ['--vertical', '-z'], 'result'),
                               ('--use-orientation (identity orientations)', ['--use-orientation'], 'result'),
                               ('--units g', ['--units', 'g'], 'result'),
                               ('--timing log', ['--timing', 'log'], 'result'),
                               ('--vertical z with --mounting-rpy', ['--vertical', 'z', '--mounting-rpy', '0,0,1'],
                                'error')):
        cases.append(Case('bags', f'bag analyze {what}', ['bag', 'analyze', str(good), *argv, '--json'], expect,
                          undefined=('start_ns', 'end_ns', 'first_ns', 'last_ns') + ZERO_AXES))
    return cases


def option_cases(f: Files, good_bag: str, good_csv: str, xyz_csv: str) -> list[Case]:
    base = {
        ('bag', 'analyze'): [good_bag], ('evaluate',): [xyz_csv],
        ('frf',): {'--speed-kmh': '30', '--freqs': '1,2,5'}, ('optimize',): {'--grid': '4'},
        ('report',): {'--out': f.path('report_out')}, ('response',): {'--speed-kmh': '30'},
        ('road', 'generate'): {'--out': f.path('generated.csv'), '--length-m': '100'},
        ('simulate',): {'--road': 'iso:C', '--speed-kmh': '30', '--duration-s': '5'},
        ('bag', 'analyze-many'): [good_bag, '--out', f.path('fleet_out')],
        ('fleet', 'health'): [good_bag, '--out', f.path('health_out')],
        ('study',): [f.path('study.yaml'), '--out', f.path('study_out')],
        ('validate',): ['--bag', good_bag, '--road', 'iso:C'], ('identify',): ['--bag', good_bag, '--road', 'iso:C'],
    }
    parse_only = {('graph',), ('view',), ('report',), ('bag', 'analyze-many'), ('fleet', 'health'),
                  ('study',), ('validate',), ('identify',)}
    cases = []
    for path, option, is_list in numeric_options():
        verb = ' '.join(path)
        extra = base.get(path, {})
        if isinstance(extra, dict):
            extra = [x for k, v in extra.items() if k != option for x in (k, v)]
        for value in (LIST_VALUES if is_list else SCALAR_VALUES):
            if (verb, option, value) in EITHER or '1e-300' in value or value == '0.5,1':
                expect = 'either'           # a tiny positive number is a number: a result or a refusal
            elif is_list and value in RESULT_LISTS.get((verb, option), ()):
                expect = 'result'
            else:
                expect = 'error'
            shown = value if len(value) < 30 else f'{value[:8]}... ({len(value)} digits)'
            note = 'parser only (the verb starts the ROS graph or a server, or takes minutes)' \
                if path in parse_only else ''
            cases.append(Case(f'options: {verb}', f'{verb} {option} {shown!r}',
                              [*path, *extra, f'{option}={value}', *([] if path in parse_only else ['--json'])],
                              expect, note=note, parse_only=path in parse_only,
                              undefined=ZERO_AXES if path[0] == 'bag' else ()))
    # the valid baseline of each verb
    baseline = [['params', '--json'], ['modes', '--json'], ['frf', '--speed-kmh', '30', '--freqs', '1,2,5', '--json'],
                ['response', '--speed-kmh', '30', '--json'], ['response', '--speed-kmh', '30', '--model',
                                                              'quarter-front', '--json'],
                ['road', 'generate', '--out', f.path('generated_ok.csv'), '--json'], ['road', 'fit', '--json'],
                ['simulate', '--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '5', '--json'],
                ['optimize', '--grid', '4', '--json'], ['evaluate', good_csv, '--json'],
                ['bag', 'info', good_bag, '--json'], ['bag', 'analyze', good_bag, '--json']]
    for argv in baseline:
        cases.append(Case('valid baselines', ' '.join(a for a in argv if a != '--json'), argv, 'result',
                          undefined=ZERO_AXES if argv[0] == 'bag' else ()))
    for what, argv, expect in (
            ('simulate --duration-s 1e9', ['simulate', '--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '1e9'],
             'error'),
            ('simulate --fs 1e7', ['simulate', '--road', 'iso:C', '--speed-kmh', '30', '--fs', '1e7'], 'error'),
            ('simulate --fs 1e6 (the spectral road filter would be too long)',
             ['simulate', '--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '5', '--fs', '1e6'], 'either'),
            ('simulate --fs 1e6 --method harmonic', ['simulate', '--road', 'iso:C', '--speed-kmh', '30',
                                                    '--duration-s', '5', '--fs', '1e6', '--method', 'harmonic'],
             'either'),
            ('simulate --duration-s 1e7 (20 M samples at most)', ['simulate', '--road', 'iso:C', '--speed-kmh', '30',
                                                                  '--duration-s', '1e7'], 'error'),
            ('road generate --length-m 1e12', ['road', 'generate', '--length-m', '1e12', '--out',
                                               f.path('g1.csv')], 'error'),
            ('road generate --length-m 1e8 (10 G samples)', ['road', 'generate', '--length-m', '1e8', '--out',
                                                            f.path('g2.csv')], 'error'),
            ('road generate --dx 1e-12', ['road', 'generate', '--dx', '1e-12', '--out', f.path('g3.csv')], 'error'),
            ('road generate --gd 1e-3 --road iso:C (both)', ['road', 'generate', '--gd', '1e-3', '--road', 'iso:C',
                                                            '--out', f.path('g4.csv')], 'error'),
            ('road generate --road FILE (not iso)', ['road', 'generate', '--road', good_csv, '--out', f.path('g5.csv')],
             'error'),
            ('simulate --road iso:Z', ['simulate', '--road', 'iso:Z', '--speed-kmh', '30'], 'error'),
            ('simulate --road "" (empty)', ['simulate', '--road', '', '--speed-kmh', '30'], 'error'),
            ('optimize --grid 37 --lines 16384 (work limit)', ['optimize', '--grid', '37', '--lines', '16384'],
             'error'),
            ('response --lines 1000000', ['response', '--speed-kmh', '30', '--lines', '1000000'], 'either'),
            ('frf --freqs with 60000 values', ['frf', '--speed-kmh', '30', '--freqs', ','.join(['1'] * 60000)],
             'either'),
            ('optimize --write-vehicle into a missing directory', ['optimize', '--grid', '4', '--write-vehicle',
                                                                  f.path('nodir/out.yaml')], 'error'),
            ('simulate --out onto a file', ['simulate', '--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '2',
                                            '--out', good_csv], 'error'),
            ('an unknown verb', ['fly'], 'error'),
            ('no verb', [], 'error'),
            ('an unknown option', ['params', '--bogus'], 'error')):
        cases.append(Case('limits and usage', what, [*argv, *(['--json'] if len(argv) > 1 else [])], expect))
    return cases


# -- the report -------------------------------------------------------------------------------

def _display(text: str, labels: dict[str, str]) -> str:
    for path in sorted(labels, key=len, reverse=True):
        text = text.replace(path, labels[path])
    text = re.sub(r'/tmp/ridecomfort-robustness-\w+/', '', text)
    text = text.replace(str(ROOT) + '/', '')
    return text if len(text) <= 160 else text[:157] + '...'


def _md(text: str) -> str:
    return text.replace('|', '\\|').replace('\n', ' ')


def write_report(out: Path, results: list[tuple[Case, Outcome]], labels: dict[str, str], elapsed: float):
    kinds = ['clean error', 'result', 'traceback', 'hang', 'memory', 'warning']
    totals = {k: sum(o.kind == k for _, o in results) for k in kinds}
    nonsense = [(c, o) for c, o in results if o.nonsense]
    lines = ['# Robustness: every input tried', '',
             f'Generated by `python tools/robustness.py` on {datetime.date.today().isoformat()} '
             f'({len(results)} inputs, {elapsed / 60:.1f} min on 2 cores). Each input ran as a process of '
             f'`python -m ridecomfort.cli` limited to {MEMORY_LIMIT >> 30} GiB of address space and '
             f'{TIMEOUT_S:g} s, two at a time.', '',
             'Contract: one line `ridecomfort <verb> ...: error: ...` and exit status 2, or a result; never a '
             'traceback, a hang, a blown memory limit, a Python warning beside the line, or nonsense '
             'accepted. *Expected*: `error` = nonsense that must be refused, `result` = a valid input, '
             '`either` = a legitimate edge (a result or a refusal). A result is nonsense if it holds a '
             'null/NaN/infinite number (but for keys the case names as undefined) or fails its own check '
             '(a damaged bag must not be called complete); a null that only echoes an option left off '
             f'({", ".join(OPTION_ECHOES)}) is no number lost.', '',
             '## Totals', '', '| outcome | inputs |', '|---|---:|']
    lines += [f'| {k} | {totals[k]} |' for k in kinds]
    lines += [f'| **nonsense accepted** (of the above) | {len(nonsense)} |', f'| **all inputs** | {len(results)} |',
              '']
    if nonsense or any(totals[k] for k in kinds[2:]):
        lines += ['## Failures', '', '| input | expected | outcome | detail |', '|---|---|---|---|']
        for c, o in results:
            if o.nonsense or o.kind in kinds[2:]:
                lines.append(f'| {_md(_display(c.label, labels))} | {c.expect} | {o.kind} | '
                             f'{_md(_display(o.nonsense or o.detail, labels))} |')
        lines.append('')
    groups: dict[str, list] = {}
    for c, o in results:
        groups.setdefault(c.group, []).append((c, o))
    lines += ['## Every input', '']
    for group, items in groups.items():
        ok = sum(1 for _, o in items if not o.nonsense and o.kind in ('clean error', 'result'))
        lines += [f'### {group} ({len(items)} inputs, {ok} as contracted)', '',
                  '| input | expected | outcome | detail | s |', '|---|---|---|---|---:|']
        for c, o in items:
            detail = o.nonsense or o.detail
            if c.note:
                detail = f'{detail} ({c.note})'
            lines.append(f'| {_md(_display(c.label, labels))} | {c.expect} | {o.kind}'
                         f'{" **NONSENSE**" if o.nonsense else ""} | {_md(_display(detail, labels))} | '
                         f'{o.seconds:.1f} |')
        lines.append('')
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text('\n'.join(lines), encoding='utf-8')
    return totals, len(nonsense)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default=str(ROOT / 'docs' / 'robustness.md'))
    parser.add_argument('--jobs', type=int, default=2)
    parser.add_argument('--only', help='run the cases whose input contains this text')
    args = parser.parse_args(argv)
    sys.path[:0] = SRC_PATH.split(os.pathsep)
    from comfort_eval.events import STOP_KEYS
    assert set(STOP_KEYS) <= set(NOT_RECORDED), 'NOT_RECORDED must list comfort_eval.events.STOP_KEYS'
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    root = Path(tempfile.mkdtemp(prefix='ridecomfort-robustness-'))
    try:
        files = Files(root)
        cases = file_cases(files)
        good_csv = next(c.argv[1] for c in cases if c.label == 'evaluate a valid 10 s record')
        xyz_csv = next(c.argv[1] for c in cases if c.label == 'evaluate an x/y/z record')
        cases += option_cases(files, str(root / 'bag_ok'), good_csv, xyz_csv)
        if args.only:
            cases = [c for c in cases if args.only in c.label]
        work = root / 'cwd'
        work.mkdir()
        start = time.monotonic()
        results: list = [None] * len(cases)
        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            futures = {pool.submit(run_case, c, work): i for i, c in enumerate(cases)}
            for n, future in enumerate(concurrent.futures.as_completed(futures), 1):
                i = futures[future]
                results[i] = (cases[i], future.result())
                case, outcome = results[i]
                flag = ' NONSENSE' if outcome.nonsense else ''
                if outcome.kind not in ('clean error', 'result') or outcome.nonsense:
                    print(f'[{n}/{len(cases)}] {outcome.kind}{flag}: {_display(case.label, files.labels)}: '
                          f'{_display(outcome.nonsense or outcome.detail, files.labels)}', flush=True)
                elif n % 50 == 0:
                    print(f'[{n}/{len(cases)}] ...', flush=True)
        totals, nonsense = write_report(Path(args.out), results, files.labels, time.monotonic() - start)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f'{len(cases)} inputs: ' + ', '.join(f'{v} {k}' for k, v in totals.items()) + f'; {nonsense} nonsense '
          f'accepted; written to {args.out}')
    bad = nonsense + sum(totals[k] for k in ('traceback', 'hang', 'memory', 'warning'))
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
