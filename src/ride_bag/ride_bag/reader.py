"""BagReader: read the bags a ROS user has - rosbag2 MCAP and sqlite3, ROS 1 - finished or not.

Accepted paths (the format of every file is told by its first bytes, not its name):

* a rosbag2 directory with ``metadata.yaml`` (bag format versions 1 to 9; QoS as a string or
  a list; optional keys may be missing; files in ``relative_file_paths`` order), storage
  ``mcap`` or ``sqlite3``; rosbag2 ``FILE`` compression (``.mcap.zstd``, ``.db3.zstd``) is
  decompressed to a temporary file, ``MESSAGE`` compression message by message;
* a directory without ``metadata.yaml`` (a recording that crashed): its ``.mcap``, ``.db3``
  (or ROS 1 ``.bag``) files in the numeric order of their ``_N`` suffix;
* a bare ``.mcap`` file, finished or not (no footer, cut in the middle of a chunk: every
  message of every complete chunk is kept, see :mod:`ride_bag.mcapfile`), a bare ``.db3``
  (:mod:`ride_bag.sqlite3_storage`), a zstd-compressed one, or a ROS 1 bag (format 2.0,
  indexed or not, :mod:`ride_bag.ros1_storage`).

Damaged parts (a corrupt chunk, unreadable database pages, a missing file, an unparsable
``metadata.yaml``, a ``metadata.yaml`` that disagrees with the files) are listed in
:attr:`BagReader.problems` as one-line messages and skipped; everything else stays readable.
``strict=True`` raises :class:`CorruptBagError` instead. A path that is no bag at all raises
:class:`NotABagError` (a ValueError) with one line naming what the file is.

Messages come in log-time order across chunks and files, as CDR: a ROS 1 bag's messages are
converted (their ROS 2 type names, ``sensor_msgs/msg/Imu``), so that the player and the viewer
publish them as they are. :meth:`BagReader.messages` decodes with the decoder it is given
(``ridecomfort_ros.messages.decoder``: rclpy's, outside this package); types whose interface
files are not installed are listed in :attr:`BagReader.unknown_types` and their messages come
out raw (``msg=None``). For bulk
analysis :meth:`BagReader.read_imu`, :meth:`~BagReader.read_joint_state` and
:meth:`~BagReader.read_odometry` decode a whole topic into numpy arrays (straight from CDR or
ROS 1 bytes), :meth:`~BagReader.read_speed` gives a drive's speed, and
:meth:`~BagReader.read_raw` / :meth:`~BagReader.raw_batches` the CDR bytes and times of any
topic.
"""

from __future__ import annotations

import dataclasses
import heapq
import os
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from . import loss as loss_mod
from .definitions import is_installed
from .directory import BagFiles
from .errors import CorruptBagError, NotABagError, TopicNotFoundError, UnsupportedBagError
from .mcap_storage import McapStorage
from .metadata import BagMetadata
from .series import SeriesReader
from .storage import RawBatch, Storage, batch_of, first_line

__all__ = ['BagMessage', 'BagReader', 'RawBatch', 'RawMessages', 'TopicInfo', 'open_bag']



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
    serialization_format: str = 'cdr'    # of the messages as this reader gives them
    schema_encoding: str = ''            # 'ros2msg', 'ros2idl' or '' (no definition)
    definition: str = ''

    @property
    def duration_ns(self) -> int:
        """Last minus first message time in ns (0 for a topic with no times)."""
        return 0 if self.first_ns is None or self.last_ns is None else self.last_ns - self.first_ns


@dataclasses.dataclass
class BagMessage:
    """One message read from a bag: its topic, type, times in ns and CDR bytes."""

    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes                          # CDR bytes (a ROS 1 message converted)
    msg: object = None                   # decoded message, or None if not decodable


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


class BagReader(SeriesReader):
    """Open a bag (see the module docstring for what is accepted).

    :param path: bag directory, ``metadata.yaml``, or a bag file (``.mcap``, ``.db3``,
        ``.zstd`` of either, ROS 1 ``.bag``).
    :param strict: raise :class:`CorruptBagError` on damage instead of reporting it.
    :param validate_crc: check MCAP chunk and summary CRCs when the file has them.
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
        self._storages: list[Storage] = []
        self._files = BagFiles(self._problem)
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
        paths = self._files.paths(p)
        self.metadata, self.kind = self._files.metadata, self._files.kind
        compression_mode = self.metadata.compression_mode if self.metadata is not None else ''
        for f in paths:
            try:
                self._storages.append(self._files.storage(f, validate_crc, compression_mode))
            except (NotABagError, UnsupportedBagError, CorruptBagError) as e:
                if len(paths) == 1 or self.strict:
                    raise
                self._problem(f'{e}; file skipped')
            except OSError as e:
                if len(paths) == 1:
                    raise NotABagError(f'{f}: cannot read ({e.strerror or e})') from None
                self._problem(f'{f}: cannot read ({e.strerror or e}); file skipped')
        if not self._storages:
            raise NotABagError(f'{self.path}: no readable file in the bag')
        formats = {s.format for s in self._storages}
        if len(formats) > 1:
            raise NotABagError(f'{self.path}: files of several storages ({", ".join(sorted(formats))}) '
                               f'in one bag; give one of them')
        self._build_topics()
        self._check_metadata()

    def _build_topics(self) -> None:
        topics: dict[str, TopicInfo] = {}
        for st in self._storages:
            for ft in st.topics():
                t = topics.get(ft.name)
                if t is None:
                    t = topics[ft.name] = TopicInfo(
                        name=ft.name, type=ft.type, offered_qos_profiles=list(ft.offered_qos_profiles),
                        type_hash=ft.type_hash, serialization_format=ft.serialization_format,
                        schema_encoding=ft.schema_encoding, definition=ft.definition)
                elif ft.type and t.type and ft.type != t.type:
                    self._problem(f'topic {ft.name} has two types ({t.type}, {ft.type}); using {t.type}')
                    continue
                elif not t.type:
                    t.type = ft.type
                t.message_count += ft.message_count
                if ft.message_count and ft.first_ns is not None and ft.last_ns is not None:
                    t.first_ns = ft.first_ns if t.first_ns is None else min(t.first_ns, ft.first_ns)
                    t.last_ns = ft.last_ns if t.last_ns is None else max(t.last_ns, ft.last_ns)
                if not t.offered_qos_profiles:
                    t.offered_qos_profiles = list(ft.offered_qos_profiles)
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
        self._selection_all = {t.name: t.type for t in self.topics.values()}
        for t in self.topics.values():
            if t.serialization_format == 'ros1':
                continue                  # reported by the ROS 1 storage, with the reason
            if t.serialization_format not in ('cdr', ''):
                self._problem(f'topic {t.name}: serialization format {t.serialization_format!r} '
                              f'is not cdr; not decoded')
            elif t.type and not is_installed(t.type):
                self.unknown_types.setdefault(t.type, []).append(t.name)

    def _check_metadata(self) -> None:
        """metadata.yaml against the files: counts and start (rosbag2 trusts the files too)."""
        meta = self.metadata
        if meta is None or not self._storages:
            return
        if meta.storage_identifier and meta.storage_identifier != self.storage:
            self._problem(f'{self.path}: metadata.yaml says storage {meta.storage_identifier}, the files '
                          f'are {self.storage} (read as they are)')
        if meta.message_count and meta.message_count != self.message_count:
            self._problem(f'{self.path}: metadata.yaml says {meta.message_count} messages, the files '
                          f'hold {self.message_count}')
        start = self.start_ns
        if start is not None and meta.message_count and meta.starting_time_ns != start and \
                meta.starting_time_ns < 2**63 - 1:
            self._problem(f'{self.path}: metadata.yaml says the bag starts at {meta.starting_time_ns} ns, '
                          f'its first message is at {start} ns (the files are used)')

    def close(self) -> None:
        """Close every file of the bag."""
        for st in self._storages:
            st.close()
        self._storages = []
        self._files.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- summary ----------------------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        """The bag's files, in order."""
        return [st.path for st in self._storages]

    @property
    def storage(self) -> str:
        """``mcap``, ``sqlite3`` or ``ros1``."""
        return self._storages[0].format if self._storages else ''

    @property
    def compression(self) -> dict:
        """``{'mode': 'none'|'file'|'message'|'chunk', 'format': ''|'zstd'|'lz4'|'bz2'|...}``."""
        if self._files.file_compressed or (self.metadata is not None and
                                     self.metadata.compression_mode.upper() == 'FILE'):
            return {'mode': 'file', 'format': 'zstd'}
        if any(getattr(st, 'message_compressed', False) for st in self._storages) or \
                (self.metadata is not None and self.metadata.compression_mode.upper() == 'MESSAGE'):
            return {'mode': 'message', 'format': 'zstd'}
        chunks = sorted(set().union(*(st.chunk_compression for st in self._storages)))
        if chunks:
            return {'mode': 'chunk', 'format': '+'.join(chunks)}
        return {'mode': 'none', 'format': ''}

    @property
    def complete(self) -> bool:
        """True if every file was finished (indexed, closed cleanly) and nothing was reported."""
        return all(st.indexed for st in self._storages) and not self.problems

    @property
    def message_count(self) -> int:
        """Number of messages in the bag."""
        return sum(t.message_count for t in self.topics.values())

    @property
    def start_ns(self) -> int | None:
        """Earliest message time in ns (None for a bag without messages)."""
        firsts = [t.first_ns for t in self.topics.values() if t.first_ns is not None]
        return min(firsts) if firsts else None

    @property
    def end_ns(self) -> int | None:
        """Latest message time in ns (None for a bag without messages)."""
        lasts = [t.last_ns for t in self.topics.values() if t.last_ns is not None]
        return max(lasts) if lasts else None

    @property
    def duration_ns(self) -> int:
        """Latest minus earliest message time in ns (0 for a bag without messages)."""
        start, end = self.start_ns, self.end_ns
        return 0 if start is None or end is None else end - start

    @property
    def ros_distro(self) -> str:
        """The ROS distribution that recorded the bag (metadata, else the last ``rosbag2`` record)."""
        if self.metadata is not None and self.metadata.ros_distro:
            return self.metadata.ros_distro
        last = self._last_record()
        if last is not None and last.ros_distro:
            return last.ros_distro
        return next((st.ros_distro for st in self._storages if st.ros_distro), '')

    @property
    def custom_data(self) -> dict | None:
        """The bag's custom_data (metadata, else the last ``rosbag2`` record); None if there is none."""
        if self.metadata is not None:
            return self.metadata.custom_data
        last = self._last_record()
        return last.custom_data if last else None

    def _last_record(self) -> BagMetadata | None:
        for st in reversed(self._storages):
            for text in reversed(st.metadata_records()):
                try:
                    return BagMetadata.from_yaml(text)
                except ValueError:
                    continue
        return None

    def _mcap_files(self) -> list:
        return [st.file for st in self._storages if isinstance(st, McapStorage)]

    @property
    def cuts(self) -> list[dict]:
        """Where unfinished MCAP files end inside a record.

        ``{'file', 'offset', 'bytes', 'record'}`` (the record a kill cut short, lost).
        """
        return [{'file': mf.path.name, **mf.cut} for mf in self._mcap_files() if mf.cut]

    @property
    def chunk_compression(self) -> str:
        """The chunk compression of the first MCAP chunk (``''``, ``'zstd'``, ``'lz4'``)."""
        return next((ref.compression for mf in self._mcap_files() for ref in mf.chunks
                     if not ref.loose), '')

    def loss(self) -> dict | None:
        """Return what the recording lost, as the ride_bag recorder counted it (:mod:`ride_bag.loss`).

        From custom_data (a closed bag), else from the last ``ride_bag.statistics`` record in the files (a
        killed recording: the counters as of its last flush). None if neither.
        """
        counted = loss_mod.from_custom_data(self.custom_data)
        if counted is not None and counted['source'] != loss_mod.RECORDING:
            return counted
        for mf in reversed(self._mcap_files()):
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
        """Every readable chunk (and run of unchunked messages) file by file, in file order.

        ``(file index, [(topic, log_time, publish_time, data), ...])`` in record order. Damaged chunks are
        skipped and reported in :attr:`problems` (what ``bag repair`` copies). MCAP bags only: sqlite3 rows
        and ROS 1 chunks are read in place, not rewritten.
        """
        other = sorted({st.format for st in self._storages if not isinstance(st, McapStorage)})
        if other:
            raise UnsupportedBagError(
                f'{self.path}: bag repair rewrites MCAP recordings; this bag is {", ".join(other)}, '
                f'which every command here reads as it is (damage included)')
        for i, st in enumerate(self._storages):
            assert isinstance(st, McapStorage)       # the others were refused above
            for items in st.chunks_in_file_order(self._selection_all):
                yield i, items

    def info(self) -> dict:
        """Return a JSON-friendly summary (like ``ros2 bag info``)."""
        return {
            'path': str(self.path), 'kind': self.kind, 'complete': self.complete,
            'storage': self.storage, 'compression': self.compression,
            'format': self._storages[0].describe() if self._storages else '',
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
    def _select(self, topics) -> dict[str, str]:
        """Topic -> type of the chosen topics (all if None)."""
        if topics is None:
            return self._selection_all
        if isinstance(topics, str):
            topics = [topics]
        return {t: self._selection_all[t] for t in topics if t in self._selection_all}

    def verify(self) -> list[str]:
        """Read every chunk, page or record once (decompress it, check it); return the problems.

        Damage inside is then in :attr:`problems` and the bag is not :attr:`complete`: what ``bag
        info`` reports (an index alone cannot tell).
        """
        for st in self._storages:
            st.verify()
        return list(self.problems)

    def messages(self, topics: Iterable[str] | str | None = None, *,
                 decode: Callable[[str], Callable[[bytes], object] | None] | None = None,
                 start_ns: int | None = None, end_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages of ``topics`` (all if None) in log-time order, as CDR.

        ``decode``: a function of a type name giving that type's deserialiser, or None if it
        cannot decode it (``ridecomfort_ros.messages.decoder``); each message's ``msg`` is
        then the decoded message (None where it cannot be, the first failure of a topic in
        :attr:`decode_errors`). Without it, ``msg`` is None. Ties keep file order.
        ``start_ns``/``end_ns`` bound the log time (inclusive).
        """
        if decode is True:       # type: ignore[comparison-overlap]  # an untyped caller's decode=True
            raise TypeError('decode takes a decoder (ridecomfort_ros.messages.decoder), not True')
        selection = self._select(topics)
        streams = [_tagged(st.messages(selection, start_ns, end_ns), i)
                   for i, st in enumerate(self._storages)]
        merged = streams[0] if len(streams) == 1 else heapq.merge(*streams, key=lambda x: (x[0], x[1]))
        failed: dict[str, int] = {}
        decoders: dict[str, Callable[[bytes], object] | None] = {}
        for log_time, i, pub, topic, data in merged:
            info = self.topics[topic]
            st = self._storages[i]
            if st.wire != 'cdr' and info.serialization_format == 'cdr':
                try:
                    raw = st.to_cdr(topic, data)
                except ValueError as e:
                    failed[topic] = failed.get(topic, 0) + 1
                    self.decode_errors[topic] = f'{failed[topic]} messages left out: {e}'
                    continue
            else:
                raw = bytes(data)
            msg = None
            if decode:
                if topic not in decoders:
                    decoders[topic] = decode(info.type) if info.serialization_format in ('cdr', '') else None
                msg = self._decoded(topic, decoders[topic], raw)
            yield BagMessage(topic, info.type, log_time, pub, raw, msg)

    def _decoded(self, topic: str, deserialize: Callable[[bytes], object] | None, data: bytes):
        """``deserialize(data)``; None (and a report) if it cannot be."""
        if deserialize is None:
            return None
        try:
            return deserialize(data)
        except Exception as e:
            if topic not in self.decode_errors:
                self.decode_errors[topic] = f'cannot deserialize as {self.topics[topic].type}: {first_line(e)}'
            return None

    # -- fast paths -------------------------------------------------------------------------
    def _native_batches(self, topics: Iterable[str] | str | None) -> Iterator[tuple[str, RawBatch]]:
        """``(wire, batch)`` per block of the chosen topics, payloads as the storage holds them."""
        selection = self._select(topics)
        for st in self._storages:
            for b in st.batches(selection):
                yield st.wire, b

    def raw_batches(self, topics: Iterable[str] | str | None = None) -> Iterator[RawBatch]:
        """Per block (chunk, page run) and topic, the CDR messages as arrays (file order, not sorted).

        ROS 1 messages are converted one by one.
        """
        selection = self._select(topics)
        for st in self._storages:
            for b in st.batches(selection):
                if st.wire == 'cdr':
                    yield b
                    continue
                if self.topics[b.topic].serialization_format != 'cdr':
                    continue
                payloads, keep = [], []
                for i, p in enumerate(b.payloads()):
                    try:
                        payloads.append(st.to_cdr(b.topic, p))
                        keep.append(i)
                    except ValueError as e:
                        self.decode_errors.setdefault(b.topic, f'messages left out: {e}')
                yield batch_of(b.topic, payloads, b.log_time_ns[keep], b.publish_time_ns[keep])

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

    def _topic(self, topic: str) -> TopicInfo:
        info = self.topics.get(topic)
        if info is None:
            known = ', '.join(self.topics) or 'none'
            raise TopicNotFoundError(f'topic {topic} is not in the bag (topics: {known})')
        return info


def _tagged(stream, i: int):
    for log_time, pub, topic, data in stream:
        yield log_time, i, pub, topic, data


def open_bag(path: str | os.PathLike, **kwargs) -> BagReader:
    """Shorthand for :class:`BagReader` (use as a context manager)."""
    return BagReader(path, **kwargs)

