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
  when its oldest message is ``flush_period`` old (wall time; checked on every write and by
  the writer's deadline thread), so SIGKILL loses at most the messages taken in the last
  ``flush_period`` (``ridecomfort bag repair`` makes the rest a complete bag).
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
* ``take_thread`` - take on a thread of the recorder's own (default; the compiled take loop
  only), or in the executor (false: a caller spinning the node decides when it takes).
* ``drain_limit`` - most messages taken from one subscription at a time; ``progress_period`` -
  the throttle of the progress reports (s); ``progress_topics`` - the topics progress is
  computed over (empty = every
  recorded stream topic); ``progress_stale_s`` - a stream topic silent this long (wall time)
  no longer holds progress back (0 = never).

Like ``ros2 bag record``: raw subscriptions (the CDR bytes are stored as received), QoS
adapted to the publishers' offers (reliable only if all offer reliable, transient local only
if all offer it), the offers stored as channel QoS metadata, ``publish_time`` = source time.
SIGINT/SIGTERM close the bag properly. Every timer (discovery, progress, statistics) runs on the
steady clock, so under ``use_sim_time`` a recorder waiting for /clock still discovers the topics
that will bring it.

Loss you can see: per topic the messages taken, written, reported lost by DDS (the
message-lost event), missing from the publishers' sequence numbers (``gaps``: compiled take
loop only) and dropped here (before the first /clock, beyond the untimed limit, refused by
the file system), see :mod:`ride_bag.loss`; live on ``~/statistics``
(diagnostic_msgs/DiagnosticArray: status ``bag_recorder: bag`` and one ``bag_recorder:
<topic>`` per topic, WARN where something was lost; within one ``progress_period`` of a loss
counter changing, else every STATISTICS_HEARTBEAT_S), in the bag (a ``ride_bag.statistics``
record when a loss counter changes, at most once per ``flush_period``) and in metadata.yaml
``custom_data`` at close.

Zero loss, and why it holds
---------------------------
With the compiled take loop (``ride_bag._rcltake``) a take thread of the recorder's own waits on
all recording subscriptions (an rcl wait set, without the GIL), lets ``TAKE_GATHER_S`` of
messages gather after a wake-up and drains each ready subscription of up to ``drain_limit``
messages, written as MCAP records straight into the open chunk (``take_thread`` false, or
without the compiled loop: the subscriptions are one rclpy Waitable, :class:`_Recording`, and
the executor takes, with rclpy's take if not compiled), so no topic can keep the others waiting
for more than one bounded batch. After each
batch the recorder reports its *progress* on ``~/progress`` (std_msgs/Header, latched
``PROGRESS_QOS``, as ``/bag_recorder/progress``; ``header.frame_id`` = this recorder's identity,
:mod:`ride_common.names`, :class:`ridecomfort_ros.progress.ProgressReporter`):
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

from contextlib import ExitStack
import datetime
import math
import os
import struct
import threading
import time
import traceback

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import QoSSubscriptionEventType, UnsupportedEventTypeError
from rclpy.exceptions import InvalidHandle
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_policy_name_from_kind
from rclpy.type_support import check_is_valid_msg_type
from rclpy.waitable import NumberOfEntities, Waitable
from rosgraph_msgs.msg import Clock as ClockMsg
from ride_common.constants import NS_PER_S
from ride_common.timestamps import join_nanoseconds, to_nanoseconds
from ride_common import names
from ridecomfort_ros import profiles
from ridecomfort_ros.parameters import (NodeParameter, check_changes, check_startup,
                                        declare_parameters, string_list, values)
from ridecomfort_ros.progress import ProgressReporter
from ridecomfort_ros.runtime import run

from . import qos as qos_mod
from .loss import (COUNTERS, LOSSES, RECORD_NAME, RECORDING, SOURCE_KEY, TopicLoss,
                   to_custom_data)
from ridecomfort_ros.messages import message_class
from ride_common.names import is_hidden, matches
from .writer import DEFAULT_CHUNK_SIZE, MIN_SPLIT_SIZE, BagWriter, WriteError

#: RIDE_BAG_TAKE_LOOP=rclpy: take with rclpy even where the compiled take loop is built
TAKE_LOOP_ENV = 'RIDE_BAG_TAKE_LOOP'
try:     # the compiled take loop (built by make setup; rclpy's take without it)
    from ._rcltake import Taker, Waiter
except ImportError:
    Taker = Waiter = None
if os.environ.get(TAKE_LOOP_ENV, '').strip().lower() == 'rclpy':
    Taker = Waiter = None

DEFAULT_PREFIXES = list(names.RECORDED_PREFIXES)
LOG_TIMES = ('receive', 'clock', 'header')
_STAMP = {0: struct.Struct('>iI'), 1: struct.Struct('<iI')}   # CDR big / little endian
_LENGTH = {0: struct.Struct('>I'), 1: struct.Struct('<I')}
#: header mode: messages kept until the first log time is known (latched ones before any stamp)
UNTIMED_LIMIT = 10_000
#: ~/statistics goes out at least this often (s), changed or not
STATISTICS_HEARTBEAT_S = 1.0
#: a stamp offset past any message: the compiled take loop then dates it with the fallback
NO_STAMP = 1 << 30
#: the take thread's longest wait (ns): how soon it notices that it is to stop
TAKE_WAIT_NS = 100_000_000
#: after a wake-up, the take thread lets this long of messages gather before taking them (s):
#: a wake-up per message would cost more than taking it, and a millisecond of latency costs the
#: pacing nothing
TAKE_GATHER_S = 0.001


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
    NodeParameter('take_thread', True, 'take on a thread of its own (an rcl wait set of its own, '
                  'waited on without the GIL; with the compiled take loop) instead of in the '
                  'executor (false: only when the node is spun by a caller who decides when it '
                  'takes)', read_only=True),
    NodeParameter('drain_limit', 500, 'most messages taken from one subscription at a time', minimum=1,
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
    return join_nanoseconds(sec, nanosec)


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
                 'last_stamp', 'last_wall', 'active', 'stamp_at', 'received', 'lost', 'gaps',
                 'dropped', 'taker', 'is_clock')

    def __init__(self, name: str, stamped: bool, stream: bool, stamp_at: int | None = None):
        self.name, self.stamped, self.stream = name, stamped, stream
        #: CDR offset of the stamp that dates a message in header mode (None: none)
        self.stamp_at = stamp_at if stamp_at is not None else (4 if stamped else None)
        self.subscription = None
        self.count = 0            # messages handed to the writer
        self.last_data = b''      # the last message written (its stamp is read lazily)
        self.last_stamp: int | None = None
        self.last_wall = 0.0      # monotonic s of the last batch
        self.active = True        # has a publisher
        self.received = 0         # messages taken from DDS
        self.lost = 0             # DDS's message-lost total for the subscription
        self.gaps: int | None = None   # missing publisher sequence numbers (compiled take only)
        self.dropped = 0          # received, not written (before /clock, untimed limit)
        self.taker = None         # the compiled take loop of the subscription (None: rclpy's)
        self.is_clock = False

    def loss(self, refused: int = 0) -> TopicLoss:
        return TopicLoss(received=self.received, written=self.count - refused, lost=self.lost,
                         gaps=self.gaps, dropped=self.dropped + refused)


class _Subscription:
    """A recording subscription: the rcl subscription and its events (message lost,
    incompatible QoS), without rclpy's per-message callback. The events are read (polled) every
    progress period, not waited on: in a wait set they woke their waiter on the subscription's
    messages, so the executor woke, found no event and went back to waiting for each message
    (docs/bag_format.md)."""

    EVENTS = {'lost': QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST,
              'incompatible_qos': QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS}

    def __init__(self, node: Node, cls, topic: str, qos: QoSProfile):
        check_is_valid_msg_type(cls)      # loads the type support, as create_subscription does
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, cls, topic, qos.get_c_qos_profile())
        self.msg_type, self.qos_profile, self.topic = cls, qos, topic
        self.events: dict[str, object] = {}
        for kind, event_type in self.EVENTS.items():
            try:
                with self.handle:
                    self.events[kind] = _rclpy.EventHandle(self.handle, event_type)
            except UnsupportedEventTypeError:
                pass                       # this rmw does not report it

    @property
    def topic_name(self) -> str:
        with self.handle:
            return self.handle.get_topic_name()

    def get_publisher_count(self) -> int:
        with self.handle:
            return self.handle.get_publisher_count()

    def destroy(self) -> None:
        for event in self.events.values():
            event.destroy_when_not_in_use()
        self.handle.destroy_when_not_in_use()


class _Recording(Waitable):
    """Every recording subscription as one waitable, where the executor takes (take_thread
    false, or no compiled take loop): one execution takes what waits on each ready subscription.
    No per-message callback, no rclpy take of the first message (so the compiled take sees every
    message's publisher)."""

    def __init__(self, recorder: 'BagRecorderNode'):
        super().__init__(recorder.default_callback_group)
        self._recorder = recorder
        self.states: list[_Topic] = []
        self._waited: list[_Topic] = []
        self._indices: list[int] = []
        self._ready: list[_Topic] = []
        self._stack: ExitStack | None = None

    def __enter__(self):
        stack = ExitStack()
        try:
            for state in self.states:
                stack.enter_context(state.subscription.handle)
        except BaseException:
            stack.close()
            raise
        self._stack = stack

    def __exit__(self, *exc):
        if self._stack is not None:
            self._stack.close()
            self._stack = None

    def get_num_entities(self):
        return NumberOfEntities(num_subs=len(self.states))

    def add_to_wait_set(self, wait_set):
        self._waited = list(self.states)
        self._indices = [wait_set.add_subscription(s.subscription.handle) for s in self._waited]

    def is_ready(self, wait_set):
        self._ready = [s for s, i in zip(self._waited, self._indices)
                       if wait_set.is_ready('subscription', i)]
        return bool(self._ready)

    def take_data(self):
        ready, self._ready = self._ready, []
        return ready

    async def execute(self, ready):
        self._recorder.take(ready)


class BagRecorderNode(Node):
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
        self._progress = ProgressReporter(self, ready=self._subscribed, min_period_s=self._progress_period)
        self._statistics_pub = self.create_publisher(DiagnosticArray, '~/statistics',
                                                     profiles.STATUS_QOS)
        self._own_topics = {self._progress.publisher.topic_name, self._statistics_pub.topic_name}
        self.writer = BagWriter(
            output, chunk_size=p['chunk_size'], compression=p['compression'],
            max_bag_size=p['max_bag_size'],
            max_bag_duration_ns=to_nanoseconds(p['max_bag_duration']),
            flush_period_s=p['flush_period'],
            # a ride_bag recording, not closed yet; the user's entries beside it
            custom_data={**custom_data(string_list(self, 'custom_data')), SOURCE_KEY: RECORDING})
        self._state: dict[str, _Topic] = {}
        self._subscriptions_by_topic: dict[str, _Subscription] = {}
        #: 'compiled' (ride_bag._rcltake) or 'rclpy': how messages are taken; the take thread
        #: (compiled only) or the executor
        self.take_loop = 'compiled' if Taker is not None else 'rclpy'
        threaded = p['take_thread'] and Waiter is not None
        self._recording = _Recording(self)         # the states; a waitable without the thread
        if not threaded:
            self.add_waitable(self._recording)
        self._take_thread = self._waiter = self._wake = None
        self._stop_taking = False
        self._take_error: BaseException | None = None
        self._statistics_lock = threading.Lock()
        if threaded:
            with self.context.handle:
                self._wake = _rclpy.GuardCondition(self.context.handle)
            self._waiter = Waiter(self.context.handle.pointer, self._wake.pointer)
        self._warned: set[str] = set()
        #: messages taken from the subscriptions, and handed to the writer
        self.taken = 0
        self.received = 0
        #: messages received and not written, by reason; messages the file system refused
        self.drop_reasons = {'before_clock': 0, 'untimed_limit': 0, 'write_error': 0}
        self._refused: dict[str, int] = {}
        self._flush_period = p['flush_period']
        self._statistics_key = None
        self._statistics_sent_at = self._statistics_checked_at = -math.inf
        self._recorded_losses = None
        self._losses_written_at = -math.inf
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
        self.get_logger().info(f'Recording to {self.writer.path} (log time: {self._log_time}, '
                               f'take loop: {self.take_loop}'
                               f'{", own thread" if self._waiter is not None else ""})')
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discover()
        self.create_timer(p['discovery_period'], self._discover, clock=steady)
        if self._waiter is None:
            self._progress_timer = self.create_timer(self._progress_period,
                                                     self._report_progress, clock=steady)
        else:
            # the take thread reports every progress_period itself: an executor round trip per
            # timer call cost more CPU than the recording (docs/bag_format.md)
            self._progress_timer = None
        if self._waiter is not None:
            self._take_thread = threading.Thread(target=self._take_loop, daemon=True,
                                                 name='bag_recorder take')
            self._take_thread.start()
        # while messages come, take() checks the counters every progress_period; this timer is
        # the heartbeat (a timer at the progress period would cost an executor round trip each)
        self.create_timer(STATISTICS_HEARTBEAT_S, self._publish_statistics, clock=steady)

    # -- parameters -------------------------------------------------------------------------
    def _on_set_parameters(self, params):
        result = check_changes(PARAMETERS, params)
        if result.successful:
            for param in params:
                if param.name == 'drain_limit':
                    self._drain_limit = param.value
                elif param.name == 'progress_period':
                    self._progress_period = self._progress.min_period_s = param.value
                    if self._progress_timer is not None:
                        self._progress_timer.timer_period_ns = to_nanoseconds(param.value)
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
            offers = [profiles.offer_from_profile(p.qos_profile) for p in publishers
                      if p.topic_type == type_name]
            hashes = {str(p.topic_type_hash) for p in publishers if p.topic_type == type_name}
            hashes.discard('INVALID')
            self.writer.add_topic(topic, type_name, offered_qos=offers,
                                  type_hash=hashes.pop() if len(hashes) == 1 else None)
            qos = profiles.profile_from_offer(qos_mod.adapted_request(offers, self._depth))
            stamped = starts_with_stamp(cls)
            latched = qos.durability.short_key == 'transient_local'
            stamp_at = 8 if not stamped and first_element_stamped(cls) else None
            new.append((_Topic(topic, stamped, stamped and not latched, stamp_at), cls, qos, type_name))
        # the slow part (type support, schemas) is done: subscribe to all at once, so that the
        # first messages are taken (and progress reported) as soon as this callback returns
        for state, cls, qos, _ in new:
            self._state[state.name] = state
            state.is_clock = state.name == names.CLOCK
            state.subscription = _Subscription(self, cls, state.name, qos)
            if Taker is not None:
                state.taker = Taker(state.subscription.handle.pointer)
            self._subscriptions_by_topic[state.name] = state.subscription
            # a new list: the take thread works on the one it has until it is woken
            self._recording.states = [*self._recording.states, state]
        if new and self._wake is not None:
            self._wake.trigger_guard_condition()
        for state, _, qos, type_name in new:
            self.get_logger().info(
                f'Subscribed to {state.name} ({type_name}, {qos.reliability.short_key}, '
                f'{qos.durability.short_key}{", stream" if state.stream else ""})')
        if self._log_time != 'receive' and self._clock_sub is None and \
                names.CLOCK not in self._state:
            # /clock is needed for the log time but not recorded: follow it anyway
            self._clock_sub = self.create_subscription(
                ClockMsg, names.CLOCK, self._on_clock,
                QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)

    # -- recording --------------------------------------------------------------------------
    def _on_clock(self, data: bytes) -> None:
        t = cdr_stamp_ns(data)
        if t is not None:
            self.latest_clock = t

    def _take_loop(self) -> None:
        """The take thread: waits on the recording subscriptions (its own rcl wait set, the GIL
        released) and takes what is ready; an error ends it, and the next statistics heartbeat
        raises it in the executor (the node stops, loudly)."""
        states: list[_Topic] = []
        reported = time.monotonic()
        try:
            while not self._stop_taking:
                if states is not self._recording.states:
                    states = self._recording.states
                    self._waiter.set_subscriptions([s.subscription.handle.pointer for s in states])
                period = self._progress_period
                wait = max(0.0, reported + period - time.monotonic())
                ready = self._waiter.wait(min(TAKE_WAIT_NS, to_nanoseconds(wait)))
                if ready and not self._stop_taking:
                    time.sleep(TAKE_GATHER_S)
                    self.take([states[i] for i in ready])
                if time.monotonic() - reported >= period:
                    self._report_progress()          # what the executor's timer does else
                    reported = time.monotonic()
        except BaseException as e:      # handed to the executor thread, with where it happened
            if not self._stop_taking and self.context.ok():
                self._take_error = e
                self.get_logger().error('the take thread failed:\n' + traceback.format_exc())

    def _stop_take_thread(self) -> None:
        if self._take_thread is not None:
            self._stop_taking = True
            try:
                self._wake.trigger_guard_condition()
            except Exception:       # the context is already gone: the wait's timeout ends it
                pass
            self._take_thread.join()
            self._take_thread = None

    def take(self, ready: list[_Topic]) -> None:
        """Take and write what waits on the ready subscriptions (at most drain_limit each, so
        one busy topic cannot keep the others waiting), then report progress."""
        for state in ready:
            received = state.received
            try:
                with state.subscription.handle:
                    if state.stream and state.last_stamp is None:
                        first = self._take_raw(state, 1)
                        if not first[0]:
                            continue         # a wake-up without a message (a spurious one)
                        self._record_batch(state, *first)
                        if state.count:
                            # a stream's first message: report at once (before draining the
                            # rest), so that a producer that ran unpaced until now is held
                            # back as early as possible
                            state.last_stamp = cdr_stamp_ns(state.last_data)
                            state.last_wall = time.monotonic()
                            self._report_progress()
                    if self._take_records(state):
                        batch = ([],)
                    else:
                        batch = self._take_raw(state, self._drain_limit)
            except InvalidHandle:        # destroyed while shutting down
                continue
            if batch[0]:
                self._record_batch(state, *batch)
            if state.received != received:
                state.last_wall = time.monotonic()
                if state.count and state.stream:
                    state.last_stamp = cdr_stamp_ns(state.last_data)
        now = time.monotonic()
        if any(s.stream for s in ready) and now - self._progress_sent_at >= self._progress_period:
            self._report_progress()
        if now - self._statistics_checked_at >= self._progress_period:
            self._publish_statistics()

    def _take_records(self, state: _Topic) -> bool:
        """The fast path: the compiled take loop writes the messages as MCAP records straight
        into the open chunk (log time = receive time, or the header stamp with the bag's latest
        time for an unstamped one); False where the log time needs the general path (sim time,
        /clock, log_time clock, undated messages waiting, a split bag)."""
        taker = state.taker
        if taker is None or self._untimed or state.is_clock or self.writer.splits:
            return False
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

    def _take_raw(self, state: _Topic, limit: int) -> tuple[list, list, list]:
        """Up to ``limit`` waiting messages: (CDR bytes, receive times, source times)."""
        if state.taker is not None:
            datas, received, source = state.taker.take(limit)
            state.gaps = state.taker.gaps
            return datas, received, source
        handle, cls = state.subscription.handle, state.subscription.msg_type
        datas, received, source = [], [], []
        for _ in range(limit):
            taken = handle.take_message(cls, True)
            if taken is None:
                break
            datas.append(taken[0])
            received.append(taken[1]['received_timestamp'])
            source.append(taken[1]['source_timestamp'])
        return datas, received, source

    def _poll_events(self) -> None:
        """Read every recording subscription's events (the statistics lock held)."""
        for state in self._recording.states:
            for kind, event in state.subscription.events.items():
                try:
                    with event:
                        info = event.take_event()
                except (InvalidHandle, _rclpy.RCLError):
                    continue                 # destroyed, or the context is going away
                if info is not None:
                    self.on_event(state, kind, info)

    def on_event(self, state: _Topic, kind: str, info) -> None:
        """A recording subscription's event: DDS's message-lost total, or a publisher whose QoS
        cannot match (warned, as rclpy's default callback does)."""
        if kind == 'lost':
            state.lost = info.total_count
        elif kind == 'incompatible_qos' and info.total_count_change:
            self.get_logger().warning(
                f'New publisher discovered on topic {state.name}, offering incompatible QoS. No '
                f'messages will be received from it. Last incompatible policy: '
                f'{qos_policy_name_from_kind(info.last_policy_kind)}')

    def _log_time_ns(self, state: _Topic, data: bytes, received: int) -> int | None:
        """The log time of a message (None: not to be written, no /clock yet)."""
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

    def _record_batch(self, state: _Topic, datas: list, received: list, source: list) -> None:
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

    def _record_one_by_one(self, state: _Topic, datas, logs, received, source) -> None:
        """A batch with undated messages (header mode before the first date, or before the
        first /clock): those wait for the first date (header mode, up to UNTIMED_LIMIT) or are
        dropped (counted)."""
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

    def _write_many(self, state: _Topic, datas: list, logs: list, pubs: list) -> None:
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
        """A chunk the file system refused (disk full, I/O error): its messages are counted as
        dropped and the recording goes on (the file stays valid up to the chunk before)."""
        for topic, n in error.lost.items():
            self._refused[topic] = self._refused.get(topic, 0) + n
            self.drop_reasons['write_error'] += n
        self._warn_once('write error', f'bag write failed ({error}); its messages are '
                                       'counted as dropped, recording goes on')

    def on_message(self, topic: str, data: bytes, info: dict) -> None:
        """Write one message of a recorded topic (as if its subscription had delivered it)."""
        self._record_batch(self._state[topic], [data], [info['received_timestamp']],
                           [info.get('source_timestamp') or 0])

    # -- statistics -------------------------------------------------------------------------
    def loss(self) -> dict[str, TopicLoss]:
        """The counters of every recorded topic (see :mod:`ride_bag.loss`)."""
        return {name: state.loss(self._refused.get(name, 0))
                for name, state in self._state.items()}

    def statistics(self) -> DiagnosticArray:
        """~/statistics: one status for the bag, one per recorded topic; WARN where something
        was lost or dropped."""
        topics = self.loss()
        array = DiagnosticArray()
        array.header.stamp = self.get_clock().now().to_msg()
        total = {c: sum(getattr(t, c) or 0 for t in topics.values()) for c in COUNTERS}
        lossy = sum(total[c] for c in LOSSES)
        bag = DiagnosticStatus(
            level=DiagnosticStatus.WARN if lossy else DiagnosticStatus.OK,
            name='bag_recorder: bag', hardware_id=str(self.writer.path),
            message=(f'{total["written"]} messages written on {len(topics)} topics, '
                     + (f'{total["lost"]} lost, {total["gaps"]} missing, {total["dropped"]} dropped'
                        if lossy else 'nothing lost')))
        values = {'path': str(self.writer.path), **{c: total[c] for c in COUNTERS},
                  'gaps_counted': str(any(t.gaps is not None for t in topics.values())).lower(),
                  'flushed': self.writer.flushed_count, 'flushes': self.writer.flushes,
                  **{f'dropped_{k}': v for k, v in self.drop_reasons.items()},
                  'untimed_waiting': len(self._untimed)}
        bag.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        array.status.append(bag)
        for name, t in topics.items():
            status = DiagnosticStatus(
                level=DiagnosticStatus.WARN if t.total_loss else DiagnosticStatus.OK,
                name=f'bag_recorder: {name}', hardware_id=name,
                message=(f'{t.written} written' + (f', {t.lost} lost, {t.gaps or 0} missing, '
                                                    f'{t.dropped} dropped' if t.total_loss else '')))
            status.values = [KeyValue(key=c, value='' if getattr(t, c) is None else
                                      str(getattr(t, c))) for c in COUNTERS]
            array.status.append(status)
        return array

    def _publish_statistics(self) -> None:
        """~/statistics within one progress_period of a loss counter changing (or of a topic
        appearing), and every STATISTICS_HEARTBEAT_S with the counts in any case. A loss counter
        that changed also goes into the bag as a record that survives a crash (at most once
        per flush period). Also where an error of the take thread surfaces."""
        if self._take_error is not None:
            error, self._take_error = self._take_error, None
            raise RuntimeError(f'the take thread failed: {error}') from error
        with self._statistics_lock:
            self._poll_events()
            self._statistics_locked()

    def _statistics_locked(self) -> None:
        now = self._statistics_checked_at = time.monotonic()
        states = self._state.values()
        losses = (len(self._state), sum(self._refused.values()),
                  *((s.lost, s.gaps, s.dropped) for s in states))
        if losses != self._statistics_key or now - self._statistics_sent_at >= STATISTICS_HEARTBEAT_S:
            try:
                self._statistics_pub.publish(self.statistics())
            except _rclpy.RCLError:
                if self.context.ok():
                    raise
                return
            self._statistics_key, self._statistics_sent_at = losses, now
        lossy = losses[1] or any(s.lost or s.gaps or s.dropped for s in states)
        if lossy and losses != self._recorded_losses and \
                now - self._losses_written_at >= self._flush_period:
            try:
                self.writer.add_metadata(RECORD_NAME, to_custom_data(self.loss(), 'record'))
            except WriteError as e:
                self._write_failed(e)
            self._recorded_losses, self._losses_written_at = losses, now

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

    def _subscribed(self) -> bool:
        """Ready to pace a ride: a stream subscription has matched a publisher."""
        return any(s.stream and s.subscription is not None and s.subscription.get_publisher_count()
                   for s in self._state.values())

    def _report_progress(self) -> None:
        """Report progress (on change, at most every progress_period; the reporter repeats it as
        a heartbeat and says goodbye when the node is destroyed)."""
        t = self.progress()
        if t is not None:
            self._progress.report(t)
        self._progress.flush()
        self.progress_ns, self._progress_sent_at = self._progress.sent_ns, self._progress.sent_at

    # -- closing ----------------------------------------------------------------------------
    def close(self) -> None:
        """Close the bag (final metadata record, summary, metadata.yaml). Idempotent."""
        self._stop_take_thread()
        if not self.writer.closed:
            for state, data, t_recv, t_src in self._untimed:   # never dated: receive time
                self._write_many(state, [data], [t_recv], [t_src])
            self._untimed = []
            try:
                self.writer.flush()
            except WriteError as e:
                self._write_failed(e)
            self.writer.update_custom_data(to_custom_data(self.loss()))
            try:
                self.writer.close()
            except WriteError as e:
                self._write_failed(e)
            # after SIGINT/SIGTERM the context is gone: log to the console only (no rosout)
            logger = self.get_logger() if self.context.ok() else \
                rclpy.logging.get_logger('bag_recorder.close')
            topics = self.loss()
            lost = {c: sum(getattr(t, c) or 0 for t in topics.values()) for c in LOSSES}
            logger.info(
                f'Bag closed: {self.writer.path} ({self.writer.message_count} messages, '
                f'{len(self._state)} topics; lost {lost["lost"]}, missing {lost["gaps"]}, '
                f'dropped {lost["dropped"]})')

    def destroy_node(self):
        self._progress.leave()          # the road stops pacing on this recorder before the bag closes
        self.close()
        if self._waiter is None:
            self.remove_waitable(self._recording)
        for sub in self._subscriptions_by_topic.values():
            sub.destroy()
        self._subscriptions_by_topic = {}
        if self._waiter is not None:
            self._waiter.close()
            self._wake.destroy_when_not_in_use()
            self._waiter = None
        return super().destroy_node()


def main(args=None):
    # the bag is closed before the node's DDS teardown; the watchdog leaves its closing room
    run(BagRecorderNode, 'bag_recorder', args, teardown_timeout_s=60.0)


if __name__ == '__main__':
    main()
