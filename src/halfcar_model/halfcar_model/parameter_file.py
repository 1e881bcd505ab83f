"""ROS 2 parameter files read as rcl reads them, so the CLI sees what a node would get.

A node started with ``--ros-args --params-file A --params-file B`` gets its parameters from
rcl's parse of A then B into one table of node entries, resolved by rclpy for the node's fully
qualified name. The rules, reproduced here (rcl_yaml_param_parser ``parse.c``, rclpy
``node.cpp``):

* keys above ``ros__parameters`` form the entry's name: ``/**``, ``halfcar_model``,
  ``/**/halfcar_model``, ``car1: {halfcar_model: ...}`` (= ``car1/halfcar_model``); nested
  mappings below it flatten with ``.`` (``vehicle: {body_mass: 420.0}`` is ``vehicle.body_mass``);
* an entry of a later file with the same name as an earlier one is merged into it (a value
  overwrites the earlier one); other entries are appended in order of first appearance;
* a node takes, in that order, every entry whose name matches its name, ``/*`` standing for one
  namespace level and ``/**`` for any number, later entries overwriting earlier ones. So a
  ``halfcar_model:`` entry of the first file beats a ``/**:`` entry of a second file, because
  ``/**`` appeared first;
* scalars are typed as rcl types them: a plain ``true``/``yes``/``on`` ... is a bool, anything
  ``strtol`` reads whole is an integer (``0x10``, ``010`` octal), anything ``strtod`` reads
  whole is a double (``1.8e3``, ``.inf``), everything else (``7:00.0``, ``null``, quoted or
  ``!!str`` text, a number strtol/strtod report out of range such as ``1e999`` or ``1e-400``) a
  string; sequences must hold one scalar type; YAML aliases are refused.

Stricter than rcl, because a typo must not pass silently: a key given twice in one mapping is
an error, files larger than :data:`MAX_FILE_BYTES` are refused before they are parsed and
nesting deeper than :data:`MAX_DEPTH` is refused while it is parsed.
"""

from __future__ import annotations

import dataclasses
from decimal import Decimal
from fractions import Fraction
import math
import os
from pathlib import Path
import re
from typing import Any, Iterable

import yaml

PARAMS_KEY = 'ros__parameters'
#: Largest parameter file read, bytes (a vehicle file is a few kB).
MAX_FILE_BYTES = 4 << 20
#: Deepest nesting of mappings and sequences read (a vehicle file nests 4 deep): the YAML
#: composer recurses per level.
MAX_DEPTH = 64
#: The tag ``!!str``: rcl reads a scalar so tagged as a string.
STR_TAG = 'tag:yaml.org,2002:str'
_WHITESPACE = ' \t\n\v\f\r'
_NAME = re.compile(r'^(\*\*?|[A-Za-z_][A-Za-z0-9_]*)$')
_TRUE = {'Y', 'y', 'yes', 'Yes', 'YES', 'true', 'True', 'TRUE', 'on', 'On', 'ON'}
_FALSE = {'N', 'n', 'no', 'No', 'NO', 'false', 'False', 'FALSE', 'off', 'Off', 'OFF'}
_SPECIAL_FLOATS = {'.nan': float('nan'), '.NaN': float('nan'), '.NAN': float('nan'),
                   '.inf': float('inf'), '.Inf': float('inf'), '.INF': float('inf'),
                   '+.inf': float('inf'), '+.Inf': float('inf'), '+.INF': float('inf'),
                   '-.inf': float('-inf'), '-.Inf': float('-inf'), '-.INF': float('-inf')}
# strtol(value, &end, 0): optional sign, then 0x hex, 0 octal or decimal; the whole text
_C_INT = re.compile(r'^[ \t\n\v\f\r]*[+-]?(0[xX][0-9a-fA-F]+|0[0-7]*|[1-9][0-9]*)$')
# strtod: decimal with optional exponent, hex float, inf/infinity, nan(...)
_C_FLOAT = re.compile(r'^[ \t\n\v\f\r]*[+-]?('
                      r'([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?'
                      r'|0[xX]([0-9a-fA-F]+\.?[0-9a-fA-F]*|\.[0-9a-fA-F]+)([pP][+-]?[0-9]+)?'
                      r'|[iI][nN][fF]([iI][nN][iI][tT][yY])?|[nN][aA][nN](\([0-9A-Za-z_]*\))?)$')


class ParameterFileError(ValueError):
    """A parameter file that rcl would refuse (or that is ambiguous); one-line message."""


@dataclasses.dataclass(frozen=True)
class Value:
    """A parameter value with where it was written (``file:line``)."""

    value: Any
    where: str


def rcl_scalar(text: str, quoted: bool) -> Any:
    """Return a YAML scalar typed as rcl types it (bool, int, float or str).

    ``quoted``: quoted or tagged ``!!str`` (always a string).
    """
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _C_INT.match(text):
        number = _strtol(text)
        if number is not None:
            return number                          # else strtol's ERANGE: strtod's turn
    if text in _SPECIAL_FLOATS:
        return _SPECIAL_FLOATS[text]
    if _C_FLOAT.match(text):
        real = _strtod(text)
        if real is not None:
            return real
    return text                                    # strtod's ERANGE (1e999, 1e-400) too


def _strtol(text: str) -> int | None:
    """``strtol(text, &end, 0)`` of a text it reads whole (:data:`_C_INT`); None for ERANGE."""
    body = text.lstrip(_WHITESPACE)
    sign = -1 if body.startswith('-') else 1
    digits = body.lstrip('+-')
    if digits[:2] in ('0x', '0X'):
        base, digits = 16, digits[2:]
    else:
        base = 8 if len(digits) > 1 and digits[0] == '0' else 10
    digits = digits.lstrip('0') or '0'
    if len(digits) > 22:                           # beyond 2^63 in any base: no conversion needed
        return None
    number = sign * int(digits, base)
    return number if -2 ** 63 <= number < 2 ** 63 else None


def _strtod(text: str) -> float | None:
    """``strtod`` of a text it reads whole (:data:`_C_FLOAT`), or None where it sets ERANGE as glibc does.

    An overflow, or an underflow (a result below the smallest normal double that is not exactly the
    number written).
    """
    body = text.lstrip(_WHITESPACE).lower()
    negative = body.startswith('-')
    if 'nan' in body:
        return -math.nan if negative else math.nan
    if 'inf' in body:
        return -math.inf if negative else math.inf
    if 'x' in body:
        try:
            number = float.fromhex(body)
        except OverflowError:
            return None
        if number == 0:
            return number if not body.partition('p')[0].strip('+-0x.') else None
        if abs(number) < _MIN_NORMAL and _hex_value(body) != Fraction(number):
            return None
        return number
    number = float(body)
    if math.isinf(number):
        return None
    if number == 0:     # exact only if every digit written is 0 (Decimal refuses exponents past 1e18)
        return number if not body.partition('e')[0].strip('+-0.') else None
    if abs(number) < _MIN_NORMAL and Decimal(body) != Decimal(number):
        return None
    return number


_MIN_NORMAL = 2.2250738585072014e-308


def _hex_value(body: str) -> Fraction:
    """Return the exact value of a C hex float literal that strtod rounds to a subnormal.

    The exact value of a C hex float literal ``[-+]0xH.HpE`` that strtod rounds to a
    subnormal (so E is bounded by the digits).
    """
    mantissa, _, exponent = body.lstrip('+-')[2:].partition('p')
    whole, _, fraction = mantissa.partition('.')
    value = Fraction(int(whole + fraction or '0', 16)) * Fraction(2) ** (int(exponent or '0') - 4 * len(fraction))
    return -value if body.startswith('-') else value


class _Loader(yaml.SafeLoader):
    """A YAML loader that composes rcl parameter files, nothing more.

    Composes nodes only (scalars keep their text and style, and whether they are tagged
    ``!!str``), refuses aliases and nesting deeper than :data:`MAX_DEPTH`.
    """

    depth = 0

    def compose_node(self, parent, index):
        event = self.peek_event()
        line = event.start_mark.line + 1 if event.start_mark is not None else 0   # the parser sets it
        if isinstance(event, yaml.AliasEvent):
            raise ParameterFileError(f'{self.name}:{line}: YAML aliases are not '
                                     'supported in ROS 2 parameter files')
        if self.depth >= MAX_DEPTH:
            raise ParameterFileError(f'{self.name}:{line}: nested more than '
                                     f'{MAX_DEPTH} levels deep')
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def compose_scalar_node(self, anchor):
        tagged_str = self.peek_event().tag == STR_TAG
        node = super().compose_scalar_node(anchor)
        node.rcl_string = tagged_str    # type: ignore[attr-defined]  # a flag on PyYAML's node, read back with getattr
        return node


def _where(source: str, node) -> str:
    return f'{source}:{node.start_mark.line + 1}'


def _scalar(node, source: str) -> Any:
    if not isinstance(node, yaml.ScalarNode):
        raise ParameterFileError(f'{_where(source, node)}: expected a value')
    if node.style not in ('"', "'") and node.value == '':
        raise ParameterFileError(f'{_where(source, node)}: no value')
    return rcl_scalar(node.value, node.style in ('"', "'") or getattr(node, 'rcl_string', False))


def _value(node, source: str) -> Any:
    if isinstance(node, yaml.SequenceNode):
        items = [_scalar(item, source) for item in node.value]
        kinds = {type(v) for v in items}
        if len(kinds) > 1:
            raise ParameterFileError(f'{_where(source, node)}: a parameter list must hold one type, '
                                     f'got {", ".join(sorted(k.__name__ for k in kinds))}')
        return items if items else None            # [] leaves the parameter unset, as in rcl
    return _scalar(node, source)


def _pairs(node, source: str):
    """(key, value node) of a mapping node; duplicate or non-text keys are errors."""
    seen = set()
    for key_node, value_node in node.value:
        if not isinstance(key_node, yaml.ScalarNode) or key_node.value == '':
            raise ParameterFileError(f'{_where(source, key_node)}: a key must be a name')
        key = key_node.value
        if key in seen:
            raise ParameterFileError(f'{_where(source, key_node)}: {key} is given twice')
        seen.add(key)
        yield key, value_node


def _parameters(node, prefix: str, out: dict, source: str):
    for key, value_node in _pairs(node, source):
        name = f'{prefix}.{key}' if prefix else key
        if isinstance(value_node, yaml.MappingNode):
            _parameters(value_node, name, out, source)
        else:
            out[name] = Value(_value(value_node, source), _where(source, value_node))


def _entries(node, path: list[str], out: list, source: str):
    if not isinstance(node, yaml.MappingNode):
        raise ParameterFileError(f'{_where(source, node)}: expected "<node name>: ros__parameters: ..."')
    for key, value_node in _pairs(node, source):
        if key.startswith(PARAMS_KEY):
            if not path:
                raise ParameterFileError(f'{_where(source, value_node)}: {PARAMS_KEY} without a node name')
            if not isinstance(value_node, yaml.MappingNode):
                raise ParameterFileError(f'{_where(source, value_node)}: {PARAMS_KEY} must be a mapping')
            params: dict = {}
            _parameters(value_node, '', params, source)
            out.append(('/'.join(path), params))
        else:
            for part in key.strip('/').split('/') if key != '/' else ['']:
                if not _NAME.match(part):
                    raise ParameterFileError(f'{_where(source, value_node)}: {key!r} is not a node name '
                                             'or namespace')
            _entries(value_node, path + [key.strip('/')] if path else [key.rstrip('/') or '/'], out, source)


def read_entries(path) -> list[tuple[str, dict[str, Value]]]:
    """Return the node entries of one parameter file, in file order: (name as written, parameters)."""
    source = os.fspath(path)
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ParameterFileError(f'{source}: {size} bytes is too large for a parameter file '
                                     f'(at most {MAX_FILE_BYTES >> 20} MiB)')
        text = p.read_text(encoding='utf-8')
    except UnicodeDecodeError as exc:
        raise ParameterFileError(f'{source}: not a text file ({exc.reason} at byte {exc.start})') from None
    except OSError as exc:
        raise ParameterFileError(f'{source}: cannot read the parameter file: {exc.strerror or exc}') from None
    loader = _Loader(text)
    loader.name = source
    try:
        document = loader.get_single_node()
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f':{mark.line + 1}' if mark is not None else ''
        raise ParameterFileError(f'{source}{where}: {getattr(exc, "problem", None) or "invalid YAML"}') from None
    finally:
        loader.dispose()
    if document is None:
        raise ParameterFileError(f'{source}: empty parameter file')
    out: list = []
    _entries(document, [], out, source)
    return out


class ParameterFiles:
    """Several parameter files merged as rcl merges ``--params-file`` arguments."""

    def __init__(self, paths: Iterable = ()):
        self.paths = [os.fspath(p) for p in paths]
        self._entries: dict[str, dict[str, Value]] = {}
        for path in self.paths:
            for name, params in read_entries(path):
                self._entries.setdefault(name, {}).update(params)

    @property
    def entry_names(self) -> list[str]:
        """Return the entry names of the files, in order."""
        return list(self._entries)

    def for_node(self, node: str) -> dict[str, Value]:
        """Return the parameters the files give a node.

        The parameters of the node ``node`` (a fully qualified name such as ``/car1/halfcar_model``
        or a bare name, taken as in the root namespace).
        """
        fqn = node if node.startswith('/') else '/' + node
        out: dict[str, Value] = {}
        for name, params in self._entries.items():
            if names_node(name if name.startswith('/') else '/' + name, fqn):
                out.update(params)
        return out


_SEGMENT = re.compile(r'[A-Za-z0-9_]+')


def names_node(entry: str, fqn: str) -> bool:
    """Tell whether a parameter file entry names a node, as rclpy matches them.

    Whether the entry name ``entry`` (``/``-separated; ``*`` one namespace level, ``**`` any
    number) names the node ``fqn``: rclpy's wildcard match, level by level, so the time is
    len(entry) x len(fqn) whatever the wildcards (a regular expression backtracks without end
    on ``/**/**/...``).
    """
    name = fqn.split('/')[1:]
    wild = [bool(_SEGMENT.fullmatch(part)) for part in name]
    states = {0}                      # levels of fqn matched by the entry's parts so far
    for part in entry.split('/')[1:]:
        if part == '**':
            reach, after = False, set()
            for k in range(len(name) + 1):
                reach = reach or k in states
                if reach:
                    after.add(k)
                if k < len(name) and not wild[k]:
                    reach = False
            states = after
        elif part == '*':
            states = {k + 1 for k in states if k < len(name) and wild[k]}
        else:
            states = {k + 1 for k in states if k < len(name) and name[k] == part}
        if not states:
            return False
    return len(name) in states
