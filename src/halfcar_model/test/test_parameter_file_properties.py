"""Property tests of the parameter-file reader and the vehicle loader: every input gives either
what rcl would give or one :class:`ParameterFileError` / :class:`VehicleFileError` line.

The reference for the typing of scalars is an independent transcription of rcl's
``get_value`` (rcl_yaml_param_parser ``parse.c``, Jazzy): ``!!str`` or quoted is a string, the
bool words, then ``strtol(value, &end, 0)`` read whole with errno 0 is an integer, then the
``.nan``/``.inf`` words or ``strtod`` read whole with errno 0 a double, else a string. strtol
and strtod are the C library's own, called through ctypes, so ERANGE (overflow, glibc's
underflow) is exactly the C library's.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import math
import os
import re
import resource
import subprocess
import sys
import textwrap

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from halfcar_model import parameter_file
from halfcar_model.errors import VehicleFileError
from halfcar_model.parameter_file import ParameterFileError, names_node, rcl_scalar, read_entries
from halfcar_model.vehicle import PARAMETERS, SPECS, check_value, load_vehicle

_LIBC = ctypes.CDLL(ctypes.util.find_library('c'), use_errno=True)
_LIBC.strtol.restype = ctypes.c_long
_LIBC.strtol.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p), ctypes.c_int]
_LIBC.strtod.restype = ctypes.c_double
_LIBC.strtod.argtypes = [ctypes.c_char_p, ctypes.POINTER(ctypes.c_char_p)]

TRUE_WORDS = ('Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON')
FALSE_WORDS = ('N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF')
SPECIAL = ('.nan', '.NaN', '.NAN', '.inf', '.Inf', '.INF', '+.inf', '+.Inf', '+.INF', '-.inf', '-.Inf', '-.INF')

FAST = settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _whole(fn, text: bytes, *args):
    """(value, read whole with errno 0) of strtol/strtod, as get_value checks them."""
    end = ctypes.c_char_p()
    buf = ctypes.create_string_buffer(text)
    ctypes.set_errno(0)
    value = fn(buf, ctypes.byref(end), *args)
    errno = ctypes.get_errno()
    consumed = ctypes.cast(end, ctypes.c_void_p).value - ctypes.addressof(buf)
    return value, errno == 0 and consumed > 0 and len(text) > 0 and consumed == len(text)


def rcl_get_value(text: str, quoted: bool = False, str_tag: bool = False):
    """rcl's get_value (Jazzy), transcribed: the reference of the tests."""
    if str_tag or quoted:
        return text
    if text in TRUE_WORDS:
        return True
    if text in FALSE_WORDS:
        return False
    raw = text.encode()
    if b'\0' in raw:             # C sees the text up to the NUL; YAML cannot hold one unescaped
        return text
    value, ok = _whole(_LIBC.strtol, raw, 0)
    if ok:
        return int(value)
    if text in SPECIAL:
        word = text.lstrip('+-.')
        value, ok = _whole(_LIBC.strtod, word.encode())
        value = -value if text.startswith('-') else value
    else:
        value, ok = _whole(_LIBC.strtod, raw)
    if ok:
        return float(value)
    return text


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


# -- the spellings of numbers: every form strtol/strtod read or refuse -------------------------

digits = st.text('0123456789', min_size=1, max_size=25)
hexdigits = st.text('0123456789abcdefABCDEF', min_size=1, max_size=20)
sign = st.sampled_from(['', '+', '-'])
exponent = st.one_of(st.just(''), st.builds(lambda e, s, d: e + s + d, st.sampled_from('eE'), sign,
                                            st.one_of(digits, st.integers(0, 400).map(str),
                                                      st.integers(290, 330).map(str))))
decimal_text = st.builds(lambda s, a, dot, b, e: s + a + dot + b + e, sign, digits,
                         st.sampled_from(['', '.']), st.one_of(st.just(''), digits), exponent)
hex_text = st.builds(lambda s, x, a, dot, b, p: s + '0' + x + a + dot + b + p, sign, st.sampled_from('xX'),
                     st.one_of(st.just(''), hexdigits), st.sampled_from(['', '.']),
                     st.one_of(st.just(''), hexdigits),
                     st.one_of(st.just(''), st.builds(lambda p, s, d: p + s + d, st.sampled_from('pP'), sign,
                                                      st.integers(0, 1200).map(str))))
words = st.sampled_from(TRUE_WORDS + FALSE_WORDS + SPECIAL + (
    'inf', 'Infinity', '-INFINITY', 'nan', 'NaN', '-nan', 'nan(123)', 'nan()', '+.nan', '-.nan', 'null', '~',
    '7:00.0', '1:30', '0b101', '0o17', '1_000', '1e', '1e+', '.', '-', '+', '0x', '0x.', '0xp1', '08', '09.5',
    '1.8e3', '1.7976931348623159e308', '2.2250738585072011e-308', '4.9e-324', '1e-400', '0x1p-1074',
    '0x1.8p-1074', '0x1p1024', '9223372036854775807', '9223372036854775808', '-9223372036854775808',
    '-9223372036854775809', '0x7fffffffffffffff', '0x8000000000000000', '0777', '0778', 'yes please', 'Nan',
    '1' * 5000, '0x' + 'f' * 300, '0.' + '0' * 400 + '1', '1e99999999999'))
junk = st.text(st.characters(codec='utf-8', exclude_characters='\0'), max_size=12)
scalar_text = st.one_of(decimal_text, hex_text, words, junk,
                        st.floats(allow_nan=True, allow_infinity=True).map(repr),
                        st.integers(-2 ** 70, 2 ** 70).map(str))


@FAST
@given(scalar_text)
def test_scalar_typed_as_rcl_types_it(text):
    assert same(rcl_scalar(text, False), rcl_get_value(text)), text


@FAST
@given(scalar_text)
def test_quoted_scalar_is_its_text(text):
    assert rcl_scalar(text, True) == text


def test_spellings_of_the_brief():
    assert rcl_scalar('1.8e3', False) == 1800.0
    assert rcl_scalar('7:00.0', False) == '7:00.0'          # YAML 1.1 sexagesimal is no number to rcl
    assert rcl_scalar('0x10', False) == 16 and rcl_scalar('010', False) == 8
    assert rcl_scalar('1e999', False) == '1e999' and rcl_scalar('1e-400', False) == '1e-400'


# -- whole files ------------------------------------------------------------------------------

def _file(tmp_path, text: str, name='v.yaml'):
    path = tmp_path / name
    path.write_text(text, encoding='utf-8')
    return path


def vehicle_text(body: str) -> str:
    return '/**:\n  ros__parameters:\n    vehicle:\n' + textwrap.indent(body, '      ')


def _yaml_quote(text: str, style: str) -> str:
    if style == '"':
        return '"' + text.replace('\\', '\\\\').replace('"', '\\"') + '"'
    return "'" + text.replace("'", "''") + "'"


plain_ok = st.one_of(decimal_text, hex_text, words).filter(
    lambda t: t and t.strip() == t and not t.startswith(('-', '.', '!', '&', '*', '[', '{', '#', '%', '@', '`'))
    or t in SPECIAL or t.startswith('-') and len(t) > 1 and t[1] not in ' ')


@SLOW
@given(st.sampled_from([p.name for p in PARAMETERS]), plain_ok, st.sampled_from(['plain', '"', "'", '!!str']))
def test_vehicle_value_is_what_rcl_reads_or_one_line(tmp_path_factory, name, text, style):
    tmp_path = tmp_path_factory.mktemp('v')
    spelled = {'plain': text, '!!str': f'!!str {text}'}.get(style) or _yaml_quote(text, style)
    path = _file(tmp_path, vehicle_text(f'{name}: {spelled}\n'))
    try:
        read = read_entries(path)
    except ParameterFileError as exc:      # text that is no YAML plain scalar (e.g. '1:', ' #')
        assert '\n' not in str(exc)
        return
    node_value = read[0][1][f'vehicle.{name}'].value
    expected = rcl_get_value(node_value if isinstance(node_value, str) else text,
                             quoted=style in ('"', "'"), str_tag=style == '!!str')
    if style == 'plain':
        assert same(node_value, expected), (text, node_value, expected)
    try:
        vehicle = load_vehicle(path)
    except VehicleFileError as exc:
        message = str(exc)
        assert '\n' not in message and str(path) in message and len(message) < 600
        ok = isinstance(expected, float) and check_value(name, expected) is None
        assert not ok or 'damp' in message or 'seat_position' in message or 'wheelbase' in message, message
        return
    value = getattr(vehicle, name)
    assert isinstance(expected, float) and math.isfinite(expected) and value == expected
    assert check_value(name, value) is None


yaml_chars = st.sampled_from(list('abk_01.5e-+x:,[]{}&*!|>\'"#%@ \n\t?~') + ['  ', '\n  ', ': ', '- ', '/**',
                                                                              'ros__parameters', 'vehicle',
                                                                              'body_mass', '&a ', '*a', '<<'])
yaml_soup = st.lists(yaml_chars, max_size=60).map(''.join)


@FAST
@given(yaml_soup)
def test_any_text_is_entries_or_one_line(tmp_path_factory, text):
    path = _file(tmp_path_factory.mktemp('y'), text)
    try:
        entries = read_entries(path)
    except ParameterFileError as exc:
        assert str(exc).startswith(str(path)) and '\n' not in str(exc)
        return
    assert isinstance(entries, list)


@FAST
@given(yaml_soup)
def test_any_vehicle_block_is_a_vehicle_or_one_line(tmp_path_factory, text):
    path = _file(tmp_path_factory.mktemp('y'), vehicle_text(text + '\n'))
    try:
        load_vehicle(path)
    except (ParameterFileError, VehicleFileError) as exc:
        assert '\n' not in str(exc) and str(path) in str(exc)


node_parts = st.lists(st.sampled_from(['**', '*', 'car1', 'halfcar_model', 'x_2']), min_size=1, max_size=4)
fqn_parts = st.lists(st.sampled_from(['car1', 'halfcar_model', 'x_2', 'a-b', '']), min_size=1, max_size=4)


@FAST
@given(node_parts, fqn_parts)
def test_node_matching_is_rclpys_wildcard_match(entry, node):
    """``/*`` one level, ``/**`` any number: against the regular expression rclpy builds (on
    names short enough for its backtracking)."""
    key, fqn = '/' + '/'.join(entry), '/' + '/'.join(node)
    expected = re.fullmatch(key.replace('/*', '(/[A-Za-z0-9_]+)'), fqn) is not None
    assert names_node(key, fqn) == expected


def test_many_wildcards_do_not_hang(tmp_path):
    """``/**/**/...`` against a deep node name: a backtracking match would run for hours."""
    path = _file(tmp_path, '/' + '/**' * 30 + '/halfcar_model:\n  ros__parameters:\n    vehicle:\n'
                 '      body_mass: 400.0\n')
    proc = _cli(['params', '--vehicle', str(path), '--node', '/a' * 40 + '/x'], timeout=120)
    assert proc.returncode == 2 and 'no vehicle.* parameters' in proc.stderr, proc.stderr


def test_aliases_anchors_duplicates_and_depth_are_refused(tmp_path):
    cases = {
        'alias': vehicle_text('body_mass: &m 420.0\nseat_mass: *m\n'),
        'merge': vehicle_text('<<: *m\n'),
        'duplicate': vehicle_text('body_mass: 420.0\nbody_mass: 421.0\n'),
        'duplicate node': '/**:\n  ros__parameters: {a: 1.0}\n/**:\n  ros__parameters: {b: 1.0}\n',
        'deep': 'a: ' + '[' * 10_000 + ']' * 10_000 + '\n',
        'deep map': vehicle_text('x: ' + '{a: ' * 5000 + '1.0' + '}' * 5000 + '\n'),
        'two documents': vehicle_text('body_mass: 420.0\n') + '---\na: 1\n',
        'empty': '',
        'not a mapping': '- 1\n- 2\n',
    }
    for what, text in cases.items():
        path = _file(tmp_path, text, what.replace(' ', '_') + '.yaml')
        with pytest.raises(ParameterFileError) as info:
            read_entries(path)
        assert '\n' not in str(info.value), what


def test_anchor_without_alias_reads(tmp_path):
    path = _file(tmp_path, vehicle_text('body_mass: &m 421.0\n'))
    assert load_vehicle(path).body_mass == 421.0


def test_huge_and_binary_files_are_refused_before_reading(tmp_path):
    huge = tmp_path / 'huge.yaml'
    with open(huge, 'wb') as f:
        f.truncate(parameter_file.MAX_FILE_BYTES + 1)      # sparse: nothing is written
    with pytest.raises(ParameterFileError, match='too large'):
        read_entries(huge)
    binary = tmp_path / 'bin.yaml'
    binary.write_bytes(b'\x00\xff\xfe\x80' * 10)
    with pytest.raises(ParameterFileError, match='not a text file'):
        read_entries(binary)
    with pytest.raises(ParameterFileError, match='cannot read'):
        read_entries(tmp_path / 'missing.yaml')
    with pytest.raises(ParameterFileError, match='cannot read'):
        read_entries(tmp_path)


def test_absurd_vehicles_are_refused(tmp_path):
    for body in ('body_mass: 1.0e-9\n', 'body_mass: 420\n', 'body_mass: .nan\n', 'body_mass: -.inf\n',
                 'seat_position: 5.0\n', 'body_mass: 7:00.0\n', 'body_mass: 1e400\n',
                 ''.join(f'{p.name}: 0.0\n' for p in PARAMETERS if p.name.endswith('damping'))):
        with pytest.raises(VehicleFileError) as info:
            load_vehicle(_file(tmp_path, vehicle_text(body)))
        assert '\n' not in str(info.value)
    assert load_vehicle(_file(tmp_path, vehicle_text('body_mass: 1.8e3\n'))).body_mass == 1800.0
    assert SPECS['body_mass'].minimum > 1e-9


def _limited(limit_bytes: int):
    def apply():
        resource.setrlimit(resource.RLIMIT_AS, (limit_bytes, limit_bytes))
    return apply


def _cli(argv, timeout=120, limit_bytes=1 << 30):
    """``ridecomfort argv`` in a process limited to ``limit_bytes`` of address space."""
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)}
    env.pop('RIDECOMFORT_DEBUG', None)
    code = 'import sys\nfrom ridecomfort.cli import main\nsys.exit(main(sys.argv[1:]))'
    return subprocess.run([sys.executable, '-c', code, *argv], capture_output=True, text=True, timeout=timeout,
                          env=env, preexec_fn=_limited(limit_bytes))


def test_billion_laughs_is_refused_in_bounded_memory(tmp_path):
    """The 381-byte alias bomb: refused at the first alias, in a process limited to 1 GB."""
    lines = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for prev, name in zip('abcdefgh', 'bcdefghi'):
        lines.append(f'{name}: &{name} [' + ','.join([f'*{prev}'] * 9) + ']')
    bomb = _file(tmp_path, '\n'.join(lines) + '\n', 'bomb.yaml')
    for verb in ('params', 'modes'):
        proc = _cli([verb, '--vehicle', str(bomb)])
        assert proc.returncode == 2 and 'Traceback' not in proc.stderr, proc.stderr
        assert proc.stderr.strip().count('\n') == 0 and 'aliases' in proc.stderr
