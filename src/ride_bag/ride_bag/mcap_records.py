"""MCAP records: opcodes, the record types the reader keeps, and their parsers.

The building blocks of :mod:`ride_bag.mcapfile` (the file reader) and :mod:`ride_bag.mcapwrite`:
opcode (uint8), length (uint64), content; little endian throughout (MCAP specification).
"""

from __future__ import annotations

import dataclasses
import struct

from .errors import CorruptBagError
from .storage import MAX_DECOMPRESSED_BYTES

MAGIC = b'\x89MCAP0\r\n'
#: Largest decompressed chunk read, bytes (the recorder writes chunks of about 1 MB): a bigger
#: claim is damage or a decompression bomb, refused before anything is decompressed.
MAX_CHUNK_BYTES = MAX_DECOMPRESSED_BYTES

OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX, OP_DATA_END = 0x0B, 0x0C, 0x0D, 0x0F
RECORD_NAMES = {1: 'Header', 2: 'Footer', 3: 'Schema', 4: 'Channel', 5: 'Message', 6: 'Chunk',
          7: 'MessageIndex', 8: 'ChunkIndex', 9: 'Attachment', 10: 'AttachmentIndex',
          11: 'Statistics', 12: 'Metadata', 13: 'MetadataIndex', 14: 'SummaryOffset', 15: 'DataEnd'}

RECORD_HEAD = struct.Struct('<BQ')
U16, U32, U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')
MESSAGE_FIXED = struct.Struct('<HIQQ')        # channel_id, sequence, log_time, publish_time
MESSAGE_HEAD = 9 + MESSAGE_FIXED.size            # 31: offset of the data in a Message record


class ChunkError(CorruptBagError):
    """One chunk (or unchunked segment) cannot be decoded."""


@dataclasses.dataclass
class Schema:
    """An MCAP Schema record."""

    id: int
    name: str
    encoding: str
    data: bytes


@dataclasses.dataclass
class Channel:
    """An MCAP Channel record (``metadata`` its string map)."""

    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


@dataclasses.dataclass
class ChunkRef:
    """Where a chunk's records are (or a run of unchunked records, ``loose=True``)."""

    offset: int                  # file offset of the Chunk record (or first loose record)
    start_ns: int
    end_ns: int
    compression: str
    records_offset: int          # file offset of the (compressed) records
    records_size: int            # stored size of the records
    uncompressed_size: int
    uncompressed_crc: int
    loose: bool = False
    message_index: dict[int, tuple[int, int]] | None = None   # channel -> (offset, length)


class Cursor:
    """Sequential parsing of one record's content."""

    __slots__ = ('buf', 'pos', 'end')

    def __init__(self, buf, pos: int = 0, end: int | None = None):
        self.buf, self.pos, self.end = buf, pos, len(buf) if end is None else end

    def _take(self, n: int) -> int:
        p = self.pos
        if p + n > self.end:
            raise ValueError('record content ends early')
        self.pos = p + n
        return p

    def u8(self):
        """Read a uint8."""
        return self.buf[self._take(1)]

    def u16(self):
        """Read a little-endian uint16."""
        return U16.unpack_from(self.buf, self._take(2))[0]

    def u32(self):
        """Read a little-endian uint32."""
        return U32.unpack_from(self.buf, self._take(4))[0]

    def u64(self):
        """Read a little-endian uint64."""
        return U64.unpack_from(self.buf, self._take(8))[0]

    def raw(self, n: int) -> bytes:
        """Read ``n`` raw bytes."""
        p = self._take(n)
        return bytes(self.buf[p:p + n])

    def string(self) -> str:
        """Read a uint32-prefixed UTF-8 string (undecodable bytes replaced)."""
        return self.raw(self.u32()).decode('utf-8', errors='replace')

    def bytes32(self) -> bytes:
        """Read uint32-prefixed bytes."""
        return self.raw(self.u32())

    def string_map(self) -> dict:
        """Read a uint32-prefixed map of strings to strings."""
        end = self.pos + self.u32()
        out = {}
        while self.pos < end:
            k = self.string()
            out[k] = self.string()
        return out


def parse_schema(c: Cursor) -> Schema:
    """Parse the content of a Schema record."""
    return Schema(id=c.u16(), name=c.string(), encoding=c.string(), data=c.bytes32())


def parse_channel(c: Cursor) -> Channel:
    """Parse the content of a Channel record."""
    return Channel(id=c.u16(), schema_id=c.u16(), topic=c.string(), message_encoding=c.string(),
                   metadata=c.string_map())


def walk_records(buf, start: int = 0, end: int | None = None):
    """Yield ``(opcode, position, length)`` of the records in ``buf[start:end]``.

    Raises ValueError if a record runs past the end.
    """
    end = len(buf) if end is None else end
    pos = start
    unpack = RECORD_HEAD.unpack_from
    while pos < end:
        if pos + 9 > end:
            raise ValueError(f'record header cut at {pos}')
        op, length = unpack(buf, pos)
        if pos + 9 + length > end:
            raise ValueError(f'{RECORD_NAMES.get(op, hex(op))} record at {pos} runs past the end')
        yield op, pos, length
        pos += 9 + length


def parse_chunk_index(c: Cursor) -> ChunkRef:
    """Parse the content of a ChunkIndex record (with its message index offsets per channel)."""
    start, end, offset, length = c.u64(), c.u64(), c.u64(), c.u64()
    mi_end = c.pos + c.u32()
    offsets = {}
    while c.pos < mi_end:
        cid = c.u16()
        offsets[cid] = c.u64()
    mi_length = c.u64()
    compression = c.string()
    compressed, uncompressed = c.u64(), c.u64()
    # the Chunk record: 9 + 8*3 + 4 + (4 + len(compression)) + 8 bytes before its records
    records_offset = offset + 9 + 28 + 4 + len(compression.encode()) + 8
    index = None
    if offsets:
        # MessageIndex records follow the chunk back to back; lengths from the offsets
        ordered = sorted(offsets.items(), key=lambda kv: kv[1])
        mi_stop = offset + length + mi_length
        index = {}
        for i, (cid, off) in enumerate(ordered):
            stop = ordered[i + 1][1] if i + 1 < len(ordered) else mi_stop
            index[cid] = (off, stop - off)
    return ChunkRef(offset=offset, start_ns=start, end_ns=end, compression=compression,
                    records_offset=records_offset, records_size=compressed,
                    uncompressed_size=uncompressed, uncompressed_crc=0, message_index=index)

def parse_statistics(c: Cursor) -> dict:
    """Parse the content of a Statistics record (with its message counts per channel)."""
    s = {'message_count': c.u64(), 'schema_count': c.u16(), 'channel_count': c.u32(),
         'attachment_count': c.u32(), 'metadata_count': c.u32(), 'chunk_count': c.u32(),
         'message_start_time': c.u64(), 'message_end_time': c.u64()}
    end = c.pos + c.u32()
    counts = {}
    while c.pos < end:
        cid = c.u16()
        counts[cid] = c.u64()
    s['channel_message_counts'] = counts
    return s
