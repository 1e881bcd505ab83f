"""Low-level reading of one MCAP file: summary or streaming scan, chunks, message positions.

Written for this package instead of using ``mcap.reader`` because the bag reader needs
(1) to keep going on unfinished files (no footer, a chunk cut in the middle, a damaged
chunk) without losing what can be read, and (2) message *positions* inside a chunk's
records so that fixed-layout messages (sensor_msgs/Imu) decode with numpy instead of one
Python object per message.

Two ways to open a file:

* **indexed** - valid footer and summary with chunk indexes: schemas, channels, statistics,
  chunk indexes and ``rosbag2`` metadata records come from the summary; nothing else is read.
* **scan** - anything else (unfinished or truncated file, no summary, unchunked data): the
  data section is read record by record up to the first incomplete record. Every chunk is
  decompressed and walked to find the schemas/channels it carries and to count messages.
  A chunk cut by the end of the file, or that fails to decompress, fails its CRC or has
  broken records, is reported in :attr:`McapFile.problems` and skipped; all other chunks
  stay readable.

MCAP records: opcode (uint8), length (uint64), content; little endian throughout.
"""

from __future__ import annotations

import os
from pathlib import Path
import struct
import zlib

import numpy as np

from .errors import NotABagError
from .mcap_records import (
    MAGIC,
    MAX_CHUNK_BYTES,
    MESSAGE_FIXED,
    MESSAGE_HEAD,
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
    RECORD_HEAD,
    RECORD_NAMES,
    U16,
    U32,
    Channel,
    ChunkError,
    ChunkRef,
    Cursor,
    Schema,
    parse_channel,
    parse_chunk_index,
    parse_schema,
    parse_statistics,
    walk_records,
)
from .storage import first_line, read_at

_LOOSE_SEGMENT = 4 << 20                   # split runs of unchunked records at ~4 MiB


class McapFile:
    """One MCAP file, opened from its summary or by scanning (see the module docstring)."""

    def __init__(self, path: str | os.PathLike, *, validate_crc: bool = True):
        self.path = Path(path)
        self.validate_crc = validate_crc
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        self.chunks: list[ChunkRef] = []
        self.channel_counts: dict[int, int] = {}
        self.channel_spans: dict[int, tuple[int, int]] = {}   # first/last log time per channel
        self.metadata: list[tuple[str, dict]] = []
        self.problems: list[str] = []
        self.profile = ''
        self.library = ''
        self.indexed = False       # opened from a valid summary
        self.finished = False      # footer and trailing magic present
        self.message_count = 0
        self.start_ns = 0
        self.end_ns = 0
        #: where an unfinished file is cut: the byte of the incomplete record and what it was
        #: (None: the file ends on a record boundary, or is finished)
        self.cut: dict | None = None
        try:
            self._f = open(self.path, 'rb')
        except IsADirectoryError:
            raise NotABagError(f'{self.path}: is a directory, not an MCAP file') from None
        except OSError as e:
            raise NotABagError(f'{self.path}: cannot open ({e.strerror})') from None
        try:
            self.size = os.fstat(self._f.fileno()).st_size
            self._open()
        except BaseException:
            self._f.close()
            raise

    def close(self) -> None:
        """Close the file."""
        self._f.close()

    # -- opening ----------------------------------------------------------------------------
    def _read(self, offset: int, size: int) -> bytes:
        return read_at(self._f, self.size, offset, size)

    def _problem(self, text: str) -> None:
        self.problems.append(f'{self.path.name}: {text}')

    def _open(self) -> None:
        if self.size < len(MAGIC) + 9:
            raise NotABagError(f'{self.path}: not an MCAP file ({self.size} bytes)')
        head = self._read(0, min(self.size, 4096))
        if head[:8] != MAGIC:
            raise NotABagError(f'{self.path}: not an MCAP file (bad magic)')
        op, length = RECORD_HEAD.unpack_from(head, 8)
        if op != OP_HEADER:
            raise NotABagError(f'{self.path}: MCAP file without a header record')
        try:
            c = Cursor(self._read(17, length))
            self.profile, self.library = c.string(), c.string()
        except ValueError:
            raise NotABagError(f'{self.path}: MCAP header record is cut short') from None
        self._data_start = 17 + length
        if not self._open_summary():
            self._scan()
        self._finish_stats()

    def _open_summary(self) -> bool:
        if self.size < 8 + 17 + 29 + 8:
            return False
        tail = self._read(self.size - 37, 37)
        if tail[29:] != MAGIC:
            return False
        op, length = RECORD_HEAD.unpack_from(tail, 0)
        if op != OP_FOOTER or length != 20:
            return False
        summary_start, summary_offset_start = struct.unpack_from('<QQ', tail, 9)
        summary_crc = U32.unpack_from(tail, 25)[0]
        self.finished = True
        footer_pos = self.size - 37
        if summary_start == 0 or not self._data_start <= summary_start <= footer_pos:
            return False
        summary = self._read(summary_start, footer_pos - summary_start)
        if self.validate_crc and summary_crc:
            crc = zlib.crc32(tail[:25], zlib.crc32(summary))
            if crc != summary_crc:
                self._problem('summary CRC mismatch; scanning the data section instead')
                return False
        schemas, channels, chunk_index, metadata_index, stats = {}, {}, [], [], None
        try:
            for op, pos, length in walk_records(summary):
                c = Cursor(summary, pos + 9, pos + 9 + length)
                if op == OP_SCHEMA:
                    s = parse_schema(c)
                    schemas[s.id] = s
                elif op == OP_CHANNEL:
                    ch = parse_channel(c)
                    channels[ch.id] = ch
                elif op == OP_CHUNK_INDEX:
                    chunk_index.append(parse_chunk_index(c))
                elif op == OP_METADATA_INDEX:
                    metadata_index.append((c.u64(), c.u64(), c.string()))
                elif op == OP_STATISTICS:
                    stats = parse_statistics(c)
        except ValueError as e:
            self._problem(f'damaged summary ({e}); scanning the data section instead')
            return False
        if stats is None or stats['chunk_count'] != len(chunk_index) or \
                (stats['message_count'] and not chunk_index):
            # unchunked messages (or no statistics): only a scan finds them
            return False
        self.schemas, self.channels, self.chunks = schemas, channels, chunk_index
        self.channel_counts = dict(stats['channel_message_counts'])
        self.message_count = stats['message_count']
        self.start_ns, self.end_ns = stats['message_start_time'], stats['message_end_time']
        last_of_name = {name: offset for offset, _, name in metadata_index}
        for offset, length, name in metadata_index:
            if name != 'rosbag2' and last_of_name[name] != offset:
                continue     # every rosbag2 record (the last wins), the last of other names
            try:
                rec = self._read(offset, length)
                op, ln = RECORD_HEAD.unpack_from(rec, 0)
                if op == OP_METADATA:
                    c = Cursor(rec, 9, 9 + ln)
                    self.metadata.append((c.string(), c.string_map()))
            except (ValueError, struct.error):
                self._problem(f'unreadable metadata record at {offset}')
        self.indexed = True
        self._index_spans()
        return True

    def _index_spans(self) -> None:
        """First/last log time per channel from the message indexes (chunk bounds if none)."""
        for ref in self.chunks:
            if not ref.message_index:
                continue
            start = min(o for o, _ in ref.message_index.values())
            stop = max(o + n for o, n in ref.message_index.values())
            try:
                block = self._read(start, stop - start)
            except ValueError:
                continue
            for cid, (off, length) in ref.message_index.items():
                p = off - start
                if p + 15 > len(block) or block[p] != OP_MESSAGE_INDEX:
                    continue
                n_bytes = U32.unpack_from(block, p + 11)[0]
                if p + 15 + n_bytes > len(block) or n_bytes < 16:
                    continue
                times = np.frombuffer(block, dtype='<u8', count=n_bytes // 8, offset=p + 15)[0::2]
                self._span(cid, int(times.min()), int(times.max()))
        for cid, count in self.channel_counts.items():   # no message index: file bounds
            if count and cid not in self.channel_spans:
                self.channel_spans[cid] = (self.start_ns, self.end_ns)

    def _scan(self) -> None:
        """Read the data section record by record (unfinished or unindexed file)."""
        self.indexed = False
        pos = self._data_start
        size = self.size
        loose: list[int] | None = None          # [start, end, t0, t1] of the open loose run
        last_chunk: ChunkRef | None = None       # chunk whose MessageIndex run may follow
        clean_end = False
        f = self._f
        while True:
            if pos == size:
                self._problem('file ends without a footer (unfinished recording?)')
                break
            if pos + 9 > size:
                self._problem(f'file ends inside a record header at byte {pos} (truncated)')
                self.cut = {'offset': pos, 'bytes': size - pos, 'record': 'record header'}
                break
            f.seek(pos)
            op, length = RECORD_HEAD.unpack(f.read(9))
            end = pos + 9 + length
            if end > size:
                what = RECORD_NAMES.get(op, f'opcode {op:#x}')
                self._problem(f'file ends inside a {what} record at byte {pos} '
                              f'(truncated; its content is lost)')
                self.cut = {'offset': pos, 'bytes': size - pos, 'record': what}
                if op != OP_MESSAGE_INDEX:
                    last_chunk = None    # the previous chunk's index run was complete
                break
            if op == OP_MESSAGE_INDEX:
                if last_chunk is not None and last_chunk.message_index is not None:
                    cid = U16.unpack(self._read(pos + 9, 2))[0]
                    last_chunk.message_index[cid] = (pos, 9 + length)
                pos = end
                continue
            last_chunk = None
            if op == OP_CHUNK:
                self._close_loose(loose)
                loose = None
                last_chunk = self._scan_chunk(pos, length)
            elif op in (OP_MESSAGE, OP_SCHEMA, OP_CHANNEL):
                loose = self._scan_small_record(op, pos, end, loose)
            elif op == OP_METADATA:
                try:
                    c = Cursor(self._read(pos + 9, length))
                    self.metadata.append((c.string(), c.string_map()))
                except ValueError:
                    self._problem(f'damaged Metadata record at byte {pos} skipped')
            elif op in (OP_DATA_END, OP_FOOTER):
                clean_end = True
                if not self.finished:
                    self._problem('footer missing or damaged (truncated file?); '
                                  'the data section was read in full')
                break
            if op not in (OP_MESSAGE, OP_SCHEMA, OP_CHANNEL):
                self._close_loose(loose)
                loose = None
            pos = end
        self._close_loose(loose)
        if last_chunk is not None and not clean_end:
            # the file ends right after this chunk's MessageIndex run: it may be incomplete
            last_chunk.message_index = None

    def _scan_small_record(self, op: int, pos: int, end: int, loose: list[int] | None) -> list[int] | None:
        """Read a Schema, Channel or unchunked Message record met by the scan (``pos`` to ``end``).

        Returns the open run of unchunked messages, ``[start, end, t0, t1]`` (None: none).
        """
        content = self._read(pos + 9, end - pos - 9)
        try:
            if op == OP_SCHEMA:
                s = parse_schema(Cursor(content))
                self.schemas[s.id] = s
            elif op == OP_CHANNEL:
                ch = parse_channel(Cursor(content))
                self.channels[ch.id] = ch
            else:
                cid, _, log_time, _ = MESSAGE_FIXED.unpack_from(content, 0)
                self.channel_counts[cid] = self.channel_counts.get(cid, 0) + 1
                self._span(cid, log_time, log_time)
                self._seen(log_time, log_time, 1)
                if loose is None:
                    loose = [pos, end, log_time, log_time]
                else:
                    loose[1] = end
                    loose[2], loose[3] = min(loose[2], log_time), max(loose[3], log_time)
                if loose[1] - loose[0] >= _LOOSE_SEGMENT:
                    self._close_loose(loose)
                    loose = None
        except (ValueError, struct.error):
            self._problem(f'damaged {RECORD_NAMES[op]} record at byte {pos} skipped')
        return loose

    def _close_loose(self, loose: list[int] | None) -> None:
        """End a run of unchunked messages: it becomes a (loose) chunk of its own."""
        if loose is not None:
            self.chunks.append(ChunkRef(
                offset=loose[0], start_ns=loose[2], end_ns=loose[3], compression='',
                records_offset=loose[0], records_size=loose[1] - loose[0],
                uncompressed_size=loose[1] - loose[0], uncompressed_crc=0, loose=True))

    def _span(self, cid: int, t0: int, t1: int) -> None:
        sp = self.channel_spans.get(cid)
        self.channel_spans[cid] = (t0, t1) if sp is None else (min(sp[0], t0), max(sp[1], t1))

    def _seen(self, t0: int, t1: int, n: int) -> None:
        if n <= 0:
            return
        if self.message_count == 0:
            self.start_ns, self.end_ns = t0, t1
        else:
            self.start_ns = min(self.start_ns, t0)
            self.end_ns = max(self.end_ns, t1)
        self.message_count += n

    def _scan_chunk(self, pos: int, length: int) -> ChunkRef | None:
        head = self._read(pos + 9, min(length, 28 + 4 + 256 + 8))
        try:
            c = Cursor(head)
            start, end, usize, crc = c.u64(), c.u64(), c.u64(), c.u32()
            compression = c.string()
            rsize = c.u64()
        except ValueError:
            self._problem(f'damaged Chunk header at byte {pos}; chunk skipped')
            return None
        ref = ChunkRef(offset=pos, start_ns=start, end_ns=end, compression=compression,
                       records_offset=pos + 9 + c.pos, records_size=rsize,
                       uncompressed_size=usize, uncompressed_crc=crc, message_index={})
        if ref.records_offset + rsize > pos + 9 + length:
            self._problem(f'damaged Chunk header at byte {pos}; chunk skipped')
            return None
        counts: dict[int, int] = {}
        spans: dict[int, list[int]] = {}
        t0, t1, n = 2**64, 0, 0
        schemas, channels = {}, {}
        try:
            buf = self.chunk_records(ref)
            for op, p, ln in walk_records(buf):
                if op == OP_MESSAGE:
                    cid, _, t, _ = MESSAGE_FIXED.unpack_from(buf, p + 9)
                    counts[cid] = counts.get(cid, 0) + 1
                    sp = spans.get(cid)
                    if sp is None:
                        spans[cid] = [t, t]
                    elif t < sp[0]:
                        sp[0] = t
                    elif t > sp[1]:
                        sp[1] = t
                    n += 1
                    if t < t0:
                        t0 = t
                    if t > t1:
                        t1 = t
                elif op == OP_SCHEMA:
                    s = parse_schema(Cursor(buf, p + 9, p + 9 + ln))
                    schemas[s.id] = s
                elif op == OP_CHANNEL:
                    ch = parse_channel(Cursor(buf, p + 9, p + 9 + ln))
                    channels[ch.id] = ch
        except (ValueError, struct.error, ChunkError) as e:
            self._problem(f'chunk at byte {pos} is corrupt ({first_line(e)}); '
                          f'its messages are skipped')
            return None
        self.schemas.update(schemas)
        self.channels.update(channels)
        for cid, k in counts.items():
            self.channel_counts[cid] = self.channel_counts.get(cid, 0) + k
            self._span(cid, *spans[cid])
        self._seen(t0, t1, n)
        self.chunks.append(ref)
        return ref

    def _finish_stats(self) -> None:
        if self.message_count == 0:
            self.start_ns = self.end_ns = 0

    # -- reading chunks ---------------------------------------------------------------------
    def chunk_records(self, ref: ChunkRef) -> bytes:
        """Return the decompressed record bytes of a chunk (raises :class:`ChunkError`)."""
        where = f'{self.path.name}: chunk at byte {ref.offset}'
        try:
            if ref.loose:
                data = self._read(ref.records_offset, ref.records_size)
                crc = 0
            else:
                # the Chunk header carries the CRC (the chunk index does not)
                head = ref.records_offset - (ref.offset + 9)
                raw = self._read(ref.offset + 9, head + ref.records_size)
                crc = U32.unpack_from(raw, 24)[0]
                data = raw[head:] if head else raw
        except (ValueError, struct.error) as e:
            raise ChunkError(f'{where}: {e}') from None
        comp = ref.compression
        if comp and not 0 <= ref.uncompressed_size <= MAX_CHUNK_BYTES:
            raise ChunkError(f'{where}: claims {ref.uncompressed_size:,} bytes of records, more than the '
                             f'{MAX_CHUNK_BYTES:,} a chunk may have here')
        if comp:
            try:
                if comp == 'zstd':
                    import zstandard
                    claimed = zstandard.frame_content_size(data)
                    if claimed > ref.uncompressed_size:
                        raise ChunkError(f'{where}: its zstd frame claims {claimed:,} bytes, the chunk '
                                         f'{ref.uncompressed_size:,}')
                    data = zstandard.ZstdDecompressor().decompress(
                        data, max_output_size=ref.uncompressed_size)
                elif comp == 'lz4':
                    import lz4.frame  # type: ignore[import-untyped]  # lz4 ships no type information
                    data = lz4.frame.LZ4FrameDecompressor().decompress(data, max_length=ref.uncompressed_size)
                else:
                    raise ChunkError(f'{where}: unsupported compression {comp!r}')
            except ChunkError:
                raise
            except Exception as e:   # zstd/lz4 raise their own error types
                raise ChunkError(f'{where}: cannot decompress {comp} data ({first_line(e)})'
                                 ) from None
        if not ref.loose and len(data) != ref.uncompressed_size:
            raise ChunkError(f'{where}: {len(data)} bytes of records, expected '
                             f'{ref.uncompressed_size}')
        if self.validate_crc and crc and zlib.crc32(data) != crc:
            raise ChunkError(f'{where}: CRC mismatch')
        return data

    def iter_chunk_messages(self, ref: ChunkRef, buf: bytes, channel_ids=None):
        """Yield ``(log_time, publish_time, channel_id, data memoryview)`` in record order."""
        mv = memoryview(buf)
        unpack = MESSAGE_FIXED.unpack_from
        try:
            for op, p, ln in walk_records(buf):
                if op != OP_MESSAGE:
                    continue
                cid, _, log_time, pub_time = unpack(buf, p + 9)
                if channel_ids is None or cid in channel_ids:
                    yield log_time, pub_time, cid, mv[p + MESSAGE_HEAD:p + 9 + ln]
        except (ValueError, struct.error) as e:
            raise ChunkError(f'{self.path.name}: chunk at byte {ref.offset}: {e}') from None

    def message_positions(self, ref: ChunkRef, buf: bytes, channel_ids) -> dict[int, np.ndarray]:
        """Positions (record starts) of the messages of ``channel_ids`` in a chunk's records.

        From the message index records that follow the chunk when they are present and
        consistent with the records (vectorised), else by walking the records.
        """
        out = {}
        if ref.message_index and not ref.loose:
            try:
                arr = np.frombuffer(buf, dtype=np.uint8)
                for cid in channel_ids:
                    if cid not in ref.message_index:
                        continue
                    off, length = ref.message_index[cid]
                    rec = self._read(off, length)
                    op, ln = RECORD_HEAD.unpack_from(rec, 0)
                    n_bytes = U32.unpack_from(rec, 11)[0]
                    if op != OP_MESSAGE_INDEX or U16.unpack_from(rec, 9)[0] != cid or \
                            15 + n_bytes > len(rec):
                        raise ValueError('bad message index')
                    pairs = np.frombuffer(rec, dtype='<u8', count=n_bytes // 8, offset=15)
                    pos = pairs[1::2].astype(np.int64)
                    if pos.size and (pos.max() + MESSAGE_HEAD > len(buf) or pos.min() < 0):
                        raise ValueError('message index points outside the chunk')
                    if pos.size and not (np.all(arr[pos] == OP_MESSAGE) and np.all(
                            (arr[pos + 9].astype(np.uint16) | (arr[pos + 10].astype(np.uint16) << 8))
                            == cid)):
                        raise ValueError('message index does not match the records')
                    out[cid] = pos
                return out
            except (ValueError, struct.error):
                out = {}
        lists: dict[int, list[int]] = {cid: [] for cid in channel_ids}
        try:
            for op, p, ln in walk_records(buf):
                if op == OP_MESSAGE:
                    lst = lists.get(U16.unpack_from(buf, p + 9)[0])
                    if lst is not None:
                        lst.append(p)
        except (ValueError, struct.error) as e:
            raise ChunkError(f'{self.path.name}: chunk at byte {ref.offset}: {e}') from None
        return {cid: np.asarray(v, dtype=np.int64) for cid, v in lists.items() if v}
