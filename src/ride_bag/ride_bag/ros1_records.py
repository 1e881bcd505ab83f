"""ROS 1 bag records (format 2.0).

The record header fields, connections, chunks, and the MSG_DATA records of a chunk gathered with numpy. The building
blocks of :mod:`ride_bag.ros1_storage`; the layout is described there.
"""

from __future__ import annotations

import dataclasses
import struct

import numpy as np

from ride_common.timestamps import join_nanoseconds

from .columns import field, rows
from .errors import CorruptBagError
from .storage import RawBatch, first_line

OP_MSG_DATA, OP_BAG_HEADER, OP_INDEX_DATA, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 2, 3, 4, 5, 6, 7
RECORD_NAMES = {1: 'MSG_DEF', 2: 'MSG_DATA', 3: 'BAG_HEADER', 4: 'INDEX_DATA', 5: 'CHUNK',
          6: 'CHUNK_INFO', 7: 'CONNECTION'}
U32 = struct.Struct('<I')
U64 = struct.Struct('<Q')
#: A record header longer than this is damage (real ones are tens of bytes; connection
#: definitions are in the data part).
MAX_HEADER = 1 << 16
INDEX_ENTRY = np.dtype([('sec', '<u4'), ('nsec', '<u4'), ('offset', '<u4')])


class ChunkError(CorruptBagError):
    """One chunk cannot be read."""


def parse_fields(buf, start: int = 0, end: int | None = None) -> dict[str, bytes]:
    """Return the ``name=value`` fields of a record header (ValueError when malformed)."""
    end = len(buf) if end is None else end
    out = {}
    p = start
    while p < end:
        if p + 4 > end:
            raise ValueError('header field length cut')
        (n,) = U32.unpack_from(buf, p)
        p += 4
        if n > end - p:
            raise ValueError('header field runs past its header')
        f = bytes(buf[p:p + n])
        eq = f.find(b'=')
        if eq < 0:
            raise ValueError('header field without "="')
        out[f[:eq].decode('ascii', errors='replace')] = f[eq + 1:]
        p += n
    return out


def int_field(fields: dict, name: str, size: int) -> int:
    """Return the little-endian integer header field ``name`` of ``size`` bytes (ValueError if not)."""
    v = fields.get(name)
    if v is None or len(v) != size:
        raise ValueError(f'header field {name} missing or of the wrong size')
    return int.from_bytes(v, 'little')


def time_field(fields: dict, name: str) -> int:
    """Return the time header field ``name`` (uint32 sec, nsec) in ns (ValueError if it is not one)."""
    v = fields.get(name)
    if v is None or len(v) != 8:
        raise ValueError(f'header field {name} missing or of the wrong size')
    return join_nanoseconds(*struct.unpack('<II', v))


def text_field(fields: dict, name: str) -> str:
    """Return the text header field ``name`` (empty if absent)."""
    return fields.get(name, b'').decode('utf-8', errors='replace')


@dataclasses.dataclass
class Connection:
    """A ROS 1 connection: topic, ROS 1 and ROS 2 type names, md5sum and message definition."""

    id: int
    topic: str
    ros1_type: str
    type: str                     # the ROS 2 name
    md5sum: str
    definition: str
    callerid: str = ''
    latching: bool = False


@dataclasses.dataclass
class Chunk:
    """A CHUNK record: where it and its records are, its compression, size and message times."""

    pos: int                      # file offset of the CHUNK record
    data_pos: int                 # file offset of its (compressed) records
    data_len: int
    compression: str
    size: int                     # uncompressed size
    start_ns: int = 0
    end_ns: int = 0
    #: connection -> (log times ns, offsets of its MSG_DATA records in the uncompressed chunk)
    index: dict[int, tuple[np.ndarray, np.ndarray]] | None = None
    #: connection -> message count from the CHUNK_INFO, where the chunk has no usable index
    counts: dict[int, int] = dataclasses.field(default_factory=dict)


def op_of(fields: dict) -> int:
    """Return the ``op`` of a record header (ValueError without one)."""
    v = fields.get('op', b'')
    if len(v) != 1:
        raise ValueError('record without an op field')
    return v[0]


def walk_chunk(buf, name: str, chunk_pos: int):
    """``(op, pos, fields, data_pos, data_len)`` of the records inside a chunk's bytes."""
    pos, end = 0, len(buf)
    try:
        while pos < end:
            if pos + 4 > end:
                raise ValueError('a record header length cut')
            (hl,) = U32.unpack_from(buf, pos)
            if hl > MAX_HEADER or pos + 8 + hl > end:
                raise ValueError(f'a record at offset {pos} runs past the chunk')
            fields = parse_fields(buf, pos + 4, pos + 4 + hl)
            (dl,) = U32.unpack_from(buf, pos + 4 + hl)
            dpos = pos + 8 + hl
            if dpos + dl > end:
                raise ValueError(f'a record at offset {pos} runs past the chunk')
            yield op_of(fields), pos, fields, dpos, dl
            pos = dpos + dl
    except (ValueError, struct.error) as e:
        raise ChunkError(f'{name}: the chunk at byte {chunk_pos}: {first_line(e)}') from None


def points_at(buf, arr: np.ndarray, pos: np.ndarray, cid: int) -> bool:
    """Return True if the offsets ``pos`` point at the MSG_DATA records of connection ``cid``.

    Every offset must start a plausible MSG_DATA record (header inside the chunk), and the first,
    middle and last must be MSG_DATA records of connection ``cid``.
    """
    if not pos.size:
        return True
    if pos.min() < 0 or pos.max() + 8 > arr.size:
        return False
    hl = field(rows(arr, pos, 4), 0, '<u4').astype(np.int64)
    if not np.all(pos + 8 + hl <= arr.size):
        return False
    for p in {int(pos[0]), int(pos[pos.size // 2]), int(pos[-1])}:
        try:
            fields = parse_fields(buf, p + 4, p + 4 + U32.unpack_from(buf, p)[0])
            if op_of(fields) != OP_MSG_DATA or int_field(fields, 'conn', 4) != cid:
                return False
        except (ValueError, struct.error):
            return False
    return True


def message_records(topic: str, buf: bytes, arr: np.ndarray, pos: np.ndarray) -> RawBatch:
    """Return the MSG_DATA records at ``pos`` as a :class:`RawBatch` (payloads in ROS 1 wire format).

    Records normally share one header layout (the same fields in the same order: ``conn``,
    ``op``, ``time`` for ros_comm, ``conn``, ``time``, ``op`` for rosbags), so the layout of the
    first one is learnt and every record with the same header bytes outside the values is read
    with numpy; the others are parsed one by one. Damaged records are left out.
    """
    pos = np.asarray(pos, dtype=np.int64)
    n = pos.size
    log = np.zeros(n, dtype=np.int64)
    data_off = np.zeros(n, dtype=np.int64)
    data_len = np.zeros(n, dtype=np.int64)
    ok = np.zeros(n, dtype=bool)
    todo = np.flatnonzero((pos >= 0) & (pos + 8 <= arr.size))
    hl_all = np.zeros(n, dtype=np.int64)
    if todo.size:
        hl_all[todo] = field(rows(arr, pos[todo], 4), 0, '<u4').astype(np.int64)
    while todo.size:
        first = int(pos[todo[0]])
        layout = header_layout(buf, first)
        if layout is None:
            todo = todo[1:]
            continue
        hl, mask, time_at = layout
        same = todo[(hl_all[todo] == hl) & (pos[todo] + 8 + hl <= arr.size)]
        block = rows(arr, pos[same] + 4, hl + 4)
        match = (block[:, :hl][:, mask] == block[0, :hl][mask]).all(axis=1)
        idx = same[match]
        block = block[match]
        sec = field(block, time_at, '<u4').astype(np.int64)
        nsec = field(block, time_at + 4, '<u4').astype(np.int64)
        dl = field(block, hl, '<u4').astype(np.int64)
        fits = pos[idx] + 8 + hl + dl <= arr.size
        idx, sec, nsec, dl = idx[fits], sec[fits], nsec[fits], dl[fits]
        log[idx] = join_nanoseconds(sec, nsec)
        data_off[idx] = pos[idx] + 8 + hl
        data_len[idx] = dl
        ok[idx] = True
        done = np.zeros(n, dtype=bool)
        done[same[match]] = True
        done[todo[0]] = True         # the first always matches itself, or is damaged
        todo = todo[~done[todo]]
    keep = np.flatnonzero(ok)
    return RawBatch(topic, buf, pos[keep], data_off[keep], data_len[keep], log[keep], log[keep].copy())


def header_layout(buf, pos: int):
    """Return the layout of the MSG_DATA record at ``pos``, or None if it is not one.

    The layout is ``(header_len, mask of its structural bytes, offset of the time value)``.
    """
    try:
        (hl,) = U32.unpack_from(buf, pos)
        if hl > MAX_HEADER or pos + 8 + hl > len(buf):
            return None
        mask = np.zeros(hl, dtype=bool)
        p = 0
        time_at = None
        op = None
        while p < hl:
            (n,) = U32.unpack_from(buf, pos + 4 + p)
            if n > hl - p - 4:
                return None
            f = bytes(buf[pos + 8 + p:pos + 8 + p + n])
            eq = f.find(b'=')
            if eq < 0:
                return None
            name = f[:eq]
            mask[p:p + 4 + eq + 1] = True          # the length and "name="
            if name == b'time' and n - eq - 1 == 8:
                time_at = p + 4 + eq + 1
            elif name == b'op' and n - eq - 1 == 1:
                op = f[eq + 1]
                mask[p + 4 + eq + 1] = True
            p += 4 + n
    except struct.error:
        return None
    if op != OP_MSG_DATA or time_at is None:
        return None
    return hl, mask, time_at
