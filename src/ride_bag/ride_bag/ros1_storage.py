"""A ROS 1 bag (format 2.0, ``#ROSBAG V2.0``) as a :class:`ride_bag.storage.Storage`.

The record layer is read here rather than with ``rosbags.rosbag1.Reader`` for the same two
reasons as :mod:`ride_bag.mcapfile`: that reader refuses unindexed bags (a killed ``rosbag
record`` leaves ``x.bag.active`` without an index) and damaged indexes, and it yields one
Python object per message, where the vectorised decoders want message positions in a chunk.
Message *types* are converted with rosbags (:mod:`ride_bag.ros1_types`).

Layout (ros_comm ``rosbag_storage``; ``shared/ROS2_NOTES.md`` 10.2): after the 13-byte magic,
records ``<u32 header_len><header><u32 data_len><data>``, the header a run of ``<u32
len>name=value`` fields, little endian. A BAG_HEADER (op 3) gives ``index_pos``; CHUNKs (op 5,
``compression`` none/bz2/lz4 and the uncompressed ``size``) hold CONNECTION (op 7) and
MSG_DATA (op 2, ``conn`` and ``time``: sec, nsec) records; after each chunk an INDEX_DATA (op 4)
per connection lists (time, offset in the uncompressed chunk) of its messages; at
``index_pos`` every CONNECTION and a CHUNK_INFO (op 6) per chunk.

Opening reads the index (with the INDEX_DATA after each chunk: counts and spans per topic).
Without one (``index_pos`` 0, past the end, or inconsistent) the file is scanned record by
record: every complete chunk is read (a damaged one is skipped, and the scan resynchronises
on the next chunk header), and what is lost is reported. MSG_DATA ``time`` is the time
``rosbag record`` received the message: the log time (and publish time, which ROS 1 does not
record).
"""

from __future__ import annotations

import bz2
import os
from pathlib import Path
import struct
from typing import override

import numpy as np

from ride_common.timestamps import join_nanoseconds

from . import qos as qos_mod
from .errors import CorruptBagError, NotABagError, UnsupportedBagError
from .ros1_records import (
    INDEX_ENTRY,
    MAX_HEADER,
    OP_BAG_HEADER,
    OP_CHUNK,
    OP_CHUNK_INFO,
    OP_CONNECTION,
    OP_INDEX_DATA,
    OP_MSG_DATA,
    RECORD_NAMES,
    U32,
    Chunk,
    ChunkError,
    Connection,
    int_field,
    message_records,
    op_of,
    parse_fields,
    points_at,
    text_field,
    time_field,
    walk_chunk,
)
from .ros1_types import Ros1Types, ros2_name
from .sniff import ROS1_MAGIC, not_a_bag, sniff_bytes
from .storage import MAX_DECOMPRESSED_BYTES, FileTopic, RawBatch, Storage, first_line, merge_by_time, read_at

_RESYNC_BLOCK = 1 << 20


class Ros1Storage(Storage):
    """A ROS 1 bag (format 2.0) as a :class:`~ride_bag.storage.Storage`."""

    format = 'ros1'
    wire = 'ros1'

    def __init__(self, path: Path, report):
        super().__init__(path, report)
        try:
            self._f = open(self.path, 'rb')
        except OSError as e:
            raise NotABagError(f'{self.path}: cannot open ({e.strerror})') from None
        self.connections: dict[int, Connection] = {}
        self.chunks: list[Chunk] = []
        self.encryptor = ''
        self._types: Ros1Types | None = None
        try:
            self.size = os.fstat(self._f.fileno()).st_size
            self._open()
            self._types_of_connections()
            self.chunk_compression = {c.compression for c in self.chunks if c.compression != 'none'}
        except BaseException:
            self._f.close()
            raise

    # -- records ----------------------------------------------------------------------------
    def _read(self, offset: int, size: int) -> bytes:
        return read_at(self._f, self.size, offset, size)

    def _record(self, pos: int, read_data: bool = True):
        """``(op, fields, data_pos, data_len, data or None, next_pos)`` of the record at ``pos``."""
        (hl,) = U32.unpack(self._read(pos, 4))
        if hl > MAX_HEADER:
            raise ValueError(f'a record at byte {pos} claims a {hl:,}-byte header')
        head = self._read(pos + 4, hl + 4)
        fields = parse_fields(head, 0, hl)
        (dl,) = U32.unpack_from(head, hl)
        data_pos = pos + 8 + hl
        if data_pos + dl > self.size:
            raise EOFError(f'a {RECORD_NAMES.get(op_of(fields), "record")} at byte {pos} runs past the end '
                           f'of the file')
        data = self._read(data_pos, dl) if read_data else None
        return op_of(fields), fields, data_pos, dl, data, data_pos + dl

    # -- opening ----------------------------------------------------------------------------
    def _open(self) -> None:
        head = self._read(0, min(self.size, 64))
        if not head.startswith(ROS1_MAGIC):
            raise NotABagError(not_a_bag(self.path, sniff_bytes(head, self.size)))
        try:
            op, fields, _, _, _, nxt = self._record(len(ROS1_MAGIC), read_data=False)
            if op != OP_BAG_HEADER:
                raise ValueError('the first record is not the bag header')
            index_pos = int_field(fields, 'index_pos', 8)
            conn_count = int_field(fields, 'conn_count', 4)
            chunk_count = int_field(fields, 'chunk_count', 4)
        except (ValueError, EOFError, struct.error) as e:
            first = self._resync(len(ROS1_MAGIC))
            if first is None:
                raise CorruptBagError(f'{self.path}: a ROS 1 bag (format 2.0) of {self.size:,} bytes whose bag '
                                      f'header is cut or damaged ({first_line(e)}) and that holds no readable '
                                      f'chunk') from None
            self.report(f'{self.path.name}: its bag header is damaged ({first_line(e)}); scanned from the '
                        f'first chunk, byte {first}')
            self._data_start = first
            self.indexed = False
            self._scan()
            return
        self.encryptor = text_field(fields, 'encryptor')
        if self.encryptor:
            raise UnsupportedBagError(f'{self.path}: an encrypted ROS 1 bag ({self.encryptor}): '
                                      f'decrypt it in ROS 1 first (rosbag decrypt)')
        self._data_start = nxt
        if index_pos == 0:
            self.report(f'{self.path.name}: ROS 1 bag without an index (the recording did not '
                        f'finish: a .bag.active file?); scanned')
        elif not nxt <= index_pos < self.size:
            self.report(f'{self.path.name}: its index position {index_pos:,} is past the end of the '
                        f'file ({self.size:,} bytes: truncated); scanned')
        else:
            try:
                self._read_index(index_pos, conn_count, chunk_count)
                return
            except (ValueError, EOFError, struct.error) as e:
                self.report(f'{self.path.name}: its index is damaged ({first_line(e)}); scanned')
                self.connections, self.chunks = {}, []
        self.indexed = False
        self._scan()

    def _connection(self, fields: dict, data: bytes) -> Connection:
        cid = int_field(fields, 'conn', 4)
        c = parse_fields(data)
        ros1_type = text_field(c, 'type')
        if not ros1_type:
            raise ValueError(f'connection {cid} has no type')
        return Connection(id=cid, topic=text_field(fields, 'topic') or text_field(c, 'topic'),
                          ros1_type=ros1_type, type=ros2_name(ros1_type), md5sum=text_field(c, 'md5sum'),
                          definition=text_field(c, 'message_definition'), callerid=text_field(c, 'callerid'),
                          latching=text_field(c, 'latching').strip() == '1')

    def _read_index(self, index_pos: int, conn_count: int, chunk_count: int) -> None:
        pos = index_pos
        infos = []
        while pos < self.size:
            op, fields, _, _, data, pos = self._record(pos)
            if op == OP_CONNECTION:
                c = self._connection(fields, data)
                self.connections[c.id] = c
            elif op == OP_CHUNK_INFO:
                if int_field(fields, 'ver', 4) != 1:
                    raise ValueError('CHUNK_INFO version is not 1')
                pairs = np.frombuffer(data, dtype='<u4', count=2 * int_field(fields, 'count', 4)).reshape(-1, 2)
                infos.append((int_field(fields, 'chunk_pos', 8), time_field(fields, 'start_time'),
                              time_field(fields, 'end_time'), {int(c): int(n) for c, n in pairs}))
            else:
                raise ValueError(f'a {RECORD_NAMES.get(op, f"op {op}")} record in the index at byte {pos}')
        if len(self.connections) != conn_count or len(infos) != chunk_count:
            raise ValueError(f'{len(self.connections)} connections and {len(infos)} chunks where the '
                             f'header says {conn_count} and {chunk_count}')
        for chunk_pos, start, end, counts in infos:
            chunk, nxt = self._chunk_record(chunk_pos)
            chunk.start_ns, chunk.end_ns = start, end
            chunk.index = self._index_after(nxt, index_pos)
            if chunk.index is not None and \
                    {c: v[0].size for c, v in chunk.index.items()} != {c: n for c, n in counts.items() if n}:
                self.report(f'{self.path.name}: the chunk at byte {chunk_pos}: its message index and the '
                            f'chunk info disagree; its records are walked instead')
                chunk.index = None
            if chunk.index is None:
                chunk.counts = counts
            self.chunks.append(chunk)

    def _chunk_record(self, pos: int) -> tuple[Chunk, int]:
        op, fields, data_pos, dl, _, nxt = self._record(pos, read_data=False)
        if op != OP_CHUNK:
            raise ValueError(f'no chunk at byte {pos}')
        return Chunk(pos=pos, data_pos=data_pos, data_len=dl,
                     compression=text_field(fields, 'compression') or 'none',
                     size=int_field(fields, 'size', 4)), nxt

    def _index_after(self, pos: int, stop: int) -> dict | None:
        """Return the INDEX_DATA records right after a chunk (None if there are none or one is bad)."""
        out: dict = {}
        while pos < stop:
            try:
                op, fields, _, _, data, nxt = self._record(pos)
            except (ValueError, EOFError, struct.error):
                return None
            if op != OP_INDEX_DATA:
                break
            try:
                if int_field(fields, 'ver', 4) != 1:
                    return None
                cid, count = int_field(fields, 'conn', 4), int_field(fields, 'count', 4)
            except ValueError:
                return None
            if len(data) != 12 * count:
                return None
            entries = np.frombuffer(data, dtype=INDEX_ENTRY)
            times = join_nanoseconds(entries['sec'], entries['nsec'])
            if cid in out:
                times = np.concatenate((out[cid][0], times))
                offsets = np.concatenate((out[cid][1], entries['offset'].astype(np.int64)))
            else:
                offsets = entries['offset'].astype(np.int64)
            out[cid] = (times, offsets)
            pos = nxt
        return out or None

    def _scan(self) -> None:
        """Every complete chunk, record by record (an unindexed or damaged bag)."""
        pos = self._data_start
        while pos < self.size:
            try:
                op, fields, data_pos, dl, _, nxt = self._record(pos, read_data=False)
            except EOFError as e:
                self.report(f'{self.path.name}: {e} (truncated; its messages are lost)')
                return
            except (ValueError, struct.error) as e:
                resync = self._resync(pos + 1)
                self.report(f'{self.path.name}: a damaged record at byte {pos} ({first_line(e)}); '
                            + (f'reading goes on at the next chunk, byte {resync}' if resync
                               else 'nothing after it can be read'))
                if resync is None:
                    return
                pos = resync
                continue
            if op == OP_CHUNK:
                try:
                    chunk = Chunk(pos=pos, data_pos=data_pos, data_len=dl,
                                  compression=text_field(fields, 'compression') or 'none',
                                  size=int_field(fields, 'size', 4))
                    self._index_chunk(chunk)
                    self.chunks.append(chunk)
                except (ChunkError, ValueError) as e:
                    self.report(f'{self.path.name}: the chunk at byte {pos} is damaged '
                                f'({first_line(e)}); its messages are skipped')
            elif op == OP_CONNECTION:
                try:
                    c = self._connection(fields, self._read(data_pos, dl))
                    self.connections.setdefault(c.id, c)
                except ValueError as e:
                    self.report(f'{self.path.name}: a damaged connection record at byte {pos} '
                                f'({first_line(e)})')
            pos = nxt

    def _resync(self, pos: int) -> int | None:
        """Return the position of the next plausible CHUNK record at or after ``pos``."""
        needle = b'op=\x05'
        while pos < self.size:
            block = self._read(pos, min(_RESYNC_BLOCK + 64, self.size - pos))
            at = block.find(needle)
            while at >= 0:
                for start in range(max(at - 64, 0), at - 3):
                    cand = pos + start
                    try:
                        op, fields, _, _, _, _ = self._record(cand, read_data=False)
                    except (ValueError, EOFError, struct.error):
                        continue
                    if op == OP_CHUNK and 'size' in fields and 'compression' in fields:
                        return cand
                at = block.find(needle, at + 1)
            if len(block) <= 64:
                return None
            pos += len(block) - 64
        return None

    def _index_chunk(self, chunk: Chunk) -> None:
        """Return the connections, message times and offsets of a chunk from its records."""
        buf = self.chunk_bytes(chunk)
        per: dict[int, tuple[list, list]] = {}
        for op, p, fields, dpos, dl in walk_chunk(buf, self.path.name, chunk.pos):
            if op == OP_MSG_DATA:
                t, o = per.setdefault(int_field(fields, 'conn', 4), ([], []))
                t.append(time_field(fields, 'time'))
                o.append(p)
            elif op == OP_CONNECTION:
                c = self._connection(fields, bytes(buf[dpos:dpos + dl]))
                self.connections.setdefault(c.id, c)
        chunk.index = {cid: (np.asarray(t, np.int64), np.asarray(o, np.int64)) for cid, (t, o) in per.items()}
        times = [v[0] for v in chunk.index.values() if v[0].size]
        if times:
            chunk.start_ns = int(min(t.min() for t in times))
            chunk.end_ns = int(max(t.max() for t in times))

    def _types_of_connections(self) -> None:
        definitions: dict[str, str] = {}
        for c in self.connections.values():
            if c.definition:
                definitions.setdefault(c.type, c.definition)
        if not definitions:
            return
        self._types = Ros1Types(definitions)
        for text in self._types.problems:
            self.report(f'{self.path.name}: {text}')

    # -- what the file holds ----------------------------------------------------------------
    def type_status(self, type_name: str) -> str:
        """Return how a ROS 1 type is converted (see :meth:`ride_bag.ros1_types.Ros1Types.status`)."""
        return self._types.status(type_name) if self._types is not None else 'unknown'

    @override
    def topics(self) -> list[FileTopic]:
        out: dict[tuple[str, str], FileTopic] = {}
        for c in self.connections.values():
            key = (c.topic, c.type)
            t = out.get(key)
            if t is None:
                status = self.type_status(c.type)
                t = out[key] = FileTopic(
                    name=c.topic, type=c.type,
                    offered_qos_profiles=[qos_mod.default_offer(durability='transient_local')]
                    if c.latching else [],
                    serialization_format='ros1' if status in ('differs', 'unknown') else 'cdr',
                    schema_encoding='ros2msg' if status == 'custom' else '',
                    definition=self._types.ros2_definition(c.type)
                    if status == 'custom' and self._types is not None else '')
                if status == 'differs':
                    self.report(f'{self.path.name}: {c.topic}: the bag\'s ROS 1 {c.ros1_type} differs from '
                                f'ROS 2\'s {c.type}; its messages are given as ROS 1 bytes')
            elif c.latching and not t.offered_qos_profiles:
                t.offered_qos_profiles = [qos_mod.default_offer(durability='transient_local')]
        for chunk in self.chunks:
            if chunk.index is not None:
                spans = {cid: (v[0].size, v[0].min(), v[0].max()) for cid, v in chunk.index.items() if v[0].size}
            else:
                spans = {cid: (n, chunk.start_ns, chunk.end_ns) for cid, n in chunk.counts.items() if n}
            for cid, (n, first, last) in spans.items():
                conn = self.connections.get(cid)
                if conn is None:
                    continue
                t = out[(conn.topic, conn.type)]
                t.message_count += int(n)
                t.first_ns = int(first) if t.first_ns is None else min(t.first_ns, int(first))
                t.last_ns = int(last) if t.last_ns is None else max(t.last_ns, int(last))
        orphans = {cid for chunk in self.chunks for cid in (chunk.index or {}) if cid not in self.connections}
        if orphans:
            self.report(f'{self.path.name}: messages of connection(s) {sorted(orphans)} whose connection '
                        f'record is lost; left out')
        return list(out.values())

    @override
    def describe(self) -> str:
        comp = sorted({c.compression for c in self.chunks})
        return (f'ROS 1 bag 2.0, {len(self.chunks)} chunks ({", ".join(comp) or "none"}), '
                f'{len(self.connections)} connections' + ('' if self.indexed else ', unindexed (scanned)'))

    # -- chunks -----------------------------------------------------------------------------
    def chunk_bytes(self, chunk: Chunk) -> bytes:
        """Return the uncompressed records of a chunk (raises :class:`ChunkError`)."""
        where = f'{self.path.name}: the chunk at byte {chunk.pos}'
        if not 0 <= chunk.size <= MAX_DECOMPRESSED_BYTES:
            raise ChunkError(f'{where} claims {chunk.size:,} bytes')
        try:
            data = self._read(chunk.data_pos, chunk.data_len)
        except ValueError as e:
            raise ChunkError(f'{where}: {e}') from None
        comp = chunk.compression
        try:
            if comp == 'none':
                out = data
            elif comp == 'bz2':
                out = bz2.BZ2Decompressor().decompress(data, max_length=chunk.size + 1)
            elif comp == 'lz4':
                import lz4.frame  # type: ignore[import-untyped]  # lz4 ships no type information
                out = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=chunk.size + 1)
            else:
                raise ChunkError(f'{where}: unknown compression {comp!r}')
        except ChunkError:
            raise
        except Exception as e:       # bz2's OSError, lz4's RuntimeError
            raise ChunkError(f'{where}: cannot decompress its {comp} data ({first_line(e)})') from None
        if len(out) != chunk.size:
            raise ChunkError(f'{where}: {len(out):,} bytes of records where its header says {chunk.size:,}')
        return out

    def _chunk(self, chunk: Chunk):
        try:
            return self.chunk_bytes(chunk)
        except ChunkError as e:
            self.report(f'{e}; its messages are skipped')
            return None

    def _conns(self, selection: dict[str, str]) -> dict[int, str]:
        return {cid: c.topic for cid, c in self.connections.items() if selection.get(c.topic) == c.type}

    def _plan(self, conns):
        return [ch for ch in self.chunks if ch.index is None or any(cid in ch.index for cid in conns)]

    def _positions(self, chunk: Chunk, buf: bytes, conns) -> dict[str, np.ndarray]:
        """Per topic, the MSG_DATA record offsets of the chosen connections in a chunk."""
        arr = np.frombuffer(buf, dtype=np.uint8)
        per: dict[int, np.ndarray] = {}
        if chunk.index is not None:
            per = {cid: chunk.index[cid][1] for cid in conns if cid in chunk.index}
            if not all(points_at(buf, arr, pos, cid) for cid, pos in per.items()):
                per = {}
                chunk.index = None       # walk this chunk from now on
        if chunk.index is None:
            lists: dict[int, list[int]] = {}
            for op, p, fields, _, _ in walk_chunk(buf, self.path.name, chunk.pos):
                if op == OP_MSG_DATA:
                    cid = int_field(fields, 'conn', 4)
                    if cid in conns:
                        lists.setdefault(cid, []).append(p)
            per = {cid: np.asarray(v, np.int64) for cid, v in lists.items()}
        by_topic: dict[str, list[np.ndarray]] = {}
        for cid, pos in per.items():
            by_topic.setdefault(conns[cid], []).append(pos)
        return {t: np.sort(np.concatenate(v)) if len(v) > 1 else v[0] for t, v in by_topic.items()}

    def _chunk_batches(self, chunk: Chunk, conns) -> list[RawBatch]:
        """Per topic, the chosen connections' messages of one chunk (damage reported)."""
        buf = self._chunk(chunk)
        if buf is None:
            return []
        try:
            positions = self._positions(chunk, buf, conns)
        except (ChunkError, ValueError) as e:
            self.report(f'{self.path.name}: the chunk at byte {chunk.pos}: {first_line(e)}; '
                        f'its messages are skipped')
            return []
        arr = np.frombuffer(buf, dtype=np.uint8)
        out = []
        for topic, pos in positions.items():
            batch = message_records(topic, buf, arr, pos)
            if len(batch) < pos.size:
                self.report(f'{self.path.name}: {topic}: {pos.size - len(batch)} damaged message '
                            f'records in the chunk at byte {chunk.pos}; left out')
            if len(batch):
                out.append(batch)
        return out

    @override
    def batches(self, selection):
        conns = self._conns(selection)
        if conns:
            for chunk in self._plan(conns):
                yield from self._chunk_batches(chunk, conns)

    @override
    def messages(self, selection, start_ns=None, end_ns=None):
        conns = self._conns(selection)
        plan = sorted(self._plan(conns), key=lambda c: (c.start_ns, c.pos))
        if start_ns is not None:
            plan = [c for c in plan if c.end_ns >= start_ns or c.index is None]
        if end_ns is not None:
            plan = [c for c in plan if c.start_ns <= end_ns or c.index is None]

        def items(chunk):
            for b in self._chunk_batches(chunk, conns):
                mv = memoryview(b.buf)
                for t, o, n in zip(b.log_time_ns.tolist(), b.data_offset.tolist(), b.data_length.tolist()):
                    if (start_ns is None or t >= start_ns) and (end_ns is None or t <= end_ns):
                        yield t, t, b.topic, mv[o:o + n]

        return merge_by_time(plan, lambda c: c.start_ns, items)

    @override
    def verify(self) -> None:
        for chunk in self.chunks:
            buf = self._chunk(chunk)
            if buf is not None:
                try:
                    for _ in walk_chunk(buf, self.path.name, chunk.pos):
                        pass
                except ChunkError as e:
                    self.report(f'{e}; its messages are skipped')

    # -- conversion -------------------------------------------------------------------------
    def _type_of(self, topic: str) -> str:
        for c in self.connections.values():
            if c.topic == topic:
                return c.type
        return ''

    @override
    def cdr_ready(self, topic: str) -> bool:
        return self.type_status(self._type_of(topic)) in ('ros2', 'custom')

    def to_cdr(self, topic: str, payload) -> bytes:
        """ROS 1 bytes of ``topic`` as CDR (ValueError if they are not a valid message)."""
        if self._types is None:      # cdr_ready is False for every topic then
            raise ValueError(f'{self.path.name}: {topic}: the bag has no usable message definitions')
        return self._types.to_cdr(payload, self._type_of(topic))

    @override
    def close(self) -> None:
        self._f.close()


