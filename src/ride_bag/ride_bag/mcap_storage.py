"""An MCAP file of a rosbag2 bag as a :class:`ride_bag.storage.Storage`.

Its channels as topics, its chunks merged into log-time order, and message positions for the vectorised decoders
(from the message indexes, else by walking the chunk's records).
"""

from __future__ import annotations

from pathlib import Path
from typing import override

import numpy as np

from . import qos as qos_mod
from .columns import field, rows
from .mcapfile import ChunkError, McapFile
from .storage import FileTopic, RawBatch, Storage, merge_by_time


class McapStorage(Storage):
    """An MCAP file of a rosbag2 bag as a :class:`~ride_bag.storage.Storage`."""

    format = 'mcap'

    def __init__(self, path: Path, report, *, validate_crc: bool = True):
        super().__init__(path, report)
        self.file = McapFile(path, validate_crc=validate_crc)
        if self.file.profile != 'ros2':
            report(f'{self.path.name}: MCAP profile is {self.file.profile!r}, not "ros2"')
        for text in self.file.problems:
            report(text)
        self.indexed = self.file.indexed
        self.chunk_compression = {ref.compression for ref in self.file.chunks if ref.compression}

    def _type(self, ch) -> str:
        schema = self.file.schemas.get(ch.schema_id)
        return schema.name if schema else ''

    @override
    def topics(self) -> list[FileTopic]:
        out: dict[tuple[str, str], FileTopic] = {}
        mf = self.file
        for cid, ch in mf.channels.items():
            schema = mf.schemas.get(ch.schema_id)
            key = (ch.topic, self._type(ch))
            t = out.get(key)
            if t is None:
                try:
                    offers = qos_mod.parse_offers(ch.metadata.get('offered_qos_profiles', ''))
                except ValueError:
                    offers = []
                t = out[key] = FileTopic(
                    name=ch.topic, type=key[1], offered_qos_profiles=offers,
                    type_hash=ch.metadata.get('topic_type_hash', ''),
                    serialization_format=ch.message_encoding,
                    schema_encoding=schema.encoding if schema else '',
                    definition=schema.data.decode('utf-8', errors='replace') if schema else '')
            n = mf.channel_counts.get(cid, 0)
            t.message_count += n
            span = mf.channel_spans.get(cid)
            if n and span:
                t.first_ns = span[0] if t.first_ns is None else min(t.first_ns, span[0])
                t.last_ns = span[1] if t.last_ns is None else max(t.last_ns, span[1])
        return list(out.values())

    @override
    def describe(self) -> str:
        return f'MCAP, profile {self.file.profile or "none"}, library {self.file.library or "unknown"}'

    @override
    def metadata_records(self) -> list[str]:
        return [data['serialized_metadata'] for name, data in self.file.metadata
                if name == 'rosbag2' and 'serialized_metadata' in data]

    # -- chunks -----------------------------------------------------------------------------
    def _channels(self, selection: dict[str, str]) -> dict[int, str]:
        """Return channel id -> topic of the selected topics.

        A channel without a schema goes with its topic whatever the type.
        """
        out = {}
        for cid, ch in self.file.channels.items():
            want = selection.get(ch.topic)
            if want is not None and self._type(ch) in (want, ''):
                out[cid] = ch.topic
        return out

    def _plan(self, cmap: dict[int, str]):
        """Return the chunks that may hold the channels of ``cmap``, in file order."""
        if not cmap:
            return []
        return [ref for ref in self.file.chunks
                if not (ref.message_index and not ref.loose and
                        not any(cid in ref.message_index for cid in cmap))]

    def _records(self, ref):
        try:
            return self.file.chunk_records(ref)
        except ChunkError as e:
            self.report(f'{e}; its messages are skipped')
            return None

    def verify(self) -> None:
        """Read every chunk once (decompress it, check its CRC and its records).

        Damage inside a chunk cannot be told from the summary alone.
        """
        for ref in self.file.chunks:
            buf = self._records(ref)
            if buf is not None:
                try:
                    for _ in self.file.iter_chunk_messages(ref, buf):
                        pass
                except ChunkError as e:
                    self.report(f'{e}; its messages are skipped')

    @override
    def messages(self, selection, start_ns=None, end_ns=None):
        cmap = self._channels(selection)
        plan = sorted(self._plan(cmap), key=lambda r: (r.start_ns, r.offset))
        if start_ns is not None:
            plan = [r for r in plan if r.end_ns >= start_ns]
        if end_ns is not None:
            plan = [r for r in plan if r.start_ns <= end_ns]

        def items(ref):
            buf = self._records(ref)
            if buf is None:
                return []
            try:
                found = list(self.file.iter_chunk_messages(ref, buf, cmap))
            except ChunkError as e:
                self.report(f'{e}; its messages are skipped')
                return []
            return [(log_time, pub, cmap[cid], data) for log_time, pub, cid, data in found
                    if (start_ns is None or log_time >= start_ns) and (end_ns is None or log_time <= end_ns)]

        return merge_by_time(plan, lambda r: r.start_ns, items)

    def chunks_in_file_order(self, selection):
        """Yield every readable chunk of the selected topics in file order: what ``bag repair`` copies.

        Each chunk is a list of ``(topic, log_time, publish_time, data)`` in record order; damaged ones
        are reported and skipped.
        """
        cmap = self._channels(selection)
        for ref in self.file.chunks:
            buf = self._records(ref)
            if buf is None:
                continue
            try:
                yield [(cmap[cid], log, pub, data) for log, pub, cid, data
                       in self.file.iter_chunk_messages(ref, buf) if cid in cmap]
            except ChunkError as e:
                self.report(f'{e}; its messages are skipped')

    @override
    def batches(self, selection):
        cmap = self._channels(selection)
        for ref in self._plan(cmap):
            buf = self._records(ref)
            if buf is None:
                continue
            try:
                positions = self.file.message_positions(ref, buf, cmap.keys())
            except ChunkError as e:
                self.report(f'{e}; its messages are skipped')
                continue
            by_topic: dict[str, list[np.ndarray]] = {}
            for cid, pos in positions.items():
                by_topic.setdefault(cmap[cid], []).append(pos)
            arr = np.frombuffer(buf, dtype=np.uint8)
            for topic, parts in by_topic.items():
                pos = np.sort(np.concatenate(parts)) if len(parts) > 1 else parts[0]
                batch = _message_records(topic, buf, arr, pos)
                if batch is None:
                    self.report(f'{self.path.name}: {topic}: a message runs past its chunk at byte '
                                f'{ref.offset}; the chunk is skipped')
                    continue
                yield batch

    @override
    def close(self) -> None:
        self.file.close()


_MSG_HEAD = 31       # MCAP Message record: opcode 0, length 1, channel 9, sequence 11, log 15, publish 23


def _message_records(topic: str, buf: bytes, arr: np.ndarray, pos: np.ndarray) -> RawBatch | None:
    """Return the Message records at ``pos`` in a chunk's records, or None if one runs past the end."""
    if pos.size and (pos.min() < 0 or pos.max() + _MSG_HEAD > arr.size):
        return None
    head = rows(arr, pos, _MSG_HEAD)
    rec_len = field(head, 1, '<u8').astype(np.int64)
    if pos.size and ((pos + 9 + rec_len).max() > arr.size or rec_len.min() < _MSG_HEAD - 9):
        return None
    return RawBatch(topic=topic, buf=buf, record_offset=pos, data_offset=pos + _MSG_HEAD,
                    data_length=rec_len - (_MSG_HEAD - 9),
                    log_time_ns=field(head, 15, '<u8').astype(np.int64),
                    publish_time_ns=field(head, 23, '<u8').astype(np.int64))
