"""bag_recorder_node: record the suite's topics to a rosbag2-compatible MCAP bag, losing nothing
once a topic has delivered its first message.

Parameters (table :data:`PARAMETERS`; checked at start-up and on every change):

* ``output`` - bag directory to create (default ``bags/<UTC timestamp>`` under the working
  directory). An existing path is refused: one line, exit status 2.
* ``topics`` - topic names to record; empty = every topic it discovers whose name is under
  one of ``topic_prefixes``, re-checked every ``discovery_period`` s while recording.
* ``topic_prefixes`` - default ``road/``, ``vehicle/``, ``comfort/``,
  ``suspension_optimizer/``, ``/clock``, ``/tf``, ``/tf_static``, ``/diagnostics`` (an entry
  matches that name and names below it; relative entries are resolved in the recorder's
  namespace, so ``__ns:=/car1`` records ``/car1/vehicle/...``, as ``topics`` entries are).
* ``include_hidden_topics`` - also record hidden topics under the prefixes (names with a part
  starting with ``_``, such as an action's ``_action/status``); off, as in ``ros2 bag record``.
* ``max_bag_size`` (bytes), ``max_bag_duration`` (s) - split into ``_1.mcap``, ... (0 = off).
* ``compression`` - ``''`` (off, as rosbag2), ``'zstd'`` or ``'lz4'`` chunk compression.
* ``chunk_size`` (bytes), ``flush_period`` (s) - the open chunk is written out when full and
  at least every ``flush_period``, so SIGKILL loses at most that much.
* ``queue_depth`` - subscription history depth (default 10000, see below).
* ``log_time`` - what a message's MCAP ``log_time`` is: ``receive`` (default, rosbag2's: the rmw
  receive time; under ``use_sim_time`` the node clock, nothing written before the first
  /clock), ``clock`` (the latest /clock received; nothing written before the first) or
  ``header`` (the message's header stamp if its type starts with one, the first element's for a
  list of stamped messages such as tf2_msgs/TFMessage, else the latest /clock, else the latest
  log time written; messages before any of these wait for the first), so that a fast-mode
  bag's time is ride time throughout.
* ``custom_data`` - ``KEY=VALUE`` entries recorded into metadata.yaml ``custom_data`` (e.g.
  ``vehicle_id=car7``, which ``ridecomfort fleet health`` reads), as ``ros2 bag record
  --custom-data``.
* ``drain_limit`` - most messages taken per callback; ``progress_period`` - the throttle of the
  progress reports (s); ``progress_topics`` - the topics progress is computed over (empty = every
  recorded stream topic); ``progress_stale_s`` - a stream topic silent this long (wall time)
  no longer holds progress back (0 = never).

Like ``ros2 bag record``: raw subscriptions (the CDR bytes are stored as received), QoS
adapted to the publishers' offers (reliable only if all offer reliable, transient local only
if all offer it), the offers stored as channel QoS metadata, ``publish_time`` = source time.
SIGINT/SIGTERM close the bag properly. Every timer (discovery, flush, progress) runs on the
steady clock, so under ``use_sim_time`` a recorder waiting for /clock still discovers the topics
that will bring it.

Zero loss, and why it holds
---------------------------
A raw callback takes its message and then up to ``drain_limit`` more already queued on the same
subscription (:func:`ridecomfort_ros.queued.take_queued`): one executor round trip per burst,
yet no topic can keep the executor from the others for more than one bounded batch. After each
batch the recorder reports its *progress* on ``~/progress`` (std_msgs/Header, latched
``PROGRESS_QOS``, as ``/bag_recorder/progress``; :mod:`ridecomfort_ros.contract`):
``header.stamp`` = the minimum, over its *stream* topics that have delivered at least one
message (and are neither stale nor without publisher), of the header stamp of the last message
written. A stream topic is a volatile topic whose type starts with a time stamp (first field a
``std_msgs/Header`` or a ``builtin_interfaces/Time``, e.g. Imu, JointState, Path,
DiagnosticArray, Clock); the stamp is read straight from the CDR bytes (sec, nanosec at bytes
4..12, after the 4-byte encapsulation header). A stream's first report goes out right after
its first message is written; later ones at most every ``progress_period`` (and by a timer when
messages stop).

The road node (fast mode) publishes a block of ride time only while it stays at most
``max_lead_s`` (and ``max_lead_samples``) ahead of the slowest consumer (one that has not
reported in this ride holds it at the lead from the start, up to its ``report_timeout_s``). Every stream
of the graph carries ride-time stamps, and a recorded topic's messages are written in the order
they were published, so when the recorder has reported progress P, every message of a recorded
stream not yet written has a stamp in (P, P + lead + one block]: its backlog (published, not yet
written) is at most ``rate x (max_lead_s + block)`` messages, and at most
``max_lead_samples + block_size`` samples per sample stream - whatever the speed of the producer
or of this machine. That backlog must fit the subscription queue, which is
``min(queue_depth, 5000)`` here: Fast DDS 2.14 caps a reader's history at 5000 samples (its
default ``max_samples``) whatever the depth, and a reader with a depth above 5000 (like KEEP_ALL)
*refuses* samples when full instead of dropping the oldest (see the player's docstring for the
measurements). Measured with both: KEEP_ALL and KEEP_LAST 10000 behave alike (same cap, same
refusal), so ``queue_depth`` stays (default 10000: a full queue refuses, so a KEEP_ALL publisher
such as the bag player waits instead of losing; a depth <= 5000 drops the oldest). A
publisher's own history matters only for repairs: a sample is queued on arrival, whether or not
the recorder has taken it, so while the queue has room a resend is needed only for what the
transport dropped, and that comes from the publisher's last ``depth`` samples. So with the
suite's 1 kHz streams and a lead of 2 s (2000 samples + one block), the backlog stays below half
the queue. Joining a producer that runs unpaced (nothing reported yet), the backlog is what it
publishes until it sees the first report, which goes out right after the first message: measured
flat out (~15000 samples/s) with two busy loops beside, at most ~1500 samples.

Before a topic's first message is taken nothing is promised (the publishers may have run for
long); from it on, every message is written. With ``log_time: receive`` under ``use_sim_time``
(or ``clock``) messages before the first /clock are not written (they precede the first
recorded message).
"""

from __future__ import annotations

import datetime
import math
import os
import struct
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from ridecomfort_ros import contract
from ridecomfort_ros.parameters import (NodeParameter, check_changes, check_startup,
                                        declare_parameters, string_list, values)
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.runtime import run
from std_msgs.msg import Header

from . import qos as qos_mod
from .reader import message_class
from .writer import DEFAULT_CHUNK_SIZE, MIN_SPLIT_SIZE, BagWriter

DEFAULT_PREFIXES = list(contract.RECORDED_PREFIXES)
LOG_TIMES = ('receive', 'clock', 'header')
NS_PER_S = 1_000_000_000
_STAMP = {0: struct.Struct('>iI'), 1: struct.Struct('<iI')}   # CDR big / little endian
_LENGTH = {0: struct.Struct('>I'), 1: struct.Struct('<I')}
#: header mode: messages kept until the first log time is known (latched ones before any stamp)
UNTIMED_LIMIT = 10_000


def custom_data(entries) -> dict[str, str]:
    """``KEY=VALUE`` entries as metadata.yaml ``custom_data`` (later keys win)."""
    out = {}
    for entry in entries or ():
        key, _, value = str(entry).partition('=')
        out[key.strip()] = value.strip()
    return out


def _custom_data_entries(entries) -> str | None:
    for entry in entries or ():
        key, sep, _ = str(entry).partition('=')
        if not sep or not key.strip():
            return f'entries are KEY=VALUE, got {entry!r}'
    return None


def _split_size(value) -> str | None:
    if value and value < MIN_SPLIT_SIZE:
        return f'must be 0 (off) or >= {MIN_SPLIT_SIZE} bytes, got {value}'
    return None


PARAMETERS = (
    NodeParameter('output', '', 'bag directory to create (must not exist); '
                  'default bags/<UTC time>', read_only=True),
    NodeParameter('topics', Parameter.Type.STRING_ARRAY,
                  'topics to record; empty = all discovered under topic_prefixes', read_only=True),
    NodeParameter('topic_prefixes', DEFAULT_PREFIXES,
                  'namespaces/topics recorded when topics is empty', read_only=True),
    NodeParameter('include_hidden_topics', False, 'also record hidden topics (a name part starting '
                  'with _, e.g. actions\' _action/feedback) found under topic_prefixes, as '
                  'ros2 bag record --include-hidden-topics', read_only=True),
    NodeParameter('max_bag_size', 0, 'split the bag when a file reaches this size (0 = off)',
                  unit='bytes', minimum=0, read_only=True, check=_split_size),
    NodeParameter('max_bag_duration', 0.0, 'split the bag when a file spans this long (0 = off)',
                  unit='s', minimum=0.0, maximum=1e9, read_only=True),
    NodeParameter('compression', '', 'chunk compression', choices=('', 'zstd', 'lz4', 'none'),
                  read_only=True),
    NodeParameter('chunk_size', DEFAULT_CHUNK_SIZE, 'uncompressed MCAP chunk size',
                  unit='bytes', minimum=1024, maximum=1 << 30, read_only=True),
    NodeParameter('flush_period', 1.0, 'write the open chunk out at least this often '
                  '(0 = only when full)', unit='s', minimum=0.0, maximum=3600.0, read_only=True),
    NodeParameter('queue_depth', 10000, 'history depth of the recording subscriptions '
                  '(Fast DDS holds at most 5000)', minimum=1, maximum=1_000_000, read_only=True),
    NodeParameter('discovery_period', 0.5, 'how often new topics are looked for (steady clock)',
                  unit='s', minimum=0.05, maximum=60.0, read_only=True),
    NodeParameter('log_time', 'receive', 'MCAP log time of a message', choices=LOG_TIMES,
                  read_only=True),
    NodeParameter('custom_data', Parameter.Type.STRING_ARRAY,
                  'KEY=VALUE entries recorded into metadata.yaml custom_data (e.g. vehicle_id=car7)',
                  read_only=True, check=_custom_data_entries),
    NodeParameter('drain_limit', 500, 'most messages taken per callback', minimum=1,
                  maximum=100_000),
    NodeParameter('progress_period', 0.01, 'report progress on ~/progress at most this often',
                  unit='s', minimum=0.001, maximum=10.0),
    NodeParameter('progress_topics', Parameter.Type.STRING_ARRAY,
                  'topics progress is computed over; empty = every recorded stream topic'),
    NodeParameter('progress_stale_s', 2.0, 'a stream topic silent this long (wall time) no '
                  'longer holds progress back (0 = never)', unit='s', minimum=0.0,
                  maximum=3600.0),
)


def default_output() -> str:
    return os.path.join('bags', datetime.datetime.now(datetime.timezone.utc)
                        .strftime('%Y_%m_%d-%H_%M_%S'))


def matches(topic: str, prefixes) -> bool:
    """True if ``topic`` is one of ``prefixes`` or below one (``/a/``, ``/a`` match ``/a/b``)."""
    for p in prefixes:
        if not p:
            continue
        base = p.rstrip('/')
        if topic == base or topic.startswith(base + '/'):
            return True
    return False


def is_hidden(topic: str) -> bool:
    """True for a hidden topic (rcl's rule: a name part starts with ``_``), which
    ``ros2 bag record`` leaves out unless asked."""
    return any(part.startswith('_') for part in topic.split('/'))


def starts_with_stamp(cls) -> bool:
    """True if a message class's CDR starts with a builtin_interfaces/Time: its first field is a
    Time, or a message (not a sequence) whose first field is, recursively (std_msgs/Header)."""
    from rosidl_parser.definition import NamespacedType
    for _ in range(8):
        slots = getattr(cls, 'SLOT_TYPES', ())
        if not slots or not isinstance(slots[0], NamespacedType):
            return False
        first = slots[0]
        if tuple(first.namespaces) == ('builtin_interfaces', 'msg') and first.name == 'Time':
            return True
        cls = message_class('/'.join((*first.namespaces, first.name)))
        if cls is None:
            return False
    return False


def cdr_stamp_ns(data: bytes, offset: int = 4) -> int | None:
    """The time stamp (sec, nanosec) at ``offset`` of a CDR message in ns: 4 = just after the
    encapsulation header (:func:`starts_with_stamp`), 8 = in the first element of a leading
    sequence (:func:`first_element_stamped`: after its length, which must be > 0). None if the
    encoding is not plain CDR, the message is too short or the stamp is negative."""
    if len(data) < offset + 8 or data[0] != 0 or data[1] not in _STAMP:
        return None
    if offset == 8 and _LENGTH[data[1]].unpack_from(data, 4)[0] == 0:
        return None
    sec, nanosec = _STAMP[data[1]].unpack_from(data, offset)
    if sec < 0 or nanosec >= NS_PER_S:
        return None
    return sec * NS_PER_S + nanosec


def first_element_stamped(cls) -> bool:
    """True if a message's first field is a sequence of messages that start with a stamp
    (tf2_msgs/TFMessage: its transforms' headers), whose first element's stamp then dates it."""
    from rosidl_parser.definition import AbstractSequence, NamespacedType
    slots = getattr(cls, 'SLOT_TYPES', ())
    if not slots or not isinstance(slots[0], AbstractSequence) or \
            not isinstance(slots[0].value_type, NamespacedType):
        return False
    element = message_class('/'.join((*slots[0].value_type.namespaces, slots[0].value_type.name)))
    return element is not None and starts_with_stamp(element)


class _Topic:
    """What the recorder keeps per recorded topic."""

    __slots__ = ('name', 'subscription', 'stamped', 'stream', 'count', 'last_data',
                 'last_stamp', 'last_wall', 'active', 'stamp_at')

    def __init__(self, name: str, stamped: bool, stream: bool, stamp_at: int | None = None):
        self.name, self.stamped, self.stream = name, stamped, stream
        #: CDR offset of the stamp that dates a message in header mode (None: none)
        self.stamp_at = stamp_at if stamp_at is not None else (4 if stamped else None)
        self.subscription = None
        self.count = 0            # messages written
        self.last_data = b''      # the last message written (its stamp is read lazily)
        self.last_stamp: int | None = None
        self.last_wall = 0.0      # monotonic s of the last batch
        self.active = True        # has a publisher


class BagRecorder(Node):
    """Subscribes (raw) to the chosen topics, writes every message to a BagWriter and reports
    its progress for the pacing of the graph."""

    def __init__(self, **kwargs):
        super().__init__('bag_recorder', **kwargs)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        p = values(self, PARAMETERS)
        output = p['output'] or default_output()
        self._topics = [self._resolve(t) for t in string_list(self, 'topics') if t]
        self._hidden = p['include_hidden_topics']
        self._prefixes = [self._resolve(p) for p in string_list(self, 'topic_prefixes') if p]
        self._depth = p['queue_depth']
        self._log_time = p['log_time']
        self._drain_limit = p['drain_limit']
        self._progress_period = p['progress_period']
        self._progress_topics = {self._resolve(t) for t in string_list(self, 'progress_topics') if t}
        self._stale_s = p['progress_stale_s']
        self._sim_time = self.get_parameter('use_sim_time').value
        self._progress_pub = self.create_publisher(Header, contract.PROGRESS,
                                                   contract.PROGRESS_QOS)
        self._own_topics = {self._progress_pub.topic_name}
        self.writer = BagWriter(
            output, chunk_size=p['chunk_size'], compression=p['compression'],
            max_bag_size=p['max_bag_size'],
            max_bag_duration_ns=int(p['max_bag_duration'] * 1e9),
            flush_period_s=p['flush_period'],
            custom_data=custom_data(string_list(self, 'custom_data')) or None)
        self._state: dict[str, _Topic] = {}
        self._subscriptions_by_topic = {}
        self._warned: set[str] = set()
        #: messages taken from the subscriptions, and written (= received)
        self.taken = 0
        self.received = 0
        #: latest /clock seen (ns), for log_time clock/header
        self.latest_clock: int | None = None
        #: the latest log time written (ns) and, in header mode, messages waiting for a first one
        self._latest_log: int | None = None
        self._untimed: list = []
        #: the last progress reported (ns) and when (monotonic s)
        self.progress_ns: int | None = None
        self._progress_sent_at = -math.inf
        self._clock_sub = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f'Recording to {self.writer.path} (log time: {self._log_time})')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discover()
        self.create_timer(p['discovery_period'], self._discover, clock=steady)
        if p['flush_period'] > 0:
            self.create_timer(min(p['flush_period'], 1.0) / 2, self.writer.poll, clock=steady)
        self._progress_timer = self.create_timer(self._progress_period, self._report_progress,
                                                 clock=steady)

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, params):
        result = check_changes(PARAMETERS, params)
        if result.successful:
            for param in params:
                if param.name == 'drain_limit':
                    self._drain_limit = param.value
                elif param.name == 'progress_period':
                    self._progress_period = param.value
                    self._progress_timer.timer_period_ns = int(param.value * NS_PER_S)
                elif param.name == 'progress_topics':
                    self._progress_topics = {self._resolve(t) for t in (param.value or []) if t}
                elif param.name == 'progress_stale_s':
                    self._stale_s = param.value
        return result

    # -- discovery --------------------------------------------------------------------------
    def _resolve(self, name: str) -> str:
        """A topic name or prefix fully qualified in this node's namespace (a trailing ``/``
        kept: ``vehicle/`` -> ``/car1/vehicle/``)."""
        base = name.rstrip('/')
        return self.resolve_topic_name(base) + name[len(base):] if base else name

    def _wanted(self, topic: str) -> bool:
        if topic in self._own_topics:
            return False
        if self._topics:
            return topic in self._topics
        return matches(topic, self._prefixes) and (self._hidden or not is_hidden(topic))

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def _discover(self) -> None:
        try:
            self._discover_topics()
        except _rclpy.RCLError:
            if self.context.ok():
                raise
            # the context was shut down (SIGINT/SIGTERM) while the graph was being queried

    def _discover_topics(self) -> None:
        for state in self._state.values():
            state.active = self.count_publishers(state.name) > 0
        new = []
        for topic, types in self.get_topic_names_and_types():
            if topic in self._state or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue   # only subscribers so far: wait for a publisher and its QoS
            type_name = types[0]
            if len(types) > 1:
                self._warn_once(topic, f'{topic} has several types {types}; recording {type_name}')
            cls = message_class(type_name)
            if cls is None:
                self._warn_once(topic, f'cannot record {topic}: type {type_name} is not installed')
                continue
            offers = [qos_mod.offer_from_profile(p.qos_profile) for p in publishers
                      if p.topic_type == type_name]
            hashes = {str(p.topic_type_hash) for p in publishers if p.topic_type == type_name}
            hashes.discard('INVALID')
            self.writer.add_topic(topic, type_name, offered_qos=offers,
                                  type_hash=hashes.pop() if len(hashes) == 1 else None)
            qos = qos_mod.adapt_request_to_offers(offers, self._depth)
            stamped = starts_with_stamp(cls)
            latched = qos.durability.short_key == 'transient_local'
            stamp_at = 8 if not stamped and first_element_stamped(cls) else None
            new.append((_Topic(topic, stamped, stamped and not latched, stamp_at), cls, qos, type_name))
        # the slow part (type support, schemas) is done: subscribe to all at once, so that the
        # first messages are taken (and progress reported) as soon as this callback returns
        for state, cls, qos, _ in new:
            self._state[state.name] = state
            state.subscription = self.create_subscription(
                cls, state.name, self._callback_for(state), qos, raw=True)
            self._subscriptions_by_topic[state.name] = state.subscription
        for state, _, qos, type_name in new:
            self.get_logger().info(
                f'Subscribed to {state.name} ({type_name}, {qos.reliability.short_key}, '
                f'{qos.durability.short_key}{", stream" if state.stream else ""})')
        if self._log_time != 'receive' and self._clock_sub is None and \
                contract.CLOCK not in self._state:
            # /clock is needed for the log time but not recorded: follow it anyway
            self._clock_sub = self.create_subscription(
                ClockMsg, contract.CLOCK, self._on_clock,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)

    # -- recording --------------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        t = cdr_stamp_ns(data)
        if t is not None:
            self.latest_clock = t

    def _callback_for(self, state: _Topic):
        is_clock = state.name == contract.CLOCK

        def callback(data: bytes, info: dict) -> None:
            self._record(state, data, info, is_clock)
            if state.stream and state.last_stamp is None and state.count:
                # a stream's first message: report at once (before draining the rest), so that
                # a producer that ran unpaced until now is held back as early as possible
                state.last_stamp = cdr_stamp_ns(state.last_data)
                state.last_wall = time.monotonic()
                self._report_progress()
            for data, info in take_queued(state.subscription, self._drain_limit - 1):
                self._record(state, data, info, is_clock)
            state.last_wall = time.monotonic()
            if state.count and state.stream:
                state.last_stamp = cdr_stamp_ns(state.last_data)
                if state.last_wall - self._progress_sent_at >= self._progress_period:
                    self._report_progress()
        return callback

    def _log_time_ns(self, state: _Topic, data: bytes, info: dict, is_clock: bool) -> int | None:
        """The log time of a message (None: not to be written, no /clock yet)."""
        mode = self._log_time
        if is_clock:
            t = cdr_stamp_ns(data)
            if t is not None:
                self.latest_clock = t
        if mode == 'receive':
            if self._sim_time:
                t = self.get_clock().now().nanoseconds
                return t if t > 0 else None    # as rosbag2: nothing before the first /clock
            return info['received_timestamp']
        if mode == 'header' and state.stamp_at is not None:
            t = cdr_stamp_ns(data, state.stamp_at)
            if t is not None:
                return t
        if self.latest_clock is not None:
            return self.latest_clock
        # header mode, an unstamped message (a latched /tf_static, a String): the bag's time so
        # far; before anything dated it waits for the first (so no wall time enters the bag)
        return self._latest_log if mode == 'header' else None

    def _record(self, state: _Topic, data: bytes, info: dict, is_clock: bool) -> None:
        self.taken += 1
        log_time = self._log_time_ns(state, data, info, is_clock)
        if log_time is None:
            if self._log_time == 'header' and len(self._untimed) < UNTIMED_LIMIT:
                self._untimed.append((state, data, info))
            return
        if self._untimed:
            untimed, self._untimed = self._untimed, []
            for held, held_data, held_info in untimed:
                self._write(held, held_data, held_info, log_time)
        self._write(state, data, info, log_time)

    def _write(self, state: _Topic, data: bytes, info: dict, log_time: int) -> None:
        self.writer.write(state.name, data, log_time, info.get('source_timestamp') or log_time)
        self._latest_log = log_time if self._latest_log is None else max(self._latest_log, log_time)
        state.count += 1
        state.last_data = data
        self.received += 1

    def on_message(self, topic: str, data: bytes, info: dict) -> None:
        """Write one message of a recorded topic (as its subscription's callback does)."""
        state = self._state[topic]
        self._record(state, data, info, topic == contract.CLOCK)

    # -- progress ---------------------------------------------------------------------------
    def progress(self) -> int | None:
        """Ride time (ns) up to which every stream topic that has delivered has been written:
        the minimum of their last stamps (None before the first)."""
        now = time.monotonic()
        stamps = [s.last_stamp for s in self._state.values()
                  if s.stream and s.last_stamp is not None and s.active
                  and (not self._progress_topics or s.name in self._progress_topics)
                  and not (self._stale_s and now - s.last_wall > self._stale_s)]
        return min(stamps) if stamps else None

    def _report_progress(self) -> None:
        t = self.progress()
        if t is None or t == self.progress_ns:
            return
        msg = Header()
        msg.stamp.sec, msg.stamp.nanosec = divmod(t, NS_PER_S)
        try:
            self._progress_pub.publish(msg)
        except _rclpy.RCLError:
            if self.context.ok():
                raise
            return
        self.progress_ns = t
        self._progress_sent_at = time.monotonic()

    # -- closing ----------------------------------------------------------------------------
    def close(self) -> None:
        """Close the bag (final metadata record, summary, metadata.yaml). Idempotent."""
        if not self.writer.closed:
            for state, data, info in self._untimed:     # nothing ever dated them: receive time
                self._write(state, data, info, info['received_timestamp'])
            self._untimed = []
            self.writer.close()
            # after SIGINT/SIGTERM the context is gone: log to the console only (no rosout)
            logger = self.get_logger() if self.context.ok() else \
                rclpy.logging.get_logger('bag_recorder.close')
            logger.info(
                f'Bag closed: {self.writer.path} ({self.writer.message_count} messages, '
                f'{len(self._state)} topics)')

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    # the bag is closed before the node's DDS teardown; the watchdog leaves its closing room
    run(BagRecorder, 'bag_recorder', args, teardown_timeout_s=60.0)


if __name__ == '__main__':
    main()
