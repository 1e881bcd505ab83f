"""BagReader: read rosbag2 MCAP bags - ours, ``ros2 bag record``'s, rosbags', unfinished ones.

Accepted paths:

* a rosbag2 directory with ``metadata.yaml`` (bag format versions 1 to 9; QoS as a string or
  a list; optional keys may be missing; files in ``relative_file_paths`` order; rosbag2
  ``FILE`` compression ``.mcap.zstd`` is decompressed to a temporary file);
* a directory without ``metadata.yaml`` (a recording that crashed): its ``*.mcap`` files in
  the numeric order of their ``_N`` suffix;
* a bare ``.mcap`` file, finished or not (no footer, cut in the middle of a chunk): every
  message of every complete chunk is kept (see :mod:`ride_bag.mcapfile`).

Damaged parts (a corrupt chunk, a missing file, an unparsable ``metadata.yaml``) are listed
in :attr:`BagReader.problems` as one-line messages and skipped; everything else stays
readable. ``strict=True`` raises :class:`CorruptBagError` instead. A path that is no bag at
all raises :class:`NotABagError` (a ValueError) with a one-line message.

Messages come in log-time order across chunks and files. Decoding uses
``rclpy.serialization.deserialize_message`` when the type's Python class is importable;
types that are not are listed in :attr:`BagReader.unknown_types` and their messages still
come out raw (``msg=None``). For bulk analysis :meth:`BagReader.read_imu` decodes a whole
sensor_msgs/Imu topic into numpy arrays without per-message Python objects, and
:meth:`BagReader.read_raw` / :meth:`BagReader.raw_batches` give the raw CDR bytes and times
of any topic.
"""

from __future__ import annotations

import dataclasses
import heapq
import importlib
import os
from pathlib import Path
import re
import tempfile
from typing import Iterable, Iterator

import numpy as np

from . import imu as imu_mod, joint_state as js_mod, loss as loss_mod, qos as qos_mod
from .columns import field, rows
from .errors import (BagError, CorruptBagError, NotABagError, TopicNotFoundError,
                     UnsupportedBagError)
from .mcapfile import ChunkError, McapFile
from .metadata import BagMetadata

_SUFFIX_N = re.compile(r'_(\d+)\.mcap$')


@dataclasses.dataclass
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str
    message_count: int = 0
    first_ns: int | None = None          # first / last log time (None without messages)
    last_ns: int | None = None
    offered_qos_profiles: list[dict] = dataclasses.field(default_factory=list)
    type_hash: str = ''
    serialization_format: str = 'cdr'
    schema_encoding: str = ''            # 'ros2msg', 'ros2idl' or '' (no definition)
    definition: str = ''

    @property
    def duration_ns(self) -> int:
        return 0 if self.first_ns is None else self.last_ns - self.first_ns


@dataclasses.dataclass
class BagMessage:
    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes                          # CDR bytes as recorded
    msg: object = None                   # decoded message, or None if not decodable


@dataclasses.dataclass
class RawBatch:
    """The messages of one topic in one chunk, as positions into the chunk's record bytes.

    Message *i* has its CDR bytes at ``buf[data_offset[i]:data_offset[i] + data_length[i]]``
    (MCAP Message record at ``buf[record_offset[i]]``). Unsorted (file order).
    """

    topic: str
    buf: bytes
    record_offset: np.ndarray
    data_offset: np.ndarray
    data_length: np.ndarray
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray


@dataclasses.dataclass
class RawMessages:
    """All messages of one topic, sorted by log time, payloads concatenated in ``data``."""

    topic: str
    type: str
    log_time_ns: np.ndarray
    publish_time_ns: np.ndarray
    offset: np.ndarray                   # start of message i in data
    length: np.ndarray
    data: np.ndarray                     # uint8, all payloads back to back

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def __getitem__(self, i: int) -> bytes:
        o = int(self.offset[i])
        return self.data[o:o + int(self.length[i])].tobytes()


_CLASS_CACHE: dict[str, object] = {}


def message_class(type_name: str):
    """The rclpy message class of ``pkg/msg/Type`` (or ``pkg/Type``), or None if not installed."""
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


class BagReader:
    """Open a bag (see the module docstring for what is accepted).

    :param path: bag directory, ``metadata.yaml`` or ``.mcap`` file.
    :param strict: raise :class:`CorruptBagError` on damage instead of reporting it.
    :param validate_crc: check chunk and summary CRCs when the file has them.
    """

    def __init__(self, path: str | os.PathLike, *, strict: bool = False,
                 validate_crc: bool = True):
        self.path = Path(path)
        self.strict = strict
        self.problems: list[str] = []
        self.unknown_types: dict[str, list[str]] = {}
        self.decode_errors: dict[str, str] = {}
        self.metadata: BagMetadata | None = None
        self.kind = ''
        self._files: list[McapFile] = []
        self._tmpdir: tempfile.TemporaryDirectory | None = None
        try:
            self._open(validate_crc)
        except BaseException:
            self.close()
            raise
        if strict and self.problems:
            problems = self.problems
            self.close()
            raise CorruptBagError(problems[0])

    # -- opening ----------------------------------------------------------------------------
    def _problem(self, text: str) -> None:
        if text not in self.problems:
            self.problems.append(text)
        if self.strict:
            raise CorruptBagError(text)

    def _open(self, validate_crc: bool) -> None:
        p = self.path
        if not p.exists():
            raise NotABagError(f'{p}: no such file or directory')
        if p.is_file() and p.name == 'metadata.yaml':
            p = self.path = p.parent
        if p.is_dir():
            paths = self._directory_files(p)
        else:
            if p.suffix == '.db3':
                raise UnsupportedBagError(f'{p}: sqlite3 bags are not supported; convert with '
                                          f'"ros2 bag convert" to mcap')
            if p.name.endswith('.mcap.zstd'):
                paths = [self._decompress(p)]
            else:
                paths = [p]
            self.kind = 'file'
        for f in paths:
            try:
                mf = McapFile(f, validate_crc=validate_crc)
            except NotABagError as e:
                if len(paths) == 1:
                    raise
                self._problem(f'{e}; file skipped')
                continue
            if mf.profile != 'ros2':
                self._problem(f'{f.name}: MCAP profile is {mf.profile!r}, not "ros2"')
            for text in mf.problems:
                self._problem(text)
            self._files.append(mf)
        if not self._files:
            raise NotABagError(f'{self.path}: no readable MCAP file in the bag')
        self._build_topics()

    def _directory_files(self, d: Path) -> list[Path]:
        meta_path = d / 'metadata.yaml'
        if meta_path.is_file():
            try:
                self.metadata = BagMetadata.from_yaml(meta_path.read_text(encoding='utf-8'))
            except (ValueError, OSError, UnicodeDecodeError) as e:
                self._problem(f'{meta_path}: unreadable ({str(e).splitlines()[0]}); '
                              f'reading the .mcap files directly')
        if self.metadata is not None:
            storage = self.metadata.storage_identifier
            if storage and storage != 'mcap':
                raise UnsupportedBagError(f'{d}: storage "{storage}" is not supported (only mcap)')
            if self.metadata.compression_mode.upper() == 'MESSAGE':
                raise UnsupportedBagError(f'{d}: rosbag2 per-message compression is not supported')
            self.kind = 'directory'
            paths = []
            for rel in self.metadata.relative_file_paths:
                cand = [d / rel, d / Path(rel).name]
                found = next((c for c in cand if c.is_file()), None)
                if found is None:
                    self._problem(f'{d}: file {rel} listed in metadata.yaml is missing')
                    continue
                if found.name.endswith('.zstd') or self.metadata.compression_mode.upper() == 'FILE':
                    found = self._decompress(found)
                paths.append(found)
            if paths:
                return paths
        files = [f for f in d.iterdir() if f.is_file() and f.name.endswith('.mcap')]
        if not files:
            if any(f.suffix == '.db3' for f in d.iterdir()):
                raise UnsupportedBagError(f'{d}: sqlite3 bags are not supported; convert with '
                                          f'"ros2 bag convert" to mcap')
            raise NotABagError(f'{d}: not a bag (no metadata.yaml and no .mcap file)')

        def key(f: Path):
            m = _SUFFIX_N.search(f.name)
            return (0, int(m.group(1)), f.name) if m else (1, 0, f.name)

        if self.metadata is None:
            self.kind = 'directory without metadata.yaml'
            if not meta_path.is_file():
                self._problem(f'{d}: no metadata.yaml (recording did not finish?); '
                              f'reading the .mcap files directly')
        return sorted(files, key=key)

    def _decompress(self, path: Path) -> Path:
        import zstandard
        if self._tmpdir is None:
            self._tmpdir = tempfile.TemporaryDirectory(prefix='ride_bag_')
        out = Path(self._tmpdir.name) / path.name.removesuffix('.zstd')
        try:
            with open(path, 'rb') as src, open(out, 'wb') as dst:
                zstandard.ZstdDecompressor().copy_stream(src, dst)
        except zstandard.ZstdError as e:
            raise NotABagError(f'{path}: cannot decompress ({e})') from None
        return out

    def _build_topics(self) -> None:
        topics: dict[str, TopicInfo] = {}
        self._channels: list[dict[int, str]] = []     # per file: channel id -> topic
        for mf in self._files:
            cmap = {}
            for cid, ch in mf.channels.items():
                schema = mf.schemas.get(ch.schema_id)
                type_name = schema.name if schema else ''
                t = topics.get(ch.topic)
                if t is None:
                    offers_text = ch.metadata.get('offered_qos_profiles', '')
                    try:
                        offers = qos_mod.parse_offers(offers_text)
                    except ValueError:
                        offers = []
                    t = topics[ch.topic] = TopicInfo(
                        name=ch.topic, type=type_name,
                        offered_qos_profiles=offers,
                        type_hash=ch.metadata.get('topic_type_hash', ''),
                        serialization_format=ch.message_encoding,
                        schema_encoding=schema.encoding if schema else '',
                        definition=schema.data.decode('utf-8', errors='replace') if schema else '')
                elif type_name and t.type != type_name:
                    self._problem(f'topic {ch.topic} has two types ({t.type}, {type_name}); '
                                  f'using {t.type}')
                if t.type == type_name or not type_name:
                    cmap[cid] = ch.topic
                n = mf.channel_counts.get(cid, 0)
                t.message_count += n
                span = mf.channel_spans.get(cid)
                if n and span:
                    t.first_ns = span[0] if t.first_ns is None else min(t.first_ns, span[0])
                    t.last_ns = span[1] if t.last_ns is None else max(t.last_ns, span[1])
            self._channels.append(cmap)
        if self.metadata is not None:
            for tm in self.metadata.topics:
                t = topics.get(tm.name)
                if t is None:
                    topics[tm.name] = TopicInfo(name=tm.name, type=tm.type,
                                                offered_qos_profiles=tm.offered_qos_profiles,
                                                type_hash=tm.type_description_hash,
                                                serialization_format=tm.serialization_format)
                else:
                    if not t.offered_qos_profiles:
                        t.offered_qos_profiles = tm.offered_qos_profiles
                    if not t.type_hash:
                        t.type_hash = tm.type_description_hash
        self.topics: dict[str, TopicInfo] = dict(sorted(topics.items()))
        for t in self.topics.values():
            if t.serialization_format not in ('cdr', ''):
                self._problem(f'topic {t.name}: serialization format {t.serialization_format!r} '
                              f'is not cdr; not decoded')
            elif t.type and message_class(t.type) is None:
                self.unknown_types.setdefault(t.type, []).append(t.name)

    def close(self) -> None:
        for mf in self._files:
            mf.close()
        self._files = []
        if self._tmpdir is not None:
            self._tmpdir.cleanup()
            self._tmpdir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- summary ----------------------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        return [mf.path for mf in self._files]

    @property
    def complete(self) -> bool:
        """True if every file was finished (footer and summary) and nothing was reported."""
        return all(mf.indexed for mf in self._files) and not self.problems

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_ns(self) -> int | None:
        firsts = [t.first_ns for t in self.topics.values() if t.first_ns is not None]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        lasts = [t.last_ns for t in self.topics.values() if t.last_ns is not None]
        return max(lasts) if lasts else None

    @property
    def duration_ns(self) -> int:
        return 0 if self.start_ns is None else self.end_ns - self.start_ns

    @property
    def ros_distro(self) -> str:
        if self.metadata is not None and self.metadata.ros_distro:
            return self.metadata.ros_distro
        last = self._last_record()
        return last.ros_distro if last else ''

    @property
    def custom_data(self) -> dict | None:
        if self.metadata is not None:
            return self.metadata.custom_data
        last = self._last_record()
        return last.custom_data if last else None

    def _last_record(self) -> BagMetadata | None:
        for mf in reversed(self._files):
            for name, data in reversed(mf.metadata):
                if name == 'rosbag2' and 'serialized_metadata' in data:
                    try:
                        return BagMetadata.from_yaml(data['serialized_metadata'])
                    except ValueError:
                        continue
        return None

    @property
    def cuts(self) -> list[dict]:
        """Where unfinished files end inside a record: ``{'file', 'offset', 'bytes', 'record'}``
        (the record a kill cut short, lost)."""
        return [{'file': mf.path.name, **mf.cut} for mf in self._files if mf.cut]

    @property
    def chunk_compression(self) -> str:
        """The chunk compression of the first chunk (``''``, ``'zstd'``, ``'lz4'``)."""
        return next((ref.compression for mf in self._files for ref in mf.chunks
                     if not ref.loose), '')

    def loss(self) -> dict | None:
        """What the recording lost, as the ride_bag recorder counted it (:mod:`ride_bag.loss`):
        from custom_data (a closed bag), else from the last ``ride_bag.statistics`` record in
        the files (a killed recording: the counters as of its last flush). None if neither."""
        counted = loss_mod.from_custom_data(self.custom_data)
        if counted is not None and counted['source'] != loss_mod.RECORDING:
            return counted
        for mf in reversed(self._files):
            for name, data in reversed(mf.metadata):
                if name == loss_mod.RECORD_NAME:
                    record = loss_mod.from_custom_data(data)
                    if record is not None:
                        record['source'] = loss_mod.LAST_RECORD
                        return record
        if counted is not None:     # a recording that never closed, nothing lost in its records
            counted['source'] = loss_mod.NO_RECORD
        return counted

    def file_chunks(self) -> Iterator[tuple[int, list[tuple[str, int, int, memoryview]]]]:
        """Every readable chunk (and run of unchunked messages) file by file, in file order:
        ``(file index, [(topic, log_time, publish_time, data), ...])`` in record order. Damaged
        chunks are skipped and reported in :attr:`problems` (what ``bag repair`` copies)."""
        for i, (mf, cmap) in enumerate(zip(self._files, self._channels)):
            for ref in mf.chunks:
                buf = self._chunk_bytes(i, ref)
                if buf is None:
                    continue
                try:
                    items = [(cmap[cid], log, pub, data) for log, pub, cid, data
                             in mf.iter_chunk_messages(ref, buf) if cid in cmap]
                except ChunkError as e:
                    self._problem(f'{e}; its messages are skipped')
                    continue
                yield i, items

    def info(self) -> dict:
        """A JSON-friendly summary (like ``ros2 bag info``)."""
        return {
            'path': str(self.path), 'kind': self.kind, 'complete': self.complete,
            'files': [str(f) for f in self.files], 'ros_distro': self.ros_distro,
            'message_count': self.message_count, 'start_ns': self.start_ns,
            'end_ns': self.end_ns, 'duration_s': self.duration_ns / 1e9,
            'topics': [{'name': t.name, 'type': t.type, 'message_count': t.message_count,
                        'first_ns': t.first_ns, 'last_ns': t.last_ns,
                        'duration_s': t.duration_ns / 1e9,
                        'reliability': sorted({o['reliability'] for o in t.offered_qos_profiles}),
                        'durability': sorted({o['durability'] for o in t.offered_qos_profiles})}
                       for t in self.topics.values()],
            'unknown_types': {k: list(v) for k, v in self.unknown_types.items()},
            'decode_errors': dict(self.decode_errors),
            'problems': list(self.problems),
            'cut': self.cuts,
            'loss': self.loss(),
            'custom_data': loss_mod.strip(self.custom_data),
        }

    # -- iteration --------------------------------------------------------------------------
    def _select(self, topics) -> list[dict[int, str]]:
        """Per file: channel id -> topic for the chosen topics (all if None)."""
        if topics is None:
            return self._channels
        if isinstance(topics, str):
            topics = [topics]
        chosen = set(topics)
        return [{cid: t for cid, t in cmap.items() if t in chosen} for cmap in self._channels]

    def _chunk_plan(self, selection):
        """(start_ns, end_ns, file index, ChunkRef) of the chunks that may hold the selection."""
        plan = []
        for i, (mf, cmap) in enumerate(zip(self._files, selection)):
            if not cmap:
                continue
            for ref in mf.chunks:
                if ref.message_index and not ref.loose and \
                        not any(cid in ref.message_index for cid in cmap):
                    continue
                plan.append((ref.start_ns, ref.end_ns, i, ref))
        return plan

    def verify(self) -> list[str]:
        """Read every chunk once (decompress it, check its CRC and its records), so that damage
        inside a chunk is in :attr:`problems` and the bag is not :attr:`complete`: what ``bag
        info`` reports (the summary alone cannot tell). Returns the problems."""
        for _, _, i, ref in self._chunk_plan(self._channels):
            buf = self._chunk_bytes(i, ref)
            if buf is not None:
                try:
                    for _ in self._files[i].iter_chunk_messages(ref, buf):
                        pass
                except ChunkError as e:
                    self._problem(f'{e}; its messages are skipped')
        return list(self.problems)

    def _chunk_bytes(self, i: int, ref):
        try:
            return self._files[i].chunk_records(ref)
        except ChunkError as e:
            self._problem(f'{e}; its messages are skipped')
            return None

    def messages(self, topics: Iterable[str] | str | None = None, *, decode: bool = True,
                 start_ns: int | None = None, end_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all if None) in log-time order, decoded if ``decode``.

        Ties keep file order. ``start_ns``/``end_ns`` bound the log time (inclusive).
        """
        selection = self._select(topics)
        plan = sorted(self._chunk_plan(selection), key=lambda c: (c[0], c[2], c[3].offset))
        if start_ns is not None:
            plan = [c for c in plan if c[1] >= start_ns]
        if end_ns is not None:
            plan = [c for c in plan if c[0] <= end_ns]
        heap: list = []
        seq = 0
        k = 0
        while k < len(plan) or heap:
            while k < len(plan) and (not heap or plan[k][0] <= heap[0][0]):
                _, _, i, ref = plan[k]
                k += 1
                buf = self._chunk_bytes(i, ref)
                if buf is None:
                    continue
                cmap = selection[i]
                try:
                    items = list(self._files[i].iter_chunk_messages(ref, buf, cmap))
                except ChunkError as e:
                    self._problem(f'{e}; its messages are skipped')
                    continue
                for log_time, pub, cid, data in items:
                    if (start_ns is not None and log_time < start_ns) or \
                            (end_ns is not None and log_time > end_ns):
                        continue
                    heapq.heappush(heap, (log_time, seq, pub, cmap[cid], data))
                    seq += 1
            if not heap:
                continue
            log_time, _, pub, topic, data = heapq.heappop(heap)
            info = self.topics[topic]
            raw = bytes(data)
            msg = self.decode(topic, raw) if decode else None
            yield BagMessage(topic, info.type, log_time, pub, raw, msg)

    def decode(self, topic: str, data: bytes):
        """Deserialize one message of ``topic``; None (and a report) if it cannot be."""
        info = self.topics[topic]
        cls = message_class(info.type) if info.serialization_format in ('cdr', '') else None
        if cls is None:
            return None
        try:
            from rclpy.serialization import deserialize_message
            return deserialize_message(data, cls)
        except Exception as e:
            if topic not in self.decode_errors:
                self.decode_errors[topic] = (f'cannot deserialize as {info.type}: '
                                             f'{str(e).splitlines()[0] if str(e) else type(e).__name__}')
            return None

    # -- fast paths -------------------------------------------------------------------------
    def _position_batches(self, topics):
        """Per chunk and topic: ``(topic, chunk record bytes, Message record positions)``."""
        selection = self._select(topics)
        for _, _, i, ref in self._chunk_plan(selection):          # file order
            mf, cmap = self._files[i], selection[i]
            buf = self._chunk_bytes(i, ref)
            if buf is None:
                continue
            try:
                positions = mf.message_positions(ref, buf, cmap.keys())
            except ChunkError as e:
                self._problem(f'{e}; its messages are skipped')
                continue
            by_topic: dict[str, list[np.ndarray]] = {}
            for cid, pos in positions.items():
                by_topic.setdefault(cmap[cid], []).append(pos)
            for topic, parts in by_topic.items():
                pos = np.sort(np.concatenate(parts)) if len(parts) > 1 else parts[0]
                yield topic, buf, pos

    def raw_batches(self, topics: Iterable[str] | str | None = None) -> Iterator[RawBatch]:
        """Per chunk and topic, the raw messages as arrays (file order, not sorted)."""
        for topic, buf, pos in self._position_batches(topics):
            arr = np.frombuffer(buf, dtype=np.uint8)
            if pos.size and pos.max() + 31 > arr.size:
                self._problem(f'{topic}: a message runs past its chunk; the chunk is skipped')
                continue
            head = rows(arr, pos, 31)
            rec_len = field(head, 1, '<u8').astype(np.int64)
            if pos.size and (pos + 9 + rec_len).max() > arr.size:
                self._problem(f'{topic}: a message runs past its chunk; the chunk is skipped')
                continue
            yield RawBatch(
                topic=topic, buf=buf, record_offset=pos, data_offset=pos + 31,
                data_length=rec_len - 22,
                log_time_ns=field(head, 15, '<u8').astype(np.int64),
                publish_time_ns=field(head, 23, '<u8').astype(np.int64))

    def read_raw(self, topic: str) -> RawMessages:
        """All messages of ``topic`` with raw CDR payloads, sorted by log time."""
        info = self._topic(topic)
        logs, pubs, lens, datas = [], [], [], []
        for b in self.raw_batches(topic):
            arr = np.frombuffer(b.buf, dtype=np.uint8)
            total = int(b.data_length.sum())
            starts = np.repeat(b.data_offset - np.concatenate(([0], np.cumsum(b.data_length)[:-1])),
                               b.data_length)
            datas.append(arr[starts + np.arange(total)] if total else np.zeros(0, np.uint8))
            logs.append(b.log_time_ns)
            pubs.append(b.publish_time_ns)
            lens.append(b.data_length)
        if not logs:
            z = np.zeros(0, dtype=np.int64)
            return RawMessages(topic, info.type, z, z.copy(), z.copy(), z.copy(),
                               np.zeros(0, np.uint8))
        log = np.concatenate(logs)
        pub = np.concatenate(pubs)
        length = np.concatenate(lens)
        data = np.concatenate(datas)
        offset = np.concatenate(([0], np.cumsum(length)[:-1])).astype(np.int64)
        order = np.argsort(log, kind='stable')
        return RawMessages(topic, info.type, log[order], pub[order], offset[order],
                           length[order], data)

    def read_imu(self, topic: str, *, covariances: bool = False) -> imu_mod.ImuSeries:
        """All messages of a sensor_msgs/msg/Imu topic as arrays, sorted by log time.

        Vectorised over the CDR bytes (see :mod:`ride_bag.imu`); messages that do not fit the
        fixed layout are decoded with deserialize_message, so the result is identical.
        """
        info = self._topic(topic)
        if info.type != imu_mod.IMU_TYPE:
            raise BagError(f'topic {topic} is {info.type or "untyped"}, not {imu_mod.IMU_TYPE}')
        parts = []
        frame_ids: set[str] = set()
        slow = failed = 0
        for _, buf, pos in self._position_batches(topic):
            try:
                d = imu_mod.decode_batch(buf, pos, covariances)
            except ValueError as e:
                self._problem(f'{topic}: a chunk could not be decoded ({e}); its messages are skipped')
                continue
            frame_ids |= d.pop('frame_ids')
            slow += d.pop('slow')
            failed += d.pop('failed')
            parts.append(d)
        if failed:
            self.decode_errors.setdefault(
                topic, f'{failed} messages are not valid {imu_mod.IMU_TYPE} CDR; left out')
        if not parts:
            return imu_mod.ImuSeries.empty(topic, covariances)
        cat = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        order = np.argsort(cat['log_time_ns'], kind='stable')
        if not np.all(order[1:] > order[:-1]):
            cat = {k: v[order] for k, v in cat.items()}
        return imu_mod.ImuSeries(topic=topic, frame_ids=sorted(frame_ids), slow_path_count=slow,
                                 **cat)

    def read_joint_state(self, topic: str) -> js_mod.JointStateSeries:
        """All messages of a sensor_msgs/msg/JointState topic as arrays, sorted by log time.

        Columns follow the joint names; see :mod:`ride_bag.joint_state` (vectorised for the
        usual fixed layout, deserialize_message for the rest).
        """
        info = self._topic(topic)
        if info.type != js_mod.JOINT_STATE_TYPE:
            raise BagError(f'topic {topic} is {info.type or "untyped"}, '
                           f'not {js_mod.JOINT_STATE_TYPE}')
        groups = []
        for _, buf, pos in self._position_batches(topic):
            try:
                groups.extend(js_mod.decode_batch(buf, pos))
            except Exception as e:   # struct/ValueError from the bytes, rclpy's errors
                self._problem(f'{topic}: a chunk could not be decoded '
                              f'({str(e).splitlines()[0] if str(e) else type(e).__name__}); '
                              f'its messages are skipped')
        return js_mod.assemble(topic, groups)

    def _topic(self, topic: str) -> TopicInfo:
        info = self.topics.get(topic)
        if info is None:
            known = ', '.join(self.topics) or 'none'
            raise TopicNotFoundError(f'topic {topic} is not in the bag (topics: {known})')
        return info


def open_bag(path: str | os.PathLike, **kwargs) -> BagReader:
    """Shorthand for :class:`BagReader` (use as a context manager)."""
    return BagReader(path, **kwargs)

