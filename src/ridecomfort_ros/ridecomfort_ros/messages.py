"""rclpy messages and their bytes: exact CDR serialisation, deserialisation, message classes.

The ROS side of ``ride_bag``, whose format core and ``ride_bag.cdr`` codecs need no rclpy:
:func:`serialize` for writing in-process messages to a bag (:func:`write_message`),
:func:`decoder` for ``BagReader.messages(decode=...)``, :func:`message_class` for a type name.

``rclpy.serialization.serialize_message`` can return a buffer *longer* than the CDR data:
its size is rmw's estimate, which counts alignment padding that Fast CDR never writes
(before an empty sequence of 8-byte elements, e.g. a JointState with only positions).
rosbags refuses such messages ("CDR message size mismatch"), Foxglove
flags the trailing bytes, and a ``raw=True`` subscription would never deliver them. So a bag
written from in-process messages must be cut to the real CDR length, which
:func:`serialized_size` computes by walking the message with its type introspection
(XCDR1 / classic CDR little endian as rmw_fastrtps writes it: 4-byte encapsulation header,
alignment to the element size up to 8 relative to the end of that header, strings as uint32
length including the terminating NUL, sequences as uint32 count; an empty sequence of
primitives adds no padding).
"""

from __future__ import annotations

import importlib
import os
import sys
import threading
from typing import Callable

ENCAPSULATION_SIZE = 4

_PRIMITIVE_SIZE = {
    'boolean': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1,
    'wchar': 2, 'uint16': 2, 'int16': 2,
    'uint32': 4, 'int32': 4, 'float': 4,
    'uint64': 8, 'int64': 8, 'double': 8, 'long double': 16,
}


def _align(offset: int, size: int) -> int:
    a = min(size, 8)
    return (offset + a - 1) // a * a


def _fields(msg):
    return list(zip(type(msg).get_fields_and_field_types().keys(), type(msg).SLOT_TYPES))


def _string_size(offset: int, value, wide: bool) -> int:
    offset = _align(offset, 4)
    if wide:   # Fast CDR writes wchar_t elements as 4 bytes, no terminator
        return offset + 4 + 4 * len(value)
    return offset + 4 + len(value.encode('utf-8')) + 1


def _value_size(offset: int, slot, value) -> int:
    # rosidl_parser is imported here: the format code (and the CLI that reads bags) must not
    # pay its import (lark grammars) unless a message is really serialised in-process
    from rosidl_parser.definition import (  # type: ignore[import-untyped]  # rosidl_parser ships no types
        AbstractSequence,
        AbstractString,
        AbstractWString,
        Array,
        BasicType,
        NamespacedType,
    )
    if isinstance(slot, BasicType):
        size = _PRIMITIVE_SIZE[slot.typename]
        return _align(offset, size) + size
    if isinstance(slot, AbstractWString):
        return _string_size(offset, value, True)
    if isinstance(slot, AbstractString):
        return _string_size(offset, value, False)
    if isinstance(slot, NamespacedType):
        return _message_size(offset, value)
    if isinstance(slot, (Array, AbstractSequence)):
        n = len(value)
        if isinstance(slot, AbstractSequence):
            offset = _align(offset, 4) + 4
        elem = slot.value_type
        if isinstance(elem, BasicType):
            if n == 0:
                return offset
            size = _PRIMITIVE_SIZE[elem.typename]
            return _align(offset, size) + n * size
        for item in value:
            offset = _value_size(offset, elem, item)
        return offset
    raise TypeError(f'unsupported field type {slot!r}')


def _message_size(offset: int, msg) -> int:
    for name, slot in _fields(msg):
        offset = _value_size(offset, slot, getattr(msg, name))
    return offset


def serialized_size(msg) -> int:
    """Length in bytes of the CDR serialisation of ``msg``, encapsulation header included."""
    return ENCAPSULATION_SIZE + _message_size(0, msg)


def serialize(msg) -> bytes:
    """CDR bytes of ``msg`` exactly as they cross DDS (``serialize_message`` cut to length)."""
    from rclpy.serialization import serialize_message
    data = serialize_message(msg)
    n = serialized_size(msg)
    if n > len(data):
        raise ValueError(f'{type(msg).__name__}: computed CDR size {n} exceeds the '
                         f'{len(data)} bytes serialize_message returned')
    return data[:n]


_STDERR_LOCK = threading.Lock()
_DEVNULL: list[int] = []


def deserialize(data, cls):
    """Run ``rclpy.serialization.deserialize_message(data, cls)`` without rosidl's stderr line.

    rosidl's C typesupport writes a line to the process's stderr for every message it fails to read
    ("sequence size exceeds remaining buffer"): a damaged bag would print one per message beside the
    reader's own one-line report. The exception still comes, and callers report it.
    """
    from rclpy.serialization import deserialize_message
    with _STDERR_LOCK:
        try:
            saved = os.dup(2)
        except OSError:                  # no stderr to protect
            return deserialize_message(data, cls)
        try:
            if not _DEVNULL:
                _DEVNULL.append(os.open(os.devnull, os.O_WRONLY))
            sys.stderr.flush()
            os.dup2(_DEVNULL[0], 2)
            return deserialize_message(data, cls)
        finally:
            os.dup2(saved, 2)
            os.close(saved)


_CLASS_CACHE: dict[str, object] = {}


def message_class(type_name: str):
    """Return the rclpy message class of ``pkg/msg/Type`` (or ``pkg/Type``), or None if not installed."""
    if type_name in _CLASS_CACHE:
        return _CLASS_CACHE[type_name]
    cls = None
    parts = type_name.split('/')
    if len(parts) in (2, 3) and all(parts):
        pkg, ns, name = (parts[0], 'msg', parts[1]) if len(parts) == 2 else parts
        try:
            cls = getattr(importlib.import_module(f'{pkg}.{ns}'), name, None)
        except Exception:   # ImportError, or a broken package raising anything on import
            cls = None
    _CLASS_CACHE[type_name] = cls
    return cls


def decoder(type_name: str) -> Callable[[bytes], object] | None:
    """Return the deserialiser of ``type_name``'s CDR bytes into its rclpy message.

    None if the type is not installed. It is what ``BagReader.messages(decode=decoder)`` takes.
    """
    cls = message_class(type_name)
    if cls is None:
        return None
    return lambda data: deserialize(data, cls)


def write_message(writer, topic: str, msg, log_time_ns: int, publish_time_ns: int | None = None) -> None:
    """Serialise an rclpy message (cut to its exact CDR length) and write it to a ``BagWriter``."""
    writer.write(topic, serialize(msg), log_time_ns, publish_time_ns)


def starts_with_stamp(cls) -> bool:
    """Return True if a message class's CDR starts with a builtin_interfaces/Time.

    Its first field is a Time, or a message (not a sequence) whose first field is, recursively
    (std_msgs/Header).
    """
    from rosidl_parser.definition import NamespacedType
    for _ in range(8):
        slots = getattr(cls, 'SLOT_TYPES', ())
        if not slots or not isinstance(slots[0], NamespacedType):
            return False
        first = slots[0]
        if tuple(first.namespaces) == ('builtin_interfaces', 'msg') and first.name == 'Time':
            return True
        cls = message_class('/'.join((*first.namespaces, first.name)))
        if cls is None:
            return False
    return False


def first_element_stamped(cls) -> bool:
    """Return True if a message's first field is a sequence of messages that start with a stamp.

    E.g. tf2_msgs/TFMessage: its transforms' headers; the first element's stamp then dates the message.
    """
    from rosidl_parser.definition import AbstractSequence, NamespacedType
    slots = getattr(cls, 'SLOT_TYPES', ())
    if not slots or not isinstance(slots[0], AbstractSequence) or \
            not isinstance(slots[0].value_type, NamespacedType):
        return False
    element = message_class('/'.join((*slots[0].value_type.namespaces, slots[0].value_type.name)))
    return element is not None and starts_with_stamp(element)
