"""BagWriter: a rosbag2 bag (directory, ``<name>_N.mcap`` files, ``metadata.yaml`` v9).

Laid out as ``ros2 bag record -s mcap`` (Jazzy) writes it (see ``docs/bag_format.md``):

* ``<out>/`` is created and must not exist; files are ``<basename(out)>_0.mcap``,
  ``_1.mcap``, ... when splitting by size or duration;
* MCAP header profile ``ros2``; chunked (768 KiB by default), chunk compression off by
  default (``'zstd'``/``'lz4'`` optional); message indexes, chunk indexes, statistics,
  repeated schemas/channels, metadata index and summary offsets all written
  (:mod:`ride_bag.mcapwrite`);
* one ``ros2msg`` schema per type holding the concatenated definition, one ``cdr`` channel
  per topic with ``offered_qos_profiles`` (v9 YAML string) and ``topic_type_hash``;
* messages keep the raw CDR bytes, ``log_time`` = receive time, ``publish_time`` = source
  time (= log time when unknown), ``sequence`` = 0;
* a ``rosbag2`` metadata record after the header (initial state) and before the data end
  (final state), also at every split; ``metadata.yaml`` written at close via a temporary
  file and a rename.

Crash safety: a message is in the OS's hands (the page cache, which survives the process)
at most ``flush_period_s`` of wall time after :meth:`BagWriter.write` took it. The open chunk
is written out when it reaches ``chunk_size``, when a write finds the period of its oldest
message over, and by a deadline thread of the writer's own when no write comes (a busy or
stalled caller cannot hold it back: the thread needs only the GIL, for a few microseconds).
A killed process therefore loses at most the messages of the last period; everything before
is in complete chunks that :class:`ride_bag.reader.BagReader` reads from the unfinished file
and :func:`ride_bag.repair.repair_bag` rewrites as a complete bag.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
import threading
import time
from typing import Iterable

from . import definitions
from . import qos as qos_mod
from .errors import BagError, BagExistsError, WriteError
from .mcapwrite import COMPRESSIONS, MESSAGE_HEAD, McapWriter
from .metadata import INT64_MAX, BagMetadata, FileInformation, TopicMetadata

try:
    from importlib.metadata import version as _pkg_version
    _LIBRARY = f'ride_bag/{_pkg_version("ride_bag")}'
except Exception:   # pragma: no cover - metadata missing in odd installs
    _LIBRARY = 'ride_bag'

DEFAULT_CHUNK_SIZE = 768 * 1024          # the mcap C++ default rosbag2 uses
MIN_SPLIT_SIZE = 1024                    # rosbag2's minimum for the mcap storage
_MESSAGE_RECORD_OVERHEAD = MESSAGE_HEAD.size


@dataclasses.dataclass
class _Topic:
    name: str
    type: str
    offers: list[dict]
    type_hash: str
    encoding: str
    definition: str
    count: int = 0                       # messages in the files closed before the open one
    channel_id: int = 0


class BagWriter:
    """Write a rosbag2-compatible MCAP bag.

    >>> with BagWriter('bags/run1') as w:                       # doctest: +SKIP
    ...     w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
    ...     w.write('/vehicle/seat/imu', cdr_bytes, log_time_ns)

    :param output: bag directory to create (parents are created; an existing path is refused
        with :class:`BagExistsError`).
    :param chunk_size: uncompressed chunk size in bytes (rosbag2: 768 KiB).
    :param compression: ``''`` (default, as rosbag2), ``'zstd'`` or ``'lz4'`` chunk compression.
        It is not recorded as rosbag2 file/message compression in metadata.yaml.
    :param max_bag_size: split to a new file before a message once the file holds this many
        bytes (0 = off; at least 1024).
    :param max_bag_duration_ns: split once a message is more than this after the file's first
        message (0 = off).
    :param flush_period_s: hand every message to the OS at most this long (wall time) after it
        was written (0 = only when a chunk is full); see the module docstring.
    :param fsync: also ``os.fsync`` at each flush (survives power loss, costs I/O).
    :param custom_data: ``custom_data`` of metadata.yaml (str -> str).
    :param ros_distro: ``ros_distro`` of metadata.yaml.

    Thread-safe: writes, flushes and the deadline thread take one lock.
    """

    def __init__(self, output: str | os.PathLike, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 compression: str = '', max_bag_size: int = 0, max_bag_duration_ns: int = 0,
                 flush_period_s: float = 1.0, fsync: bool = False,
                 custom_data: dict | None = None, ros_distro: str = 'jazzy'):
        compression = '' if compression == 'none' else compression
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be '', 'zstd' or 'lz4', got {compression!r}")
        if chunk_size <= 0:
            raise ValueError('chunk_size must be > 0')
        if max_bag_size < 0 or 0 < max_bag_size < MIN_SPLIT_SIZE:
            raise ValueError(f'max_bag_size must be 0 (off) or >= {MIN_SPLIT_SIZE} bytes')
        if max_bag_duration_ns < 0:
            raise ValueError('max_bag_duration_ns must be >= 0')
        if flush_period_s < 0:
            raise ValueError('flush_period_s must be >= 0')
        self.path = Path(output).absolute()
        if os.path.lexists(self.path):
            raise BagExistsError(f'{self.path} already exists; a bag is never overwritten')
        self._chunk_size = int(chunk_size)
        self._compression = compression
        self._max_size = int(max_bag_size)
        self._max_duration = int(max_bag_duration_ns)
        self._split = bool(self._max_size or self._max_duration)
        self._flush_period = float(flush_period_s)
        self._fsync = bool(fsync)
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._meta = BagMetadata(custom_data=dict(custom_data) if custom_data else None,
                                 ros_distro=ros_distro)
        self._fd = -1
        self._mcap: McapWriter | None = None
        self._file_first: int | None = None      # smallest log time in the open file
        self._closed_files: list[FileInformation] = []
        self._lock = threading.Lock()
        self._wake = threading.Condition(self._lock)
        self._deadline: float | None = None       # monotonic s by which the open chunk goes out
        self._thread: threading.Thread | None = None
        self._errors: list[WriteError] = []        # the deadline thread's, not raised yet
        #: messages handed to the OS (in finished chunks), and how many flushes did it
        self.flushed_count = 0
        self.flushes = 0
        self._closed = False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.mkdir()
        except FileExistsError:
            raise BagExistsError(f'{self.path} already exists; a bag is never overwritten') from None
        self._open_file()

    # -- public API -------------------------------------------------------------------------
    @property
    def files(self) -> list[Path]:
        """The bag's files so far, in order."""
        return [self.path / p for p in self._meta.relative_file_paths]

    @property
    def closed(self) -> bool:
        """True once the bag is closed."""
        return self._closed

    @property
    def message_count(self) -> int:
        """Number of messages written so far (the open chunk's included)."""
        m = self._mcap
        open_file = m.message_count + m.pending if m is not None else 0
        return sum(f.message_count for f in self._closed_files) + open_file

    @property
    def metadata(self) -> BagMetadata:
        """The bag's metadata as it stands (final after :meth:`close`)."""
        with self._lock:
            self._update_meta()
            return self._meta

    @property
    def custom_data(self) -> dict:
        """A copy of the custom_data set so far."""
        return dict(self._meta.custom_data or {})

    def update_custom_data(self, values: dict) -> None:
        """Set ``custom_data`` keys (str -> str), keeping the others.

        They go into the final ``rosbag2`` record and metadata.yaml at close.
        """
        with self._lock:
            data = dict(self._meta.custom_data or {})
            data.update({str(k): str(v) for k, v in values.items()})
            self._meta.custom_data = data

    def has_topic(self, name: str) -> bool:
        """Return True if topic ``name`` has been added."""
        return name in self._topics

    def add_topic(self, name: str, type_name: str, *, offered_qos: Iterable[dict] = (),
                  type_hash: str | None = None,
                  definition: tuple[str, str] | None = None) -> None:
        """Register a topic (a channel; its type's schema once per type).

        :param offered_qos: the publishers' offers (dicts as in :mod:`ride_bag.qos`).
        :param type_hash: ``RIHS01_...``; default from the installed type description, or ``''``.
        :param definition: ``(encoding, text)`` of the schema; default from the installed
            interface files (``('', '')`` if the type is not installed).
        """
        self._check_open()
        type_name = definitions.normalize_type_name(type_name)
        if name in self._topics:
            if self._topics[name].type != type_name:
                raise BagError(f'topic {name} is already recorded as {self._topics[name].type}')
            return
        encoding, text = definition if definition is not None else \
            definitions.message_definition(type_name)
        if type_hash is None:
            type_hash = definitions.type_hash(type_name)
        topic = _Topic(name=name, type=type_name, offers=[qos_mod.normalize_offer(o) for o in offered_qos],
                       type_hash=type_hash or '', encoding=encoding, definition=text)
        with self._lock:
            self._topics[name] = topic
            self._register(topic)
            if self._flush_period and self._deadline is None:
                self._arm()      # the channel reaches the file even before a message does

    def write(self, topic: str, data: bytes, log_time_ns: int,
              publish_time_ns: int | None = None) -> None:
        """Append one serialised message (raw CDR bytes) received at ``log_time_ns``."""
        t = self._topics.get(topic)
        if t is None or self._closed:
            self._check_open()
            raise BagError(f'topic {topic} was not added')
        if log_time_ns < 0:
            raise ValueError('log_time_ns must be >= 0')
        with self._lock:
            self._raise_deferred()
            if self._split:
                self._maybe_split(log_time_ns)
            m = self._open_mcap()
            m.add_message(t.channel_id, log_time_ns, publish_time_ns or log_time_ns, data)
            self._after_write(m)

    def write_many(self, topic: str, datas, log_times, publish_times) -> None:
        """Append several messages of one topic (equal-length sequences; a publish time of 0 or None is the log time).

        :meth:`write` in a loop, at a fraction of its cost.
        """
        t = self._topics.get(topic)
        if t is None or self._closed:
            self._check_open()
            raise BagError(f'topic {topic} was not added')
        if not datas:
            return
        if min(log_times) < 0:
            raise ValueError('log_time_ns must be >= 0')
        publish_times = [p or lg for p, lg in zip(publish_times, log_times)]
        with self._lock:
            self._raise_deferred()
            if self._split:    # checked before each message, as rosbag2 does
                for data, log, pub in zip(datas, log_times, publish_times):
                    self._maybe_split(log)
                    m = self._open_mcap()     # a split opens the next file
                    m.add_message(t.channel_id, log, pub, data)
                    self._after_write(m)
                return
            m = self._open_mcap()
            m.add_messages(t.channel_id, datas, log_times, publish_times)
            self._after_write(m)

    @property
    def splits(self) -> bool:
        """True if the bag is split by size or duration (checked before each message)."""
        return self._split

    def write_records(self, topic: str, fill):
        """Let ``fill`` append Message records of ``topic`` straight into the open chunk.

        ``fill(channel_id, records, log_times, offsets)`` is the recorder's compiled take loop (see
        :meth:`McapWriter.extend`); returns what ``fill`` returns. Not for a split bag.
        """
        t = self._topics.get(topic)
        if t is None or self._closed:
            self._check_open()
            raise BagError(f'topic {topic} was not added')
        if self._split:
            raise BagError('write_records cannot split a bag before each message; use write_many')
        with self._lock:
            self._raise_deferred()
            m = self._open_mcap()
            result = m.extend(t.channel_id, fill)
            if result[0]:
                try:
                    self._after_write(m)
                except WriteError as e:      # raised by the next call, as the thread's are
                    self._errors.append(e)
            return result

    def add_metadata(self, name: str, data: dict) -> None:
        """Write an MCAP Metadata record (str -> str) in the data section, between chunks.

        The open chunk is written out first. It holds state that must survive a crash, such as the
        recorder's loss counters.
        """
        self._check_open()
        with self._lock:
            self._raise_deferred()
            self._flush_locked()         # the open chunk first (its own error, its messages)
            try:
                self._open_mcap().add_metadata(name, {str(k): str(v) for k, v in data.items()})
            except OSError as e:
                raise WriteError(f'{self.path.name}: a metadata record could not be written '
                                 f'({e.strerror or e})', {}) from None
            self._flushed()

    def split(self) -> None:
        """Close the open file and go on in the next one (``_1.mcap``, ...).

        This is what a size or duration split does.
        """
        self._check_open()
        with self._lock:
            self._raise_deferred()
            self._flush_locked()
            self._close_file()
            self._open_file()

    def poll(self) -> None:
        """Flush if the open chunk's deadline has passed (the deadline thread does this too)."""
        with self._lock:
            if not self._closed and self._deadline is not None and \
                    time.monotonic() >= self._deadline:
                self._flush_locked()

    def flush(self) -> None:
        """Finish the open chunk and hand everything written so far to the OS."""
        with self._lock:
            if not self._closed:
                self._flush_locked()
                self._raise_deferred()

    def close(self) -> None:
        """Finish the file (final metadata record, summary, footer) and write metadata.yaml."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._wake.notify_all()
            thread = self._thread
        if thread is not None:
            thread.join()
        with self._lock:
            try:
                self._flush_locked()
            finally:
                self._close_file()
                self._update_meta()
                self._meta.write(self.path)
                self._raise_deferred()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- internals (the lock held) ----------------------------------------------------------
    def _check_open(self):
        if self._closed:
            raise BagError(f'bag {self.path} is closed')

    def _after_write(self, m: McapWriter) -> None:
        if m.pending_bytes >= self._chunk_size:
            self._flush_locked()
        elif self._flush_period:
            if self._deadline is None:
                self._arm()
            elif time.monotonic() >= self._deadline:
                self._flush_locked()

    def _arm(self) -> None:
        """Start the open chunk's flush period (the deadline thread started on first use)."""
        self._deadline = time.monotonic() + self._flush_period
        if self._thread is None:
            self._thread = threading.Thread(target=self._deadline_loop, daemon=True,
                                            name=f'flush {self.path.name}')
            self._thread.start()
        else:
            self._wake.notify()

    def _deadline_loop(self) -> None:
        """Run the deadline thread: write the open chunk out when it is due.

        It writes the open chunk out when its oldest message is ``flush_period`` old, whether or not more
        writes come.
        """
        with self._lock:
            while not self._closed:
                if self._deadline is None:
                    self._wake.wait()
                    continue
                delay = self._deadline - time.monotonic()
                if delay > 0:
                    self._wake.wait(delay)
                else:
                    self._flush_locked()

    def _open_mcap(self) -> McapWriter:
        """Return the open file's MCAP writer (there is one from the constructor until :meth:`close`)."""
        m = self._mcap
        if m is None:
            raise BagError(f'{self.path.name}: the bag is closed')
        return m

    def _flush_locked(self) -> None:
        try:
            self._open_mcap().finish_chunk()
            if self._fsync:
                os.fsync(self._fd)
        except OSError as e:       # ChunkWriteError: the chunk is cut off; fsync: written, unsynced
            self._flushed()
            lost = getattr(e, 'lost', {})
            by_id = {t.channel_id: t.name for t in self._topics.values()}
            error = WriteError(f'{self.path.name}: a chunk could not be written ({e}); '
                               f'{sum(lost.values())} messages lost',
                               {by_id.get(cid, str(cid)): n for cid, n in lost.items()})
            if threading.current_thread() is self._thread:
                self._errors.append(error)       # raised by the next call of the writer's user
                return
            raise error from None
        self._flushed()

    def _raise_deferred(self) -> None:
        """Raise to the writer's user what the deadline thread could not write (a chunk)."""
        if self._errors:
            errors, self._errors = self._errors, []
            lost: dict[str, int] = {}
            for e in errors:
                for topic, n in e.lost.items():
                    lost[topic] = lost.get(topic, 0) + n
            raise WriteError(str(errors[-1]) if len(errors) == 1 else
                             f'{len(errors)} chunks could not be written, the last: {errors[-1]}',
                             lost)

    def _flushed(self) -> None:
        self._deadline = None
        self.flushed_count = self.message_count
        self.flushes += 1

    def _maybe_split(self, log_time_ns: int) -> None:
        m = self._open_mcap()
        if m.message_count + m.pending:
            if (self._max_size and m.position + m.pending_bytes >= self._max_size) or \
                    (self._max_duration and self._file_first is not None
                     and log_time_ns - self._file_first > self._max_duration):
                self._close_file()
                self._open_file()
        if self._max_duration and (self._file_first is None or log_time_ns < self._file_first):
            self._file_first = log_time_ns

    def _file_information(self) -> FileInformation:
        """Return the open file's entry of metadata.yaml, from its chunks and the open one."""
        m = self._open_mcap()
        info = FileInformation(path=self._meta.relative_file_paths[-1])
        lo, hi = m.start_ns, m.end_ns
        span = m.pending_span()
        if span is not None:
            lo = span[0] if lo is None else min(lo, span[0])
            hi = span[1] if hi is None else max(hi, span[1])
        info.message_count = m.message_count + m.pending
        if lo is not None and hi is not None:
            info.starting_time_ns, info.duration_ns = lo, hi - lo
        return info

    def _topic_counts(self) -> dict[int, int]:
        m = self._open_mcap()
        counts = dict(m.channel_counts)
        for cid, n in m.pending_counts().items():
            counts[cid] = counts.get(cid, 0) + n
        return counts

    def _update_meta(self) -> None:
        meta = self._meta
        files = list(self._closed_files)
        counts = {}
        if self._mcap is not None:
            files.append(self._file_information())
            counts = self._topic_counts()
        meta.files = files
        meta.message_count = sum(f.message_count for f in files)
        timed = [f for f in files if f.message_count]
        if timed:
            meta.starting_time_ns = min(f.starting_time_ns for f in timed)
            meta.duration_ns = max(f.starting_time_ns + f.duration_ns for f in timed) - \
                meta.starting_time_ns
        else:
            meta.starting_time_ns, meta.duration_ns = INT64_MAX, 0
        meta.topics = [
            TopicMetadata(name=t.name, type=t.type, serialization_format='cdr',
                          offered_qos_profiles=list(t.offers), type_description_hash=t.type_hash,
                          message_count=t.count + counts.get(t.channel_id, 0))
            for t in self._topics.values()]

    def _register(self, t: _Topic) -> None:
        m = self._open_mcap()
        schema_id = self._schema_ids.get(t.type)
        if schema_id is None:
            schema_id = m.add_schema(t.type, t.encoding, t.definition.encode('utf-8'))
            self._schema_ids[t.type] = schema_id
        t.channel_id = m.add_channel(
            t.name, 'cdr', schema_id,
            {'offered_qos_profiles': qos_mod.dump_offers(t.offers), 'topic_type_hash': t.type_hash})

    def _open_file(self) -> None:
        index = len(self._meta.relative_file_paths)
        name = f'{self.path.name}_{index}.mcap'
        self._fd = os.open(self.path / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        m = self._mcap = McapWriter(self._fd, profile='ros2', library=_LIBRARY,
                                    compression=self._compression)
        self._meta.relative_file_paths.append(name)
        self._file_first = None
        self._update_meta()
        if index == 0:   # rosbag2's initial state: no topics, no messages
            initial = dataclasses.replace(self._meta, topics=[], files=[
                FileInformation(path=name)])
            m.add_metadata('rosbag2', {'serialized_metadata': initial.serialized()})
        else:
            m.add_metadata('rosbag2', {'serialized_metadata': self._meta.serialized()})
        self._schema_ids = {}
        for t in self._topics.values():
            self._register(t)
        m.finish_chunk()
        self._flushed()

    def _close_file(self) -> None:
        m = self._open_mcap()
        m.finish_chunk()
        self._update_meta()
        m.add_metadata('rosbag2', {'serialized_metadata': self._meta.serialized()})
        m.finish()
        if self._fsync:
            os.fsync(self._fd)
        os.close(self._fd)
        self._closed_files.append(self._file_information())
        counts = self._topic_counts()
        for t in self._topics.values():
            t.count += counts.get(t.channel_id, 0)
        self._mcap = None
        self._fd = -1
        self._flushed()
