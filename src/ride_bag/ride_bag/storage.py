"""One file of a bag, whatever its storage.

What :class:`ride_bag.reader.BagReader` asks of an MCAP file, a rosbag2 sqlite3 file and a ROS 1 bag.

A storage lists its topics (:class:`FileTopic`, one per topic and type), yields its messages
in log-time order (:meth:`Storage.messages`) and, for the vectorised decoders, the payloads
of a topic as :class:`RawBatch` arrays over one buffer (:meth:`Storage.batches`, file order).
Payloads are in the storage's ``wire`` format: ``cdr`` (rosbag2) or ``ros1`` (ROS 1
serialisation; :meth:`Storage.to_cdr` converts). Damage is reported through the ``report``
callback as one-line texts, and everything still readable stays readable.
"""

from __future__ import annotations

import dataclasses
import heapq
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from .sniff import ZSTD_MAGIC

#: Largest decompressed unit (chunk, message, file) read, bytes: a bigger claim is damage or
#: a decompression bomb, refused before anything is decompressed.
MAX_DECOMPRESSED_BYTES = 1 << 30


@dataclasses.dataclass
class FileTopic:
    """One topic (with one type) as one file holds it."""

    name: str
    type: str
    message_count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    offered_qos_profiles: list[dict] = dataclasses.field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'
    schema_encoding: str = ''
    definition: str = ''


@dataclasses.dataclass
class RawBatch:
    """Messages of one topic as positions into one buffer.

    Message *i* has its payload at ``buf[data_offset[i]:data_offset[i] + data_length[i]]``
    (for MCAP, its Message record starts at ``buf[record_offset[i]]``; elsewhere
    ``record_offset`` equals ``data_offset``). Unsorted (file order).
    """

    topic: str
    buf: bytes
    record_offset: np.ndarray
    data_offset: np.ndarray
    data_length: np.ndarray
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray

    def __len__(self) -> int:
        return int(self.data_offset.size)

    def payloads(self) -> list[bytes]:
        """Return the payloads one by one (for per-message conversions)."""
        mv = memoryview(self.buf)
        return [bytes(mv[o:o + n]) for o, n in zip(self.data_offset.tolist(), self.data_length.tolist())]


def batch_of(topic: str, payloads: list[bytes], log_time_ns, publish_time_ns=None) -> RawBatch:
    """Return a :class:`RawBatch` holding ``payloads`` back to back."""
    lengths = np.fromiter(map(len, payloads), dtype=np.int64, count=len(payloads))
    offsets = np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64) if lengths.size \
        else lengths.copy()
    log = np.asarray(log_time_ns, dtype=np.int64)
    pub = log.copy() if publish_time_ns is None else np.asarray(publish_time_ns, dtype=np.int64)
    return RawBatch(topic, b''.join(payloads), offsets, offsets, lengths, log, pub)


class Decompressor:
    """zstd frames of rosbag2's MESSAGE compression, one message at a time, bounded in size."""

    def __init__(self):
        import zstandard
        self._zstd = zstandard
        self._dctx = zstandard.ZstdDecompressor()

    def __call__(self, data) -> bytes:
        """Return ``data`` decompressed if it is a zstd frame, else as it is. Raises ValueError."""
        if bytes(data[:4]) != ZSTD_MAGIC:
            return bytes(data)
        try:
            claimed = self._zstd.frame_content_size(data)
            if claimed > MAX_DECOMPRESSED_BYTES:
                raise ValueError(f'a message claims {claimed:,} bytes')
            if claimed >= 0:
                return self._dctx.decompress(data, max_output_size=max(claimed, 1))
            return self._dctx.decompressobj().decompress(data)
        except self._zstd.ZstdError as e:
            raise ValueError(f'cannot decompress a zstd message ({str(e).splitlines()[0]})') from None

    def batch(self, b: RawBatch) -> RawBatch:
        """``b`` with every payload decompressed (ValueError if one cannot be)."""
        return batch_of(b.topic, [self(p) for p in b.payloads()], b.log_time_ns, b.publish_time_ns)


def read_at(f, file_size: int, offset: int, size: int) -> bytes:
    """Read ``size`` bytes at ``offset`` of the open file ``f``.

    ValueError if the file is shorter: nothing is allocated for a claimed length past its end.
    """
    if offset < 0 or size < 0 or offset + size > file_size:
        raise ValueError(f'file ends at {file_size}, expected {size} bytes at {offset}')
    f.seek(offset)
    data = f.read(size)
    if len(data) != size:
        raise ValueError(f'file ends at {offset + len(data)}, expected {size} bytes at {offset}')
    return data


def merge_by_time(plan: list, start_of: Callable, items_of: Callable) -> Iterator[tuple]:
    """Return the items of a file's chunks in time order.

    ``plan`` holds the chunks sorted by start time, ``start_of(chunk)`` is its earliest time,
    ``items_of(chunk)`` yields its ``(time, publish time, topic, payload)`` in any order. A chunk is opened only
    once every item waiting is not earlier than its start (chunks overlap in time: MCAP and ROS 1 order chunks
    by writing, not by time), so memory holds only the chunks that overlap. Ties keep chunk order.
    """
    heap: list = []
    seq = k = 0
    while k < len(plan) or heap:
        while k < len(plan) and (not heap or start_of(plan[k]) <= heap[0][0]):
            for t, pub, topic, data in items_of(plan[k]):
                heapq.heappush(heap, (t, seq, pub, topic, data))
                seq += 1
            k += 1
        if heap:
            t, _, pub, topic, data = heapq.heappop(heap)
            yield t, pub, topic, data


def first_line(e: BaseException) -> str:
    """Return the first line of an exception's message (its type's name if it has none)."""
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__


class Storage:
    """One file of a bag (see the module docstring). Subclasses set ``format`` and ``wire``."""

    format = ''
    wire = 'cdr'

    def __init__(self, path: Path, report: Callable[[str], None]):
        self.path = Path(path)
        self.report = report
        #: True when the file was finished (indexed, closed cleanly) as far as can be told
        self.indexed = True
        #: compression formats of its chunks ('zstd', 'lz4', 'bz2'), empty for none
        self.chunk_compression: set[str] = set()

    # -- what the file holds ----------------------------------------------------------------
    def topics(self) -> list[FileTopic]:
        """Return the topics of the file, one per (name, type)."""
        raise NotImplementedError

    def describe(self) -> str:
        """One line on the storage (format version, schema, distro) for ``bag info``."""
        return self.format

    def metadata_records(self) -> list[str]:
        """rosbag2 ``serialized_metadata`` texts stored in the file, oldest first."""
        return []

    @property
    def ros_distro(self) -> str:
        """The ROS distribution that recorded the file ('' if unknown)."""
        return ''

    # -- reading ----------------------------------------------------------------------------
    def messages(self, selection: dict[str, str], start_ns: int | None = None,
                 end_ns: int | None = None) -> Iterator[tuple[int, int, str, object]]:
        """Yield ``(log_time, publish_time, topic, payload)`` of the selected topics (topic -> type).

        The messages come in log-time order (ties in file order), bounded by ``start_ns``/``end_ns``
        inclusive.
        """
        raise NotImplementedError

    def batches(self, selection: dict[str, str]) -> Iterator[RawBatch]:
        """Yield the selected topics' payloads as :class:`RawBatch` es, in file order."""
        raise NotImplementedError

    def verify(self) -> None:
        """Read everything once so that damage is reported."""
        for _ in self.batches({t.name: t.type for t in self.topics()}):
            pass

    def to_cdr(self, topic: str, payload) -> bytes:
        """Return a payload of ``topic`` as CDR (the identity for CDR storages)."""
        return bytes(payload)

    def cdr_ready(self, topic: str) -> bool:
        """Return False for a topic whose payloads cannot be given as CDR of their ROS 2 type."""
        return True

    def close(self) -> None:
        """Close the file."""
        pass


def selected(topics: Iterable[FileTopic], selection: dict[str, str]) -> list[FileTopic]:
    """Return the topics of ``topics`` that ``selection`` (name -> type) selects."""
    return [t for t in topics if selection.get(t.name) == t.type]
