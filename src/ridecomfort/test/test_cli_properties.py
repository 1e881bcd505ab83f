"""Property tests of the ``ridecomfort`` command line, in process (``ridecomfort.cli.main``).

Every numeric option of every verb is found by walking ``build_parser()`` (its subparsers and
their actions), so an option added later is covered too, and given 0, a negative number, NaN,
infinities, 1e300, a huge integer and text: nonsense must be one ``error:`` line and exit
status 2 (argparse's SystemExit(2)), never a traceback or an accepted value. Values the
parser accepts are run in full by ``tools/robustness.py``; here the cheap verbs run in full on
random numbers, and their results must be finite.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import io
import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from ridecomfort import cli
from ridecomfort.cli import build_parser, main

SETTINGS = settings(max_examples=25, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])

#: What each verb needs besides the option under test, so that only that option can fail.
BASE = {
    ('bag', 'analyze'): ['BAG'], ('bag', 'info'): ['BAG'], ('evaluate',): ['FILE'],
    ('frf',): ['--speed-kmh', '30', '--freqs', '1'], ('graph',): [], ('modes',): [], ('optimize',): [],
    ('params',): [], ('report',): ['--out', 'OUT'], ('response',): ['--speed-kmh', '30'],
    ('road', 'generate'): ['--out', 'OUT'], ('road', 'fit'): [],
    ('simulate',): ['--road', 'iso:C', '--speed-kmh', '30'],
    ('view',): [], ('bag', 'analyze-many'): ['BAG', '--out', 'OUT'], ('study',): ['SPEC', '--out', 'OUT'],
    ('fleet', 'health'): ['BAG', '--out', 'OUT'],
    ('validate',): ['--bag', 'BAG', '--road', 'iso:C'], ('identify',): ['--bag', 'BAG', '--road', 'iso:C'],
}
NONSENSE = ['nan', 'inf', '-inf', '1e300', '-1e300', '1e400', '9' * 400, '9' * 5000, 'abc', '',
            '0x10', '1e', '--']
NONSENSE_LISTS = ['nan,1', '1,inf', '1e300,1e301', ',', '1,,', 'a,b']


def _verbs(parser, path=()):
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _verbs(sub, path + (name,))
    if path and not any(isinstance(a, argparse._SubParsersAction) for a in parser._actions):
        yield path, parser


def _parse_number(action, text):
    try:
        return action.type(text)
    except (argparse.ArgumentTypeError, ValueError, TypeError):
        return None


def numeric_options():
    """(verb path, option, takes a list) of every option whose type reads numbers."""
    found = []
    for path, parser in _verbs(build_parser()):
        for action in parser._actions:
            if not action.option_strings or action.type is None:
                continue
            samples = [_parse_number(action, t) for t in ('2', '0.5,1', '0.2,0.4', '1,2,3', '0.01', '100', '1000')]
            numbers = [s for s in samples if s is not None and not isinstance(s, str)
                       and (isinstance(s, (int, float)) or all(isinstance(v, (int, float)) for v in
                                                               (s.values() if isinstance(s, dict) else s)))]
            if numbers:
                found.append((path, action.option_strings[0], samples[0] is None))
    return found


OPTIONS = numeric_options()


@functools.cache
def parser_once(only: str | None = None) -> argparse.ArgumentParser:
    """``build_parser(only)``, built once: a parser is not changed by parsing, and building one
    per value tried was most of these tests' CPU time."""
    return build_parser(only)


def run(argv):
    """(exit status, stdout, stderr) of ``ridecomfort argv`` in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(argv)
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()


def assert_one_line_error(status, err, option=None):
    assert status == 2, err
    lines = err.strip().splitlines()
    assert lines and 'error:' in lines[-1] and 'Traceback' not in err, err
    assert sum('error:' in line for line in lines) == 1 and all('Warning' not in line for line in lines), err
    assert len(lines[-1]) < 400, lines[-1]
    if option:
        assert option in lines[-1], (option, lines[-1])


def test_every_verb_has_its_numeric_options_found():
    verbs = {path for path, _, _ in OPTIONS}
    assert {('simulate',), ('road', 'generate'), ('optimize',), ('frf',), ('response',), ('graph',),
            ('report',), ('view',), ('evaluate',), ('bag', 'analyze'), ('road', 'fit')} <= verbs
    assert len(OPTIONS) > 40


@pytest.mark.parametrize('path,option,is_list', OPTIONS, ids=[f'{" ".join(p)} {o}' for p, o, _ in OPTIONS])
def test_numeric_option_refuses_nonsense(path, option, is_list, monkeypatch):
    monkeypatch.setattr(cli, 'build_parser', parser_once)       # what main builds, once per verb
    for value in NONSENSE + (NONSENSE_LISTS if is_list else []):
        status, _, err = run([*path, *BASE[path], f'{option}={value}'])
        assert_one_line_error(status, err, option)


@pytest.mark.parametrize('path,option,is_list', OPTIONS, ids=[f'{" ".join(p)} {o}' for p, o, _ in OPTIONS])
def test_numeric_option_at_zero_and_below_parses_or_refuses(path, option, is_list):
    """0 and negatives: a one-line refusal, or a value the parser accepts (run in full by
    tools/robustness.py)."""
    parser = parser_once()
    for value in (['0', '-1', '-0.0', '1e-300'] if not is_list else ['0,0', '-1,1', '1,0', '0,1e-300']):
        err = io.StringIO()
        with contextlib.redirect_stderr(err):
            try:
                args = parser.parse_args([*path, *BASE[path], f'{option}={value}'])
            except SystemExit as exc:
                assert_one_line_error(exc.code, err.getvalue(), option)
                continue
        number = getattr(args, next(a.dest for a in parser_of(parser, path)._actions if option in a.option_strings))
        values = number if isinstance(number, (list, tuple)) else list(number.values()) if isinstance(number, dict) \
            else [number]
        assert all(math.isfinite(v) for v in values)


def parser_of(parser, path):
    for p, sub in _verbs(parser):
        if p == path:
            return sub
    raise KeyError(path)


def _finite(value):
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return value is not None or True if not isinstance(value, float) else math.isfinite(value)


def _no_nulls(value, where=''):
    if isinstance(value, dict):
        for k, v in value.items():
            _no_nulls(v, f'{where}.{k}')
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _no_nulls(v, f'{where}[{i}]')
    else:
        assert value is not None and not (isinstance(value, float) and not math.isfinite(value)), where


number_text = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.floats(1e-3, 500).map(lambda v: f'{v:.6g}'), st.integers(-5, 10 ** 6).map(str))


@SETTINGS
@given(number_text, st.lists(number_text, min_size=1, max_size=5).map(','.join))
def test_frf_is_finite_or_one_line(speed, freqs):
    status, out, err = run(['frf', '--speed-kmh', speed, '--freqs', freqs, '--json'])
    if status == 0:
        result = json.loads(out)
        _no_nulls(result)
        assert all(0 < f <= 1e5 for f in result['freq_hz'])
    else:
        assert_one_line_error(status, err)


@SETTINGS
@given(number_text, st.sampled_from(['halfcar', 'quarter-front', 'quarter-rear']), number_text, number_text,
       st.sampled_from(['8', '64', '512']))
def test_response_is_finite_or_one_line(speed, model, gd, w, lines):
    argv = ['response', '--speed-kmh', speed, '--model', model, '--gd', gd, '--w', w, '--lines', lines, '--json']
    status, out, err = run(argv)
    if status == 0:
        _no_nulls(json.loads(out))
    else:
        assert_one_line_error(status, err)


def test_vehicle_files_through_every_vehicle_verb(tmp_path):
    bad = {'alias': '/**:\n  ros__parameters:\n    vehicle:\n      body_mass: &m 420.0\n      seat_mass: *m\n',
           'tiny': '/**:\n  ros__parameters:\n    vehicle:\n      body_mass: 1.0e-9\n',
           'sexagesimal': '/**:\n  ros__parameters:\n    vehicle:\n      body_mass: 7:00.0\n',
           'duplicate': '/**:\n  ros__parameters:\n    vehicle:\n      body_mass: 1.0\n      body_mass: 2.0\n'}
    for name, text in bad.items():
        path = tmp_path / f'{name}.yaml'
        path.write_text(text)
        for verb in (['params'], ['modes'], ['frf', '--speed-kmh', '30', '--freqs', '1']):
            status, _, err = run([*verb, '--vehicle', str(path)])
            assert_one_line_error(status, err)
    good = tmp_path / 'good.yaml'
    good.write_text('/**:\n  ros__parameters:\n    vehicle:\n      body_mass: 1.8e3\n')
    status, out, _ = run(['params', '--vehicle', str(good), '--json'])
    assert status == 0 and json.loads(out)['body_mass'] == 1800.0


def test_evaluate_refuses_what_it_would_ignore_or_cannot_read(tmp_path):
    one = tmp_path / 'one.csv'
    one.write_text('time_s,accel_m_s2\n' + ''.join(f'{k / 1000!r},{math.sin(k / 10)!r}\n' for k in range(2000)))
    status, _, err = run(['evaluate', str(one), '--axis-factors', '1,1,1'])
    assert_one_line_error(status, err, '--axis-factors')
    for name, text in {'header.csv': 'time_s,accel_m_s2\n', 'columns.csv': 'time_s,accel_m_s2\n0.0\n0.001\n',
                       'long.csv': 'x' * 100_000 + '\n'}.items():
        path = tmp_path / name
        path.write_text(text)
        status, _, err = run(['evaluate', str(path)])
        assert_one_line_error(status, err)
    binary = tmp_path / 'binary.csv'
    binary.write_bytes(b'\xff\xfe\x00\x01' * 32)
    status, _, err = run(['evaluate', str(binary)])
    assert_one_line_error(status, err)
    assert 'not a text file' in err
