"""bag_recorder_node: record the suite's topics to a rosbag2-compatible MCAP bag.

It loses nothing once a topic has delivered its first message.

The parameters are the table :data:`PARAMETERS` (checked at start-up and on every change).
Like ``ros2 bag record``: raw subscriptions, QoS adapted to the publishers' offers, the offers
stored as channel QoS metadata, ``publish_time`` = source time; SIGINT/SIGTERM close the bag.
It reports its progress on ``~/progress`` for the pacing of the graph and its losses on
``~/statistics``. The writer side (log times, counters) is :mod:`ride_bag.bag_recording`;
``docs/bag_format.md`` explains the parameters, the log times and why nothing is lost.
"""

from __future__ import annotations

import math
import os
import threading
import time
import traceback
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_policy_name_from_kind
from rclpy.timer import Timer
from rosgraph_msgs.msg import Clock as ClockMsg

from ride_common import names
from ride_common.parameter_spec import ParameterSpec
from ride_common.timestamps import to_nanoseconds
from ridecomfort_ros import profiles
from ridecomfort_ros.discovery import discover_topics
from ridecomfort_ros.messages import first_element_stamped, starts_with_stamp
from ridecomfort_ros.parameters import (
    check_changes,
    check_startup,
    declare_parameters,
    string_list,
    values,
)
from ridecomfort_ros.progress import ProgressReporter
from ridecomfort_ros.raw_subscriptions import RawSubscription, RawSubscriptions
from ridecomfort_ros.runtime import run

from . import qos as qos_mod
from .bag_recording import (
    LOG_TIMES,
    RecordingWriter,
    TopicState,
    cdr_stamp_ns,
    custom_data,
    custom_data_problem,
    default_output,
    split_size_problem,
)
from .loss import COUNTERS, LOSSES, RECORD_NAME, RECORDING, SOURCE_KEY, to_custom_data
from .writer import DEFAULT_CHUNK_SIZE, BagWriter, WriteError

#: RIDE_BAG_TAKE_LOOP=rclpy: take with rclpy even where the compiled take loop is built
TAKE_LOOP_ENV = 'RIDE_BAG_TAKE_LOOP'
try:     # the compiled take loop (built by make setup; rclpy's take without it), after rclpy:
    # the extension links against the librcl that importing rclpy loads
    from ._rcltake import Taker, Waiter  # type: ignore[import-not-found]  # a C extension, no stubs
except ImportError:
    Taker = Waiter = None
if os.environ.get(TAKE_LOOP_ENV, '').strip().lower() == 'rclpy':
    Taker = Waiter = None

DEFAULT_PREFIXES = list(names.RECORDED_PREFIXES)
#: ~/statistics goes out at least this often (s), changed or not
STATISTICS_HEARTBEAT_S = 1.0
#: the take thread's longest wait (ns): how soon it notices that it is to stop
TAKE_WAIT_NS = 100_000_000
#: after a wake-up, the take thread lets this long of messages gather before taking them (s):
#: a wake-up per message would cost more than taking it, and a few milliseconds of latency cost
#: the pacing nothing (the road's lead is far longer)
TAKE_GATHER_S = 0.003


PARAMETERS = (
    ParameterSpec('output', '', 'bag directory to create (must not exist); '
                  'default bags/<UTC time>', read_only=True),
    ParameterSpec('topics', (), 'topics to record; empty = all discovered under topic_prefixes',
                  kind='string_array', read_only=True),
    ParameterSpec('topic_prefixes', DEFAULT_PREFIXES,
                  'namespaces/topics recorded when topics is empty', read_only=True),
    ParameterSpec('include_hidden_topics', False, 'also record hidden topics (a name part starting '
                  'with _, e.g. actions\' _action/feedback) found under topic_prefixes, as '
                  'ros2 bag record --include-hidden-topics', read_only=True),
    ParameterSpec('max_bag_size', 0, 'split the bag when a file reaches this size (0 = off)',
                  unit='bytes', minimum=0, read_only=True, check=split_size_problem),
    ParameterSpec('max_bag_duration', 0.0, 'split the bag when a file spans this long (0 = off)',
                  unit='s', minimum=0.0, maximum=1e9, read_only=True),
    ParameterSpec('compression', '', 'chunk compression', choices=('', 'zstd', 'lz4', 'none'),
                  read_only=True),
    ParameterSpec('chunk_size', DEFAULT_CHUNK_SIZE, 'uncompressed MCAP chunk size',
                  unit='bytes', minimum=1024, maximum=1 << 30, read_only=True),
    ParameterSpec('flush_period', 1.0, 'write the open chunk out at least this often '
                  '(0 = only when full)', unit='s', minimum=0.0, maximum=3600.0, read_only=True),
    ParameterSpec('queue_depth', 10000, 'history depth of the recording subscriptions '
                  '(Fast DDS holds at most 5000)', minimum=1, maximum=1_000_000, read_only=True),
    ParameterSpec('discovery_period', 0.5, 'how often new topics are looked for (steady clock)',
                  unit='s', minimum=0.05, maximum=60.0, read_only=True),
    ParameterSpec('log_time', 'receive', 'MCAP log time of a message', choices=LOG_TIMES,
                  read_only=True),
    ParameterSpec('custom_data', (),
                  'KEY=VALUE entries recorded into metadata.yaml custom_data (e.g. vehicle_id=car7)',
                  kind='string_array', read_only=True, check=custom_data_problem),
    ParameterSpec('take_thread', True, 'take on a thread of its own (an rcl wait set of its own, '
                  'waited on without the GIL; with the compiled take loop) instead of in the '
                  'executor (false: only when the node is spun by a caller who decides when it '
                  'takes)', read_only=True),
    ParameterSpec('drain_limit', 500, 'most messages taken from one subscription at a time', minimum=1,
                  maximum=100_000),
    ParameterSpec('progress_period', 0.01, 'report progress on ~/progress at most this often',
                  unit='s', minimum=0.001, maximum=10.0),
    ParameterSpec('progress_topics', (), 'topics progress is computed over; empty = every recorded stream topic',
                  kind='string_array'),
    ParameterSpec('progress_stale_s', 2.0, 'a stream topic silent this long (wall time) no '
                  'longer holds progress back (0 = never)', unit='s', minimum=0.0,
                  maximum=3600.0),
)


class BagRecorderNode(RecordingWriter, Node):
    """Record the chosen topics to a bag and report the progress for the pacing of the graph.

    It subscribes (raw) to the chosen topics and writes every message to a BagWriter.
    """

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
        self._state: dict[str, TopicState] = {}
        self._subscriptions_by_topic: dict[str, RawSubscription] = {}
        #: 'compiled' (ride_bag._rcltake) or 'rclpy': how messages are taken; the take thread
        #: (compiled only) or the executor
        self.take_loop = 'compiled' if Taker is not None else 'rclpy'
        threaded = p['take_thread'] and Waiter is not None
        self._recording = RawSubscriptions(self, self.take)         # the states; a waitable without the thread
        if not threaded:
            self.add_waitable(self._recording)
        self._take_thread: threading.Thread | None = None
        self._stop_taking = False
        self._take_error: BaseException | None = None
        self._statistics_lock = threading.Lock()
        # the compiled wait set (ride_bag._rcltake.Waiter) and its guard condition (None: no take thread)
        self._waiter: Any = None
        self._wake: Any = None
        if threaded:
            self._waiter, self._wake = self._compiled_wait_set()
        self._warned: set[str] = set()
        self._init_writing()
        self._flush_period = p['flush_period']
        self._statistics_key = None
        self._statistics_sent_at = self._statistics_checked_at = -math.inf
        self._recorded_losses = None
        self._losses_written_at = -math.inf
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
            self._progress_timer: Timer | None = self.create_timer(
                self._progress_period, self._report_progress, clock=steady)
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

    def _compiled_wait_set(self) -> tuple[Any, Any]:
        """Create the take thread's compiled wait set and the guard condition that wakes it."""
        context = self.context.handle
        if context is None:
            raise RuntimeError('the node has no initialised context')
        with context:
            wake = _rclpy.GuardCondition(context)
        return Waiter(context.pointer, wake.pointer), wake  # type: ignore[attr-defined]  # the capsule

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
        """Return a topic name or prefix fully qualified in this node's namespace.

        A trailing ``/`` is kept: ``vehicle/`` -> ``/car1/vehicle/``.
        """
        base = name.rstrip('/')
        return self.resolve_topic_name(base) + name[len(base):] if base else name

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
        for found in discover_topics(self, self._state, topics=self._topics, prefixes=self._prefixes,
                                     hidden=self._hidden, exclude=self._own_topics):
            topic, type_name, cls = found.name, found.type_name, found.message_class
            if len(found.types) > 1:
                self._warn_once(topic, f'{topic} has several types {list(found.types)}; recording {type_name}')
            if cls is None:
                self._warn_once(topic, f'cannot record {topic}: type {type_name} is not installed')
                continue
            hashes = {str(p.topic_type_hash) for p in found.publishers}
            hashes.discard('INVALID')
            self.writer.add_topic(topic, type_name, offered_qos=found.offers,
                                  type_hash=hashes.pop() if len(hashes) == 1 else None)
            qos = profiles.profile_from_offer(qos_mod.adapted_request(found.offers, self._depth))
            stamped = starts_with_stamp(cls)
            latched = qos.durability.short_key == 'transient_local'
            stamp_at = 8 if not stamped and first_element_stamped(cls) else None
            new.append((TopicState(topic, stamped, stamped and not latched, stamp_at), cls, qos, type_name))
        # the slow part (type support, schemas) is done: subscribe to all at once, so that the
        # first messages are taken (and progress reported) as soon as this callback returns
        for state, cls, qos, _ in new:
            self._state[state.name] = state
            state.is_clock = state.name == names.CLOCK
            state.subscription = RawSubscription(self, cls, state.name, qos)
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
        """Run the take thread: wait on the recording subscriptions and take what is ready.

        The thread has its own rcl wait set and waits with the GIL released; an error ends it, and the next
        statistics heartbeat raises it in the executor (the node stops, loudly).
        """
        states: list[TopicState] = []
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

    def take(self, ready: list[TopicState]) -> None:
        """Take and write what waits on the ready subscriptions, then report progress.

        At most drain_limit messages are taken from each, so one busy topic cannot keep the others
        waiting.
        """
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
                    batch: tuple[list, list, list]
                    if self._take_records(state):
                        batch = ([], [], [])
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

    def _take_raw(self, state: TopicState, limit: int) -> tuple[list, list, list]:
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

    def on_event(self, state: TopicState, kind: str, info) -> None:
        """Handle a recording subscription's event.

        The event is DDS's message-lost total, or a publisher whose QoS cannot match (warned, as rclpy's
        default callback does).
        """
        if kind == 'lost':
            state.lost = info.total_count
        elif kind == 'incompatible_qos' and info.total_count_change:
            self.get_logger().warning(
                f'New publisher discovered on topic {state.name}, offering incompatible QoS. No '
                f'messages will be received from it. Last incompatible policy: '
                f'{qos_policy_name_from_kind(info.last_policy_kind)}')

    # -- statistics -------------------------------------------------------------------------
    def statistics(self) -> DiagnosticArray:
        """Return ~/statistics: one status for the bag, one per recorded topic.

        A status is WARN where something was lost or dropped.
        """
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
        """Publish ~/statistics when a loss counter changed or a topic appeared, and as a heartbeat.

        The statistics go out within one progress_period of a loss counter changing (or of a topic
        appearing), and every STATISTICS_HEARTBEAT_S with the counts in any case. A loss counter
        that changed also goes into the bag as a record that survives a crash (at most once
        per flush period). Also where an error of the take thread surfaces.
        """
        if self._take_error is not None:
            error, self._take_error = self._take_error, None
            raise RuntimeError(f'the take thread failed: {error}') from error
        with self._statistics_lock:
            self._poll_events()
            self._statistics_locked()

    def _statistics_locked(self) -> None:
        now = self._statistics_checked_at = time.monotonic()
        states = tuple(self._state.values())     # a snapshot: discovery adds topics from the executor thread
        losses = (len(states), sum(self._refused.values()),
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
        """Ride time (ns) up to which every stream topic that has delivered has been written.

        The minimum of their last stamps (None before the first).
        """
        now = time.monotonic()
        stamps = [s.last_stamp for s in tuple(self._state.values())     # a snapshot, as above
                  if s.stream and s.last_stamp is not None and s.active
                  and (not self._progress_topics or s.name in self._progress_topics)
                  and not (self._stale_s and now - s.last_wall > self._stale_s)]
        return min(stamps) if stamps else None

    def _subscribed(self) -> bool:
        """Ready to pace a ride: a stream subscription has matched a publisher."""
        return any(s.stream and s.subscription is not None and s.subscription.get_publisher_count()
                   for s in tuple(self._state.values()))

    def _report_progress(self) -> None:
        """Report progress on change, at most every progress_period.

        The reporter repeats it as a heartbeat and says goodbye when the node is destroyed.
        """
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
            self._write_untimed()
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
        """Leave the pacing, close the bag, then tear the subscriptions and the node down."""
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
    """Run the bag_recorder node (the console script); the bag is closed before the DDS teardown."""
    run(BagRecorderNode, 'bag_recorder', args, teardown_timeout_s=60.0, blas_threads=1)


if __name__ == '__main__':
    main()
