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
  whole is a double (``1.8e3``, ``.inf``), everything else (``7:00.0``, ``null``, quoted text) a
  string; sequences must hold one scalar type; YAML aliases are refused.

Stricter than rcl, because a typo must not pass silently: a key given twice in one mapping is
an error, and files larger than :data:`MAX_FILE_BYTES` are refused before they are parsed.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
import re
from typing import Any, Iterable

import yaml

PARAMS_KEY = 'ros__parameters'
#: Largest parameter file read, bytes (a vehicle file is a few kB).
MAX_FILE_BYTES = 4 << 20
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
    """A YAML scalar typed as rcl types it (bool, int, float or str)."""
    if quoted:
        return text
    if text in _TRUE:
        return True
    if text in _FALSE:
        return False
    if _C_INT.match(text):
        body = text.strip()
        sign = -1 if body.startswith('-') else 1
        digits = body.lstrip('+-')
        if digits[:2] in ('0x', '0X'):
            number = int(digits[2:], 16)
        elif len(digits) > 1 and digits[0] == '0':
            number = int(digits, 8)
        else:
            number = int(digits)
        number *= sign
        if -2 ** 63 <= number < 2 ** 63:
            return number                          # else strtol overflows: a double below
    if text in _SPECIAL_FLOATS:
        return _SPECIAL_FLOATS[text]
    if _C_FLOAT.match(text):
        body = text.strip().lower()
        if 'x' in body:
            return float.fromhex(body)
        if 'nan' in body:
            return float('nan')
        number = float(body)
        if number not in (float('inf'), float('-inf')) or 'inf' in body:
            return number                          # strtod's ERANGE (1e999) is a string
    return text


class _Loader(yaml.SafeLoader):
    """Composes nodes only (scalars keep their text and style) and refuses aliases."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise ParameterFileError(f'{self.name}:{event.start_mark.line + 1}: YAML aliases are not '
                                     'supported in ROS 2 parameter files')
        return super().compose_node(parent, index)


def _where(source: str, node) -> str:
    return f'{source}:{node.start_mark.line + 1}'


def _scalar(node, source: str) -> Any:
    if not isinstance(node, yaml.ScalarNode):
        raise ParameterFileError(f'{_where(source, node)}: expected a value')
    if node.style not in ('"', "'") and node.value == '':
        raise ParameterFileError(f'{_where(source, node)}: no value')
    return rcl_scalar(node.value, node.style in ('"', "'"))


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
    """The node entries of one parameter file, in file order: (name as written, parameters)."""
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
        return list(self._entries)

    def for_node(self, node: str) -> dict[str, Value]:
        """The parameters of the node ``node`` (a fully qualified name such as ``/car1/halfcar_model``
        or a bare name, taken as in the root namespace)."""
        fqn = node if node.startswith('/') else '/' + node
        out: dict[str, Value] = {}
        for name, params in self._entries.items():
            key = name if name.startswith('/') else '/' + name
            if re.fullmatch(key.replace('/*', '(/[A-Za-z0-9_]+)'), fqn):
                out.update(params)
        return out
