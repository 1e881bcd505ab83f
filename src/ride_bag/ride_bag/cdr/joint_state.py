"""Vectorised decoding of sensor_msgs/msg/JointState CDR messages (the vehicle topics).

A JointState stream normally repeats one layout: the same frame_id, joint names and sequence
lengths, only the stamp and the float64 values change. So the first message of each length
is parsed in Python (its *layout*: where the stamp and the value arrays are), every other
message of that length is checked against it on the bytes that define the layout (string
lengths and contents, sequence counts; not the values, nor the alignment padding, which
Fast CDR does not zero), and the matching ones are decoded with numpy gathers; the others
start a layout of their own. Little- and big-endian CDR both decode; a message that is no
JointState is left out and counted. Columns follow the joint names (in order of first
appearance); NaN where a message has no value.
"""

from __future__ import annotations

import dataclasses
import struct

import numpy as np

from ride_common.timestamps import join_nanoseconds

from ..columns import field, rows

JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
_FIELDS = ('position', 'velocity', 'effort')


@dataclasses.dataclass
class JointStateSeries:
    """The messages of one JointState topic as arrays, in log-time order."""

    topic: str
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    stamp_ns: np.ndarray
    names: list[str]
    position: np.ndarray          # (N, len(names)), NaN where absent
    velocity: np.ndarray
    effort: np.ndarray
    slow_path_count: int = 0

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def column(self, field: str, name: str) -> np.ndarray:
        """``position``/``velocity``/``effort`` of joint ``name`` over time."""
        return getattr(self, field)[:, self.names.index(name)]


def _align(o: int, a: int) -> int:
    return (o + a - 1) // a * a


class Groups(list):
    """The groups of :func:`decode_cdr` (a list), and ``failed``.

    How many messages are not a JointState in any layout (left out).
    """

    failed: int = 0


def parse_layout(data: bytes, ros1: bool = False):
    """Layout of one JointState: (names, {field: (offset, n)}, structure mask, byte order).

    Offsets are from the start of ``data``; the mask marks the bytes that must be equal for
    another message to share the layout; the byte order is numpy's prefix (``'<'``, ``'>'``).
    Returns None if ``data`` is not such a message. CDR (``ros1=False``): after the 4-byte
    encapsulation header (``00 01`` little endian, ``00 00`` big endian), strings include their
    NUL, values are aligned to their size relative to the end of that header, and trailing
    bytes after the last sequence (alignment padding some writers count) are allowed. ROS 1:
    little endian, no encapsulation but ``header.seq`` (4 bytes), strings without the NUL,
    nothing aligned, no trailing bytes; the stamp is at the same offsets (4 and 8) in both.
    """
    if len(data) < 16 or (not ros1 and data[:2] not in (b'\x00\x01', b'\x00\x00')):
        return None
    order = '>' if not ros1 and data[1] == 0 else '<'
    u32 = struct.Struct(order + 'I')
    base = 4
    nul = 0 if ros1 else 1
    align = (lambda o, a: o) if ros1 else _align
    mask = np.zeros(len(data), dtype=bool)
    mask[:0 if ros1 else 4] = True
    try:
        o = 8   # stamp: 8 bytes, not structure
        (flen,) = u32.unpack_from(data, base + o)
        mask[base + o:base + o + 4 + flen] = True
        o += 4 + flen
        o = align(o, 4)
        (count,) = u32.unpack_from(data, base + o)
        mask[base + o:base + o + 4] = True
        o += 4
        names = []
        for _ in range(count):
            o = align(o, 4)
            (n,) = u32.unpack_from(data, base + o)
            if n < nul or base + o + 4 + n > len(data):
                return None
            mask[base + o:base + o + 4 + n] = True
            names.append(data[base + o + 4:base + o + 4 + n - nul].decode('utf-8'))
            o += 4 + n
        fields = {}
        for f in _FIELDS:
            o = align(o, 4)
            (n,) = u32.unpack_from(data, base + o)
            mask[base + o:base + o + 4] = True
            o += 4
            if n:
                o = align(o, 8)
            fields[f] = (base + o, n)
            o += 8 * n
        if base + o > len(data) or (ros1 and base + o != len(data)):
            return None
    except (struct.error, UnicodeDecodeError):
        return None
    return names, fields, mask, order


def decode_messages(messages) -> Groups:
    """Decode a list of JointState CDR byte strings (what a raw subscription takes).

    Returns the groups of :func:`decode_cdr`.
    """
    lengths = np.fromiter((len(m) for m in messages), dtype=np.int64, count=len(messages))
    starts = np.concatenate(([0], np.cumsum(lengths)[:-1])) if lengths.size else lengths
    return decode_cdr(np.frombuffer(b''.join(messages), dtype=np.uint8), starts, lengths)


def decode_cdr(arr: np.ndarray, data_off: np.ndarray, data_len: np.ndarray,
               ros1: bool = False) -> Groups:
    """Decode the JointState messages at byte offsets ``data_off`` (lengths ``data_len``) in ``arr``.

    Groups ``(row indexes, stamp ns, names, {field: (N, n) array}, slow)`` of messages sharing a layout
    (``slow``: big endian or with trailing bytes). ``ros1``: the messages are ROS 1 serialised (see
    :func:`parse_layout`). A message that does not parse is left out and counted in the result's ``failed``.
    """
    data_off = np.asarray(data_off, dtype=np.int64)
    data_len = np.asarray(data_len, dtype=np.int64)
    groups = Groups()
    for length in np.unique(data_len):
        todo = np.flatnonzero(data_len == length)
        while todo.size:
            first = int(data_off[todo[0]])
            layout = parse_layout(bytes(arr[first:first + int(length)]), ros1)
            if layout is None:           # not a JointState: left out, counted
                groups.failed += 1
                todo = todo[1:]
                continue
            names, fields, mask, order = layout
            block = rows(arr, data_off[todo], int(length))
            same = (block[:, mask] == block[0, mask]).all(axis=1)
            ok, block = todo[same], block[same]
            sec = field(block, 4, order + 'i4')
            nsec = field(block, 8, order + 'u4')
            values = {f: field(block, off, order + 'f8', n).reshape(-1, n)
                      for f, (off, n) in fields.items() if n}
            end = max(off + 8 * n for off, n in fields.values())
            slow = order != '<' or end != int(length)
            groups.append((ok, join_nanoseconds(sec, nsec), names, values, slow))
            todo = todo[~same]
    return groups


def assemble(topic: str, groups: list[tuple]) -> JointStateSeries:
    """Merge decoded groups (from several chunks) into one series sorted by log time."""
    groups = [g for g in groups if g[1].size]
    names: list[str] = []
    for g in sorted(groups, key=lambda g: int(g[1].min())):   # order of first appearance
        for n in g[4]:
            if n not in names:
                names.append(n)
    total = sum(g[1].size for g in groups)
    log = np.zeros(total, dtype=np.int64)
    pub = np.zeros(total, dtype=np.int64)
    stamp = np.zeros(total, dtype=np.int64)
    out = {f: np.full((total, len(names)), np.nan) for f in _FIELDS}
    k = 0
    slow = 0
    index = {n: i for i, n in enumerate(names)}
    for g in groups:
        m = g[1].size
        log[k:k + m], pub[k:k + m], stamp[k:k + m] = g[1], g[2], g[3]
        cols = [index[n] for n in g[4]]
        for f, v in g[5].items():
            width = min(v.shape[1], len(cols))
            out[f][k:k + m, cols[:width]] = v[:, :width]
        slow += m if len(g) > 6 and g[6] else 0
        k += m
    order = np.argsort(log, kind='stable')
    return JointStateSeries(topic, log[order], pub[order], stamp[order], names,
                            out['position'][order], out['velocity'][order],
                            out['effort'][order], slow)
