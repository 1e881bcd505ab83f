"""The writer side of the bag recorder, without ROS: log times, undated messages, counters.

:class:`RecordingWriter` is the part of ``bag_recorder_node`` that turns the messages taken
from a subscription into bag records: the log time of each (``log_time`` receive, clock or
header), the messages that wait for a first date, write errors counted as dropped, the loss
counters of every topic (:mod:`ride_bag.loss`). The node (a mixin's host) takes from DDS and
owns the writer; ``docs/bag_format.md`` explains the log times.
"""

from __future__ import annotations

from collections.abc import Callable
import datetime
import os
import struct
from typing import Any

from ride_common.constants import NS_PER_S
from ride_common.timestamps import join_nanoseconds

from .loss import TopicLoss
from .writer import MIN_SPLIT_SIZE, BagWriter, WriteError

LOG_TIMES = ('receive', 'clock', 'header')
_STAMP = {0: struct.Struct('>iI'), 1: struct.Struct('<iI')}   # CDR big / little endian
_LENGTH = {0: struct.Struct('>I'), 1: struct.Struct('<I')}
#: header mode: messages kept until the first log time is known (latched ones before any stamp)
UNTIMED_LIMIT = 10_000
#: a stamp offset past any message: the compiled take loop then dates it with the fallback
NO_STAMP = 1 << 30


def custom_data(entries) -> dict[str, str]:
    """``KEY=VALUE`` entries as metadata.yaml ``custom_data`` (later keys win)."""
    out = {}
    for entry in entries or ():
        key, _, value = str(entry).partition('=')
        out[key.strip()] = value.strip()
    return out


def custom_data_problem(entries) -> str | None:
    """Return why ``entries`` are not ``KEY=VALUE`` custom_data entries, or None if they are."""
    for entry in entries or ():
        key, sep, _ = str(entry).partition('=')
        if not sep or not key.strip():
            return f'entries are KEY=VALUE, got {entry!r}'
    return None


def split_size_problem(value) -> str | None:
    """Return why ``value`` is not a split size in bytes (0 = off, else at least MIN_SPLIT_SIZE), or None."""
    if value and value < MIN_SPLIT_SIZE:
        return f'must be 0 (off) or >= {MIN_SPLIT_SIZE} bytes, got {value}'
    return None


def default_output() -> str:
    """Return the default output directory: ``bags/<UTC date and time>``."""
    return os.path.join('bags', datetime.datetime.now(datetime.timezone.utc)
                        .strftime('%Y_%m_%d-%H_%M_%S'))


def cdr_stamp_ns(data: bytes, offset: int = 4) -> int | None:
    """Return the time stamp (sec, nanosec) at ``offset`` of a CDR message in ns.

    Offset 4 = just after the encapsulation header (a type that starts with one,
    ``ridecomfort_ros.messages.starts_with_stamp``), 8 = in the first element of a leading sequence
    (``first_element_stamped``: after its length, which must be > 0). None if the encoding is not plain CDR, the
    message is too short or the stamp is negative.
    """
    if len(data) < offset + 8 or data[0] != 0 or data[1] not in _STAMP:
        return None
    if offset == 8 and _LENGTH[data[1]].unpack_from(data, 4)[0] == 0:
        return None
    sec, nanosec = _STAMP[data[1]].unpack_from(data, offset)
    if sec < 0 or nanosec >= NS_PER_S:
        return None
    return join_nanoseconds(sec, nanosec)


class TopicState:
    """What the recorder keeps per recorded topic."""

    __slots__ = ('name', 'subscription', 'stamped', 'stream', 'count', 'last_data',
                 'last_stamp', 'last_wall', 'active', 'stamp_at', 'received', 'lost', 'gaps',
                 'dropped', 'taker', 'is_clock')

    def __init__(self, name: str, stamped: bool, stream: bool, stamp_at: int | None = None):
        self.name, self.stamped, self.stream = name, stamped, stream
        #: CDR offset of the stamp that dates a message in header mode (None: none)
        self.stamp_at = stamp_at if stamp_at is not None else (4 if stamped else None)
        #: the node's RawSubscription (None until subscribed)
        self.subscription: Any = None
        self.count = 0            # messages handed to the writer
        self.last_data = b''      # the last message written (its stamp is read lazily)
        self.last_stamp: int | None = None
        self.last_wall = 0.0      # monotonic s of the last batch
        self.active = True        # has a publisher
        self.received = 0         # messages taken from DDS
        self.lost = 0             # DDS's message-lost total for the subscription
        self.gaps: int | None = None   # missing publisher sequence numbers (compiled take only)
        self.dropped = 0          # received, not written (before /clock, untimed limit)
        self.taker: Any = None    # the compiled take loop of the subscription (None: rclpy's)
        self.is_clock = False

    def loss(self, refused: int = 0) -> TopicLoss:
        """Return the topic's counters, ``refused`` messages (lost in a refused chunk) moved to dropped."""
        return TopicLoss(received=self.received, written=self.count - refused, lost=self.lost,
                         gaps=self.gaps, dropped=self.dropped + refused)


class RecordingWriter:
    """The recorder's writing (a mixin of the node).

    The host sets ``writer`` (a BagWriter), ``_log_time``, ``_sim_time``, ``_drain_limit``, ``_state`` (topic ->
    TopicState) and the counters of :meth:`_init_writing`, and gives ``get_clock()`` (the node clock, for sim
    time) and ``_warn_once``.
    """

    # set or given by the host (declared for the type checker; the host's definitions are the ones used)
    writer: BagWriter
    _log_time: str
    _sim_time: bool
    _drain_limit: int
    _state: dict[str, TopicState]
    get_clock: Callable[[], Any]
    _warn_once: Callable[[str, str], None]

    def _init_writing(self) -> None:
        #: messages taken from the subscriptions, and handed to the writer
        self.taken = 0
        self.received = 0
        #: messages received and not written, by reason; messages the file system refused
        self.drop_reasons = {'before_clock': 0, 'untimed_limit': 0, 'write_error': 0}
        self._refused: dict[str, int] = {}
        #: latest /clock seen (ns), for log_time clock/header
        self.latest_clock: int | None = None
        #: the latest log time written (ns) and, in header mode, messages waiting for a first one
        self._latest_log: int | None = None
        self._untimed: list = []

    def _take_records(self, state: TopicState) -> bool:
        """Take on the fast path: the compiled take loop writes straight into the open chunk.

        The compiled take loop writes the messages as MCAP records straight into the open chunk (log time =
        receive time, or the header stamp with the bag's latest time for an unstamped one); False where the
        log time needs the general path (sim time, /clock, log_time clock, undated messages waiting, a split
        bag).
        """
        taker = state.taker
        if taker is None or self._untimed or state.is_clock or self.writer.splits:
            return False
        fallback: int | None
        if self._log_time == 'receive' and not self._sim_time:
            stamp_at, fallback = -1, 0
        elif self._log_time == 'header':
            fallback = self.latest_clock if self.latest_clock is not None else self._latest_log
            if fallback is None:
                return False
            stamp_at = state.stamp_at if state.stamp_at is not None else NO_STAMP
        else:
            return False
        limit = self._drain_limit
        try:
            n, last, latest = self.writer.write_records(
                state.name, lambda cid, records, logs, offsets: taker.take_records(
                    limit, cid, records, logs, offsets, stamp_at, fallback))
        except WriteError as e:      # an earlier chunk's: nothing of this batch was taken
            self._write_failed(e)
            return True
        state.gaps = taker.gaps
        if n:
            state.received += n
            state.count += n
            self.taken += n
            self.received += n
            state.last_data = last
            if self._latest_log is None or latest > self._latest_log:
                self._latest_log = latest
        return True

    def _log_time_ns(self, state: TopicState, data: bytes, received: int) -> int | None:
        """Return the log time of a message (None: not to be written, no /clock yet)."""
        mode = self._log_time
        if state.is_clock:
            t = cdr_stamp_ns(data)
            if t is not None:
                self.latest_clock = t
        if mode == 'receive':
            if self._sim_time:
                t = self.get_clock().now().nanoseconds
                return t if t > 0 else None    # as rosbag2: nothing before the first /clock
            return received
        if mode == 'header' and state.stamp_at is not None:
            t = cdr_stamp_ns(data, state.stamp_at)
            if t is not None:
                return t
        if self.latest_clock is not None:
            return self.latest_clock
        # header mode, an unstamped message (a latched /tf_static, a String): the bag's time so
        # far; before anything dated it waits for the first (so no wall time enters the bag)
        return self._latest_log if mode == 'header' else None

    def _record_batch(self, state: TopicState, datas: list, received: list, source: list) -> None:
        """Write a batch of messages taken from one subscription, in order."""
        n = len(datas)
        if not n:
            return
        state.received += n
        self.taken += n
        if self._log_time == 'receive' and not self._sim_time:
            logs = received
        else:
            logs = [self._log_time_ns(state, d, r) for d, r in zip(datas, received)]
        if self._untimed or None in logs:
            self._record_one_by_one(state, datas, logs, received, source)
            return
        self._write_many(state, datas, logs, source)

    def _record_one_by_one(self, state: TopicState, datas, logs, received, source) -> None:
        """Record a batch that has undated messages one message at a time.

        Undated: in header mode before the first date, or before the first /clock. Those wait for the
        first date (header mode, up to UNTIMED_LIMIT) or are dropped (counted).
        """
        for data, log_time, t_recv, t_src in zip(datas, logs, received, source):
            if log_time is None:
                if self._log_time != 'header':
                    state.dropped += 1
                    self.drop_reasons['before_clock'] += 1
                elif len(self._untimed) < UNTIMED_LIMIT:
                    self._untimed.append((state, data, t_recv, t_src))
                else:
                    state.dropped += 1
                    self.drop_reasons['untimed_limit'] += 1
                continue
            if self._untimed:
                untimed, self._untimed = self._untimed, []
                for held, held_data, _, held_src in untimed:
                    self._write_many(held, [held_data], [log_time], [held_src])
            self._write_many(state, [data], [log_time], [t_src])

    def _write_many(self, state: TopicState, datas: list, logs: list, pubs: list) -> None:
        try:
            self.writer.write_many(state.name, datas, logs, pubs)
        except WriteError as e:
            self._write_failed(e)
        state.count += len(datas)
        state.last_data = datas[-1]
        self.received += len(datas)
        latest = max(logs)
        if self._latest_log is None or latest > self._latest_log:
            self._latest_log = latest

    def _write_failed(self, error: WriteError) -> None:
        """Count a chunk the file system refused (disk full, I/O error) and go on.

        Its messages are counted as dropped and the recording goes on (the file stays valid up to the chunk
        before).
        """
        for topic, n in error.lost.items():
            self._refused[topic] = self._refused.get(topic, 0) + n
            self.drop_reasons['write_error'] += n
        self._warn_once('write error', f'bag write failed ({error}); its messages are '
                                       'counted as dropped, recording goes on')

    def loss(self) -> dict[str, TopicLoss]:
        """Return the counters of every recorded topic (see :mod:`ride_bag.loss`)."""
        return {name: state.loss(self._refused.get(name, 0))
                for name, state in tuple(self._state.items())}   # a snapshot: topics come from another thread

    def _write_untimed(self) -> None:
        """At close: the messages never dated are written at their receive time."""
        for state, data, t_recv, t_src in self._untimed:
            self._write_many(state, [data], [t_recv], [t_src])
        self._untimed = []
