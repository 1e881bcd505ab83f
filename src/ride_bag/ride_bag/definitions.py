"""Message definitions and type hashes as rosbag2 stores them in MCAP schemas.

rosbag2 (``LocalMessageDefinitionSource``, jazzy) stores for every type the "complete"
definition: the root ``.msg`` text verbatim, then every type it depends on, depth first in
sorted order, each once, after a blank line, a line of 80 ``=`` and ``MSG: pkg/Type``. If a
``.msg`` file of the chain is missing it falls back to the ``.idl`` files (encoding
``ros2idl``; every file, root included, after 80 ``=`` and ``IDL: pkg/msg/Type``). If no
definition is found both the encoding and the text are empty.

Interface files are looked up as ``<prefix>/share/<pkg>/<msg|srv|action>/<Type>.<ext>`` for
every prefix of ``AMENT_PREFIX_PATH`` and then ``sys.prefix`` (a pip-installed Jazzy has the
files there but no AMENT_PREFIX_PATH). The RIHS01 type hash comes from rosidl's
``<Type>.json`` next to the ``.msg``.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
import re
import sys

SEPARATOR = '=' * 80 + '\n'

# rosbag2's MSG_FIELD_TYPE_REGEX and IDL_FIELD_TYPE_REGEX (ECMAScript regex without multiline
# flag: ``^`` only matches at the start of the text, as in Python without re.MULTILINE).
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                         'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string'})
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_2 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})$')
_TYPE_3 = re.compile(rf'^({_ROS_NAME})/({_ROS_NAME})/({_ROS_NAME})$')
_MAX_DEPTH = 50


class DefinitionNotFound(LookupError):
    """A ``.msg``/``.idl`` file of the definition chain is not installed."""


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """``'sensor_msgs/msg/Imu'`` or ``'sensor_msgs/Imu'`` -> ``('sensor_msgs', 'msg', 'Imu')``."""
    m = _TYPE_3.match(type_name)
    if m:
        return m.group(1), m.group(2), m.group(3)
    m = _TYPE_2.match(type_name)
    if m:
        return m.group(1), 'msg', m.group(2)
    raise ValueError(f'not a ROS interface type name: {type_name!r}')


def normalize_type_name(type_name: str) -> str:
    """Return the ``pkg/msg/Type`` form rosbag2 uses for topic types."""
    pkg, ns, name = split_type_name(type_name)
    return f'{pkg}/{ns}/{name}'


def share_directories() -> list[Path]:
    """``<prefix>/share`` for each AMENT_PREFIX_PATH entry, then ``sys.prefix/share``."""
    dirs = []
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / 'share')
    dirs.append(Path(sys.prefix) / 'share')
    seen, out = set(), []
    for d in dirs:
        if d not in seen:
            seen.add(d)
            out.append(d)
    return out


def find_interface_file(pkg: str, ns: str, name: str, ext: str,
                        share_dirs: tuple[Path, ...] | None = None) -> Path | None:
    """Return the path of interface file ``<pkg>/<ns>/<name>.<ext>`` in the share directories, or None."""
    for share in share_dirs if share_dirs is not None else share_directories():
        path = share / pkg / ns / f'{name}.{ext}'
        if path.is_file():
            return path
    return None


def _msg_dependencies(text: str, package: str) -> list[str]:
    deps = set()
    for m in _MSG_FIELD_TYPE.finditer(text):
        token = m.group(1)
        if token in _PRIMITIVES:
            continue
        deps.add(token if '/' in token else f'{package}/{token}')
    return sorted(deps)


def _idl_dependencies(text: str) -> list[str]:
    return sorted({m.group(1) for m in _IDL_INCLUDE.finditer(text)})


def _full_text(root: str, fmt: str, share_dirs) -> str:
    ext = 'msg' if fmt == 'MSG' else 'idl'
    seen: set[str] = set()

    def load(type_name: str) -> tuple[str, str]:
        pkg, ns, name = split_type_name(type_name)
        path = find_interface_file(pkg, ns, name, ext, share_dirs)
        if path is None:
            raise DefinitionNotFound(type_name)
        # newline='' keeps the file's bytes verbatim (no newline translation)
        with open(path, encoding='utf-8', newline='') as f:
            return f.read(), pkg

    def append(type_name: str, depth: int) -> str:
        if depth <= 0:
            raise RecursionError(f'max recursion depth resolving definition of {root}')
        text, pkg = load(type_name)
        deps = _msg_dependencies(text, pkg) if fmt == 'MSG' else _idl_dependencies(text)
        out = [text]
        for dep in deps:
            if dep not in seen:
                seen.add(dep)
                out.append('\n' + SEPARATOR + f'{fmt}: {dep}\n')
                out.append(append(dep, depth - 1))
        return ''.join(out)

    if fmt == 'MSG':
        return append(root, _MAX_DEPTH)
    return SEPARATOR + f'IDL: {root}\n' + append(root, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def _message_definition(type_name: str, share_dirs: tuple[Path, ...]) -> tuple[str, str]:
    try:
        root = normalize_type_name(type_name)
    except ValueError:
        return '', ''
    try:
        return 'ros2msg', _full_text(root, 'MSG', share_dirs)
    except DefinitionNotFound:
        pass
    try:
        return 'ros2idl', _full_text(root, 'IDL', share_dirs)
    except (DefinitionNotFound, RecursionError):
        return '', ''


def message_definition(type_name: str) -> tuple[str, str]:
    """Return ``(encoding, text)`` for an MCAP schema of ``type_name``, as rosbag2 writes it.

    ``encoding`` is ``'ros2msg'``, ``'ros2idl'`` (IDL fallback), or ``''`` with an empty text
    when the type's interface files are not installed.
    """
    return _message_definition(type_name, tuple(share_directories()))


@functools.lru_cache(maxsize=None)
def _type_hash(type_name: str, share_dirs: tuple[Path, ...]) -> str:
    try:
        pkg, ns, name = split_type_name(type_name)
    except ValueError:
        return ''
    path = find_interface_file(pkg, ns, name, 'json', share_dirs)
    if path is None:
        return ''
    try:
        with open(path, encoding='utf-8') as f:
            description = json.load(f)
    except (OSError, ValueError):
        return ''
    full = f'{pkg}/{ns}/{name}'
    for entry in description.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


def type_hash(type_name: str) -> str:
    """Return the REP-2011 ``RIHS01_<hex>`` hash rosidl installed for ``type_name``, or ``''``."""
    return _type_hash(type_name, tuple(share_directories()))


@functools.lru_cache(maxsize=None)
def is_installed(type_name: str) -> bool:
    """Return True if the interface file (``.msg`` or ``.idl``) of ``type_name`` is installed under a share directory.

    The type can be decoded by an installed ROS 2 (found without importing it).
    """
    try:
        pkg, ns, name = split_type_name(type_name)
    except ValueError:
        return False
    return any(find_interface_file(pkg, ns, name, ext) is not None for ext in ('msg', 'idl'))
