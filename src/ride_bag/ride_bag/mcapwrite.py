"""Low-level writing of one MCAP file: chunks built in a bytearray, indexes and summary at the end.

Written for this package instead of using ``mcap.writer`` because the recorder writes every
message it takes: mcap-python builds a record object and writes it field by field through a
``BytesIO``, which capped the recorder (``docs/bag_format.md``). Here a message is
one ``struct`` pack and two ``bytearray`` extends, its index entry two list appends; the message
indexes, chunk statistics and counts are built once per chunk (numpy), and a finished chunk
goes to the OS in one ``write`` (the file is unbuffered), so what :meth:`McapWriter.finish_chunk`
returned from is in the page cache, whatever happens to the process next.

The layout is what mcap-python (and rosbag2's mcap C++ writer) produce with every index on:
magic, Header, data records (Schema/Channel records go into the open chunk when registered,
Metadata between chunks, each Chunk followed by one MessageIndex per channel it holds),
DataEnd, then the summary (every Schema, every Channel, Statistics, ChunkIndexes,
MetadataIndexes, one SummaryOffset per non-empty group), Footer with the summary CRC, magic.
Chunk CRCs are written (readers check them; rosbag2 leaves them 0). Format reference:
https://mcap.dev/spec (version 0).
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from .mcap_records import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_CHUNK_INDEX,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_MESSAGE_INDEX,
    OP_METADATA,
    OP_METADATA_INDEX,
    OP_SCHEMA,
    OP_STATISTICS,
)

OP_SUMMARY_OFFSET = 0x0E
COMPRESSIONS = ('', 'zstd', 'lz4')
#: opcode, record length, channel id, sequence, log time, publish time of a Message record
MESSAGE_HEAD = struct.Struct('<BQHIQQ')
MESSAGE_OVERHEAD = MESSAGE_HEAD.size - 9       # record content besides the data (22 bytes)
_REC = struct.Struct('<BQ')
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
_CHUNK_HEAD = struct.Struct('<BQQQQI')         # opcode, length, start, end, uncompressed size, crc
_STATS_HEAD = struct.Struct('<QHIIIIQQ')
_FOOTER = struct.Struct('<BQQQI')
_INDEX_ENTRY = np.dtype([('log_time', '<u8'), ('offset', '<u8')])


def _string(s: str) -> bytes:
    b = s.encode('utf-8')
    return _U32.pack(len(b)) + b


def _string_map(d: dict) -> bytes:
    body = b''.join(_string(str(k)) + _string(str(v)) for k, v in d.items())
    return _U32.pack(len(body)) + body


def _record(op: int, content: bytes) -> bytes:
    return _REC.pack(op, len(content)) + content


class ChunkWriteError(OSError):
    """A finished chunk could not be written; ``lost``: channel id -> its messages.

    The file was cut back to where the chunk began (the writer can go on).
    """

    def __init__(self, message: str, lost: dict[int, int]):
        super().__init__(message)
        self.lost = lost


def write_all(fd: int, data) -> None:
    """``os.write`` until every byte of ``data`` is written (a regular file may take less)."""
    view = memoryview(data)
    while view.nbytes:
        n = os.write(fd, view)
        view = view[n:]


class _ChunkIndex:
    __slots__ = ('start', 'end', 'offset', 'length', 'index_offsets', 'index_length',
                 'compression', 'stored_size', 'uncompressed_size')
    start: int
    end: int
    offset: int
    length: int
    index_offsets: dict[int, int]
    index_length: int
    compression: str
    stored_size: int
    uncompressed_size: int

    def record(self) -> bytes:
        offsets = b''.join(_U16.pack(c) + _U64.pack(o) for c, o in self.index_offsets.items())
        return _record(OP_CHUNK_INDEX, struct.pack('<QQQQ', self.start, self.end, self.offset,
                                                   self.length) + _U32.pack(len(offsets)) + offsets
                       + _U64.pack(self.index_length) + _string(self.compression)
                       + struct.pack('<QQ', self.stored_size, self.uncompressed_size))


class McapWriter:
    """Write one MCAP file to an open file descriptor (unbuffered; this class never seeks).

    :param fd: file descriptor opened for writing at offset 0.
    :param compression: ``''``, ``'zstd'`` or ``'lz4'`` chunk compression.

    Messages go into the open chunk (:meth:`add_message`, :meth:`add_messages`); nothing reaches
    the file until :meth:`finish_chunk` (the caller decides when: size, deadline), which writes
    the Chunk and its MessageIndex records in one system call. Not thread-safe: one caller at a
    time (BagWriter holds a lock).
    """

    def __init__(self, fd: int, *, profile: str = 'ros2', library: str = '',
                 compression: str = ''):
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be '', 'zstd' or 'lz4', got {compression!r}")
        self._fd = fd
        self._compression = compression
        self._compressor = None
        if compression == 'zstd':
            import zstandard
            self._compressor = zstandard.ZstdCompressor().compress
        elif compression == 'lz4':
            import lz4.frame  # type: ignore[import-untyped]  # lz4 ships no type information
            self._compressor = lz4.frame.compress
        self.position = 0                      # bytes written to the file so far
        self._schemas: list[bytes] = []        # Schema records, for the summary
        self._channels: list[bytes] = []
        self._chunk_indexes: list[_ChunkIndex] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}      # messages per channel (finished chunks)
        self.message_count = 0                 # messages in finished chunks
        self.start_ns: int | None = None       # log time span of the finished chunks
        self.end_ns: int | None = None
        self._buf = bytearray()                # the open chunk's records
        self._index: dict[int, tuple[list, list]] = {}   # channel -> (log times, offsets)
        self.pending = 0                       # messages in the open chunk
        self._finished = False
        self._write(MAGIC + _record(OP_HEADER, _string(profile) + _string(library)))

    # -- registration -----------------------------------------------------------------------
    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a Schema record; return its id (from 1)."""
        sid = len(self._schemas) + 1
        rec = _record(OP_SCHEMA, _U16.pack(sid) + _string(name) + _string(encoding)
                      + _U32.pack(len(data)) + data)
        self._schemas.append(rec)
        self._buf += rec
        return sid

    def add_channel(self, topic: str, message_encoding: str, schema_id: int,
                    metadata: dict) -> int:
        """Add a Channel record; return its id (from 1)."""
        cid = len(self._channels) + 1
        rec = _record(OP_CHANNEL, _U16.pack(cid) + _U16.pack(schema_id) + _string(topic)
                      + _string(message_encoding) + _string_map(metadata))
        self._channels.append(rec)
        self._buf += rec
        return cid

    # -- messages ---------------------------------------------------------------------------
    @property
    def pending_bytes(self) -> int:
        """Bytes of the open chunk's records not yet written."""
        return len(self._buf)

    def add_message(self, channel_id: int, log_time: int, publish_time: int, data) -> None:
        """Append a Message record to the open chunk and index it."""
        buf = self._buf
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = ([], [])
        index[0].append(log_time)
        index[1].append(len(buf))
        buf += MESSAGE_HEAD.pack(OP_MESSAGE, MESSAGE_OVERHEAD + len(data), channel_id, 0,
                                 log_time, publish_time)
        buf += data
        self.pending += 1

    def add_messages(self, channel_id: int, datas, log_times, publish_times) -> None:
        """Append several messages of one channel (sequences of equal length)."""
        buf = self._buf
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = ([], [])
        logs, offsets = index
        pack = MESSAGE_HEAD.pack
        for data, log, pub in zip(datas, log_times, publish_times):
            logs.append(log)
            offsets.append(len(buf))
            buf += pack(OP_MESSAGE, MESSAGE_OVERHEAD + len(data), channel_id, 0, log, pub)
            buf += data
        self.pending += len(datas)

    def extend(self, channel_id: int, fill):
        """Let ``fill`` append Message records of one channel to the open chunk; return what it returns.

        ``fill(channel_id, records, log_times, offsets)`` appends the records to the open chunk's
        bytearray and their index entries to the two lists (what a compiled take loop does:
        ``ride_bag._rcltake.Taker.take_records``); it returns a tuple whose first item is the number of
        messages appended, which this returns whole.
        """
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = ([], [])
        result = fill(channel_id, self._buf, index[0], index[1])
        self.pending += result[0]
        return result

    def pending_span(self) -> tuple[int, int] | None:
        """(first, last) log time of the open chunk's messages, None without messages."""
        lo: int | None = None
        hi: int | None = None
        for logs, _ in self._index.values():
            if logs:
                a, b = min(logs), max(logs)
                lo = a if lo is None else min(lo, a)
                hi = b if hi is None else max(hi, b)
        return None if lo is None or hi is None else (lo, hi)

    @property
    def channel_counts(self) -> dict[int, int]:
        """Messages per channel in the finished chunks."""
        return dict(self._counts)

    def pending_counts(self) -> dict[int, int]:
        """Return the number of messages of each channel in the open chunk."""
        return {cid: len(logs) for cid, (logs, _) in self._index.items() if logs}

    # -- chunks, metadata -------------------------------------------------------------------
    def finish_chunk(self) -> bool:
        """Write the open chunk and its message indexes to the file (one write); False if the chunk was empty.

        On a write error the file is cut back to the chunk's start and :class:`ChunkWriteError` says which
        messages are lost.
        """
        records = self._buf
        if not records:
            return False
        self._buf = bytearray()
        index, self._index = self._index, {}
        self.pending = 0
        span = None
        blocks = []
        counts = {}
        for cid in sorted(index):
            logs, offsets = index[cid]
            n = len(logs)
            if not n:
                continue
            entries = np.empty(n, dtype=_INDEX_ENTRY)
            entries['log_time'] = logs
            entries['offset'] = offsets
            lo, hi = int(entries['log_time'].min()), int(entries['log_time'].max())
            span = (lo, hi) if span is None else (min(span[0], lo), max(span[1], hi))
            body = entries.tobytes()
            blocks.append((cid, _REC.pack(OP_MESSAGE_INDEX, 6 + len(body)) + _U16.pack(cid)
                           + _U32.pack(len(body)) + body))
            counts[cid] = n
        start, end = span if span is not None else (0, 0)
        crc = zlib.crc32(records)
        stored = self._compressor(bytes(records)) if self._compressor else records
        comp = _string(self._compression)
        length = 8 + 8 + 8 + 4 + len(comp) + 8 + len(stored)
        chunk = _ChunkIndex()
        chunk.offset = self.position
        chunk.length = 9 + length
        pos = chunk.offset + chunk.length
        index_offsets = {}
        for cid, block in blocks:
            index_offsets[cid] = pos
            pos += len(block)
        chunk.start, chunk.end = start, end
        chunk.index_offsets = index_offsets
        chunk.index_length = pos - chunk.offset - chunk.length
        chunk.compression = self._compression
        chunk.stored_size, chunk.uncompressed_size = len(stored), len(records)
        head = _CHUNK_HEAD.pack(OP_CHUNK, length, start, end, len(records), crc)
        try:
            self._write(b''.join((head, comp, _U64.pack(len(stored)), stored,
                                  *(b for _, b in blocks))))
        except OSError as e:
            self._rewind()
            raise ChunkWriteError(f'{e.strerror or e}', counts) from None
        self._chunk_indexes.append(chunk)
        for cid, n in counts.items():
            self._counts[cid] = self._counts.get(cid, 0) + n
            self.message_count += n
        if span is not None:
            self.start_ns = start if self.start_ns is None else min(self.start_ns, start)
            self.end_ns = end if self.end_ns is None else max(self.end_ns, end)
        return True

    def _rewind(self) -> None:
        """Cut the file back to what was written whole (after a failed write)."""
        try:
            os.ftruncate(self._fd, self.position)
            os.lseek(self._fd, self.position, os.SEEK_SET)
        except OSError:
            pass

    def add_metadata(self, name: str, data: dict) -> None:
        """Write a Metadata record (the open chunk is finished first, so it lands between chunks)."""
        self.finish_chunk()
        offset = self.position
        rec = _record(OP_METADATA, _string(name) + _string_map(data))
        try:
            self._write(rec)
        except OSError:
            self._rewind()
            raise
        self._metadata_indexes.append(_record(
            OP_METADATA_INDEX, struct.pack('<QQ', offset, len(rec)) + _string(name)))

    def finish(self) -> None:
        """Write the open chunk, DataEnd, the summary, the footer and the closing magic."""
        if self._finished:
            return
        self.finish_chunk()
        self._write(_record(OP_DATA_END, _U32.pack(0)))
        summary_start = self.position
        groups = []
        parts = []
        pos = summary_start

        def group(op, records):
            nonlocal pos
            if not records:
                return
            blob = b''.join(records)
            groups.append(_record(OP_SUMMARY_OFFSET, struct.pack('<BQQ', op, pos, len(blob))))
            parts.append(blob)
            pos += len(blob)

        group(OP_SCHEMA, self._schemas)
        group(OP_CHANNEL, self._channels)
        counts = b''.join(_U16.pack(c) + _U64.pack(n) for c, n in sorted(self._counts.items()))
        stats = _record(OP_STATISTICS, _STATS_HEAD.pack(
            self.message_count, len(self._schemas), len(self._channels), 0,
            len(self._metadata_indexes), len(self._chunk_indexes),
            self.start_ns or 0, self.end_ns or 0) + _U32.pack(len(counts)) + counts)
        group(OP_STATISTICS, [stats])
        group(OP_CHUNK_INDEX, [c.record() for c in self._chunk_indexes])
        group(OP_METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = pos
        summary = b''.join(parts) + b''.join(groups)
        footer = _FOOTER.pack(OP_FOOTER, 20, summary_start, summary_offset_start, 0)
        crc = zlib.crc32(footer[:-4], zlib.crc32(summary))
        self._write(summary + footer[:-4] + _U32.pack(crc) + MAGIC)
        self._finished = True

    def _write(self, data) -> None:
        write_all(self._fd, data)
        self.position += len(data)
