"""bag_player_node: republish a bag with its original timing (a small ``ros2 bag play``), losing nothing.

Parameters (table :data:`PARAMETERS`; checked at start-up and on every change):

* ``bag`` - bag directory, metadata.yaml or bag file: ``.mcap``, ``.db3`` (rosbag2 sqlite3),
  ROS 1 ``.bag`` (required; ROS 1 messages are played as CDR under their ROS 2 type names);
* ``rate`` - playback speed factor (1.0 = recorded timing; may be changed while playing);
* ``loop`` - start again at the end; ``passes`` - with ``loop``, stop after this many passes
  (0 = for ever);
* ``topics`` - topics to play (empty = all topics whose type is installed);
* ``start_paused`` - wait for the ``~/resume`` service (std_srvs/srv/Trigger; ``~/pause``
  pauses again; both answer with the number of messages played so far);
* ``clock`` - publish ``/clock`` (rosgraph_msgs/msg/Clock) with the bag time at this rate in
  Hz (0 = off; the bag's own /clock is then not replayed);
* ``delay`` - seconds to wait before playing;
* ``wait_for_subscribers`` - N > 0: before the first message (after ``delay`` and
  ``start_paused``), wait until every played topic's publisher has matched N subscriptions (as
  ROS 1's ``rosbag play --wait-for-subscribers``, and as the road and vehicle nodes do).
  Discovery is not symmetric: a subscriber may see the player's publisher before the player's
  writer has matched it, and what a volatile writer publishes before the match reaches nobody
  (a test that resumed the player as soon as its subscriber saw the publisher lost the first
  ~170 messages, 1 run in 3 on a saturated CPU);
* ``keep_all`` - reliable volatile topics are published KEEP_ALL with flow control (below);
  false = KEEP_LAST ``queue_depth`` for them too (the old behaviour);
* ``queue_depth`` - history depth of the KEEP_LAST publishers (best-effort and transient-local
  topics, and all topics when ``keep_all`` is false);
* ``finish_timeout`` - at the end, how long to wait for the subscribers to acknowledge the last
  messages before the node exits (s; default 0 = as long as a matched subscriber has not: a
  subscriber that leaves or dies is unmatched and stops counting).

Each topic is published with the recorded QoS (rosbag2's rule: the reliability and durability
the recorded publishers agreed on, else reliable/volatile), as the raw CDR bytes of the bag
(``Publisher.publish`` accepts ``bytes`` in Jazzy rclpy). Messages go out at
``first + (log_time - bag_start) / rate`` on the monotonic clock (pauses excluded; each pass
starts at once). A worker thread publishes; the executor only serves the services. When
playback ends (not looping, or after ``passes``) the node waits for the acknowledgements, logs a
summary and exits with status 0.

Zero loss: every message is played exactly once per pass, in order, into a reliable subscriber
however slow. DDS acknowledges a sample when it is in the reader's history, not when the
application has taken it; so a slow KEEP_ALL subscriber acknowledges until its history is
full, then refuses samples, and a KEEP_ALL writer keeps what is unacknowledged: once it holds
5000 such samples ``publish`` blocks (up to 100 ms) and then fails. The player retries such a
publish (1 ms apart, as long as the context is valid) until the subscriber has made room: the
flow control is the writer's own, the playback simply falls behind its schedule and catches up
when the subscriber does. ``Publisher.wait_for_all_acked`` is no use as a sliding window here
(acknowledgements arrive with the writer's heartbeats: all acknowledged can take up to 3 s
after the last sample even for a fast subscriber), so it is used only at the end, to let the
last messages arrive before the node exits. A pause takes effect between two messages: after
the ``~/pause`` answer (``paused after N messages``) nothing more is published until
``~/resume``.

What Fast DDS 2.14 / rmw_fastrtps 8.4 does here (``sensor_msgs/Imu`` between processes over
shared memory with the suite's loopback profile, and within one process; re-measured by
``benchmarks/bench_player.py --qos-facts``):

* a KEEP_ALL writer accepts 5000 unacknowledged samples per reader beyond what the reader holds;
  the next ``publish`` blocks for the reliability ``max_blocking_time`` (100 ms here, Fast DDS's
  default) and then raises ``RCLError: Failed to publish: cannot publish data`` (rmw returns
  RMW_RET_ERROR, not RMW_RET_TIMEOUT); a retry succeeds once acknowledgements free room;
* ``publish`` and ``wait_for_all_acked(timeout)`` hold the GIL while they block (another Python
  thread of the process stops for the whole timeout): while a slow subscriber holds the
  playback back, the services answer up to 100 ms late, and the end waits with zero timeouts;
* acknowledgements come with the writer's heartbeats (period 3 s, piggy-backed on the data
  every few hundred samples): ``wait_for_all_acked(0)`` after a burst of 10 to 100 samples stays
  false for 2.6 to 3 s (after a burst of 1000: 2 to 20 ms), whereas the writer's history is
  freed continuously while data flows (a KEEP_ALL writer never blocks on a subscriber that keeps
  up);
* a reader's history holds 5000 samples (Fast DDS's default ``max_samples``) whatever the
  depth: KEEP_ALL, and KEEP_LAST with a depth above 5000, *refuse* samples when full (a
  KEEP_ALL writer then waits and retransmits on the reader's NACK, nothing lost; a KEEP_LAST
  writer overwrites what is unacknowledged beyond its depth: lost); KEEP_LAST with a depth
  <= 5000 keeps the newest ``depth`` and drops older unread samples, acknowledging everything,
  so it never holds the writer back: **a KEEP_LAST subscriber gets what its depth allows**;
* between processes, refused samples are resent as soon as the reader has room (a reader that
  drains its queue in batches got 15000 samples, 10000 of them held back, in ~1 s); but a
  subscriber that takes *one sample at a time* from a full KEEP_ALL history makes the writer
  resend the refused backlog for every freed slot: still lossless, ~5 times slower here (a
  0.2 ms-per-message reader got ~1000/s instead of ~5000/s); consumers that may fall 5000
  behind should drain in batches (``ridecomfort_ros.queued.take_queued``);
* within one process (intra-process delivery, even between separate contexts), samples a full
  reader refused were never resent (10 s observed): a KEEP_ALL subscriber in the player's own
  process must keep its backlog below 5000 or the playback stalls for good.
"""

from __future__ import annotations

import threading
import time

from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from ride_common.parameter_spec import ParameterSpec
from ride_common.timestamps import split_nanoseconds
from ridecomfort_ros import profiles
from ridecomfort_ros.messages import message_class
from ridecomfort_ros.parameters import (
    check_changes,
    check_startup,
    declare_parameters,
    string_list,
    values,
)
from ridecomfort_ros.runtime import run

from . import qos as qos_mod
from .errors import BagError
from .reader import BagReader

_ZERO = Duration(nanoseconds=0)
#: How long the worker sleeps between checks while it is held back or paused, s.
_POLL_S = 0.001
_PAUSED_POLL_S = 0.02

PARAMETERS = (
    ParameterSpec('bag', '', 'bag directory, metadata.yaml or bag file (.mcap, .db3, ROS 1 .bag) to play',
                  read_only=True),
    ParameterSpec('rate', 1.0, 'playback speed factor (may be changed while playing)',
                  minimum=0.001, maximum=1000.0),
    ParameterSpec('loop', False, 'play the bag again when it ends', read_only=True),
    ParameterSpec('passes', 0, 'with loop: stop after this many passes (0 = for ever)',
                  minimum=0, read_only=True),
    ParameterSpec('topics', (), 'topics to play; empty = all', kind='string_array', read_only=True),
    ParameterSpec('start_paused', False, 'wait for ~/resume before playing', read_only=True),
    ParameterSpec('clock', 0.0, 'publish /clock with the bag time at this rate (0 = off)',
                  unit='Hz', minimum=0.0, maximum=10000.0, read_only=True),
    ParameterSpec('delay', 0.0, 'wait this long before playing', unit='s', minimum=0.0,
                  maximum=3600.0, read_only=True),
    ParameterSpec('wait_for_subscribers', 0, 'before the first message, wait until every played '
                  "topic's publisher has matched this many subscriptions (0 = do not wait)",
                  minimum=0, maximum=100, read_only=True),
    ParameterSpec('keep_all', True, 'reliable volatile topics KEEP_ALL with flow control '
                  '(false: KEEP_LAST queue_depth)', read_only=True),
    ParameterSpec('queue_depth', 1000, 'history depth of the KEEP_LAST publishers', minimum=1,
                  maximum=1_000_000, read_only=True),
    ParameterSpec('finish_timeout', 0.0, 'at the end, wait at most this long for the '
                  'subscribers to acknowledge everything (0 = as long as they are there)',
                  unit='s', minimum=0.0, maximum=1e6, read_only=True),
)


def playback_profile(offers, depth: int, keep_all: bool) -> QoSProfile:
    """Return the publisher profile of a recorded topic.

    It is rosbag2's adaptation to the recorded offers, KEEP_ALL when ``keep_all`` and the topic is reliable and
    volatile (a transient-local KEEP_ALL writer would keep every sample for late joiners).
    """
    profile = profiles.profile_from_offer(qos_mod.adapted_offer(offers, depth))
    if keep_all and profile.reliability == ReliabilityPolicy.RELIABLE and \
            profile.durability == DurabilityPolicy.VOLATILE:
        profile.history = HistoryPolicy.KEEP_ALL
    return profile


class BagPlayerNode(Node):
    """Publishes the messages of a bag at their recorded times (scaled by ``rate``)."""

    def __init__(self, **kwargs):
        super().__init__('bag_player', **kwargs)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        p = values(self, PARAMETERS)
        if not p['bag']:
            raise BagError('parameter "bag" is required (a bag directory or a .mcap, .db3 or ROS 1 .bag file)')
        self._rate = p['rate']
        self._loop = p['loop']
        self._passes = p['passes'] if self._loop else 1
        self._delay = p['delay']
        self._wait_for_subscribers = p['wait_for_subscribers']
        clock_hz = p['clock']
        self.reader = BagReader(p['bag'])
        for problem in self.reader.problems:
            self.get_logger().warning(problem)

        wanted = string_list(self, 'topics') or list(self.reader.topics)
        self._publishers_by_topic = {}
        for topic in wanted:
            info = self.reader.topics.get(topic)
            if info is None:
                self.get_logger().warning(f'{topic} is not in the bag')
                continue
            if topic == '/clock' and clock_hz > 0:
                continue   # /clock comes from this player
            cls = message_class(info.type) if info.serialization_format in ('cdr', '') else None
            if cls is None:
                why = (f'type {info.type} is not installed' if info.serialization_format in ('cdr', '')
                       else f'its messages are {info.serialization_format}, not CDR')
                self.get_logger().warning(f'not playing {topic}: {why}')
                continue
            profile = playback_profile(info.offered_qos_profiles, p['queue_depth'], p['keep_all'])
            self._publishers_by_topic[topic] = self.create_publisher(cls, topic, profile)
        if not self._publishers_by_topic:
            raise BagError(f'{p["bag"]}: nothing to play (no selected topic of an installed type)')
        self._finish_timeout = p['finish_timeout']
        self._clock_pub = None
        self._clock_period_ns = 0
        if clock_hz > 0:
            self._clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(depth=1))
            self._clock_period_ns = int(1e9 / clock_hz)
        self.create_service(Trigger, '~/pause', self._on_pause)
        self.create_service(Trigger, '~/resume', self._on_resume)
        self.add_on_set_parameters_callback(self._on_set_parameters)

        #: messages published (all passes), counted under the lock with the publish itself
        self.played = 0
        #: passes completed
        self.passes = 0
        #: publishes that failed because a writer's history was full (a slow reliable
        #: subscriber held the playback back) and were retried
        self.held_back = 0
        self._held_topics: set[str] = set()
        #: times the worker saw the pause flag set (tests wait on it, not on the clock)
        self.paused_checks = 0
        self.finished = threading.Event()
        self.error: Exception | None = None
        self.summary = ''
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._paused = p['start_paused']
        #: the playback clock, monotonic ns (a test may drive its own)
        self.now_ns = time.monotonic_ns
        self._wall0 = 0          # now_ns() when the bag time was _bag0
        self._bag0 = 0
        self._next_clock = 0     # monotonic ns of the next /clock message
        self._finished_gc = self.create_guard_condition(lambda: None)
        self._worker = threading.Thread(target=self._run, name='bag_player', daemon=True)
        topics = ', '.join(self._publishers_by_topic)
        self.get_logger().info(f'Playing {self.reader.path} at rate {self._rate}: {topics}'
                               + (' (paused; call ~/resume)' if self._paused else ''))
        self._worker.start()

    # -- parameters, pause / resume ---------------------------------------------------------
    def _on_set_parameters(self, params):
        result = check_changes(PARAMETERS, params)
        if result.successful:
            for param in params:
                if param.name == 'rate':
                    self._set_rate(param.value)
        return result

    def _set_rate(self, rate: float) -> None:
        with self._lock:
            now = self.now_ns()
            if not self._paused:
                self._bag0, self._wall0 = self._bag_now(now), now
            self._rate = rate

    def _bag_now(self, wall_ns: int) -> int:
        return self._bag0 + int((wall_ns - self._wall0) * self._rate)

    def _on_pause(self, request, response):
        with self._lock:
            if not self._paused:
                self._bag0 = self._bag_now(self.now_ns())
                self._paused = True
            played = self.played
        response.success, response.message = True, f'paused after {played} messages'
        return response

    def _on_resume(self, request, response):
        with self._lock:
            if self._paused:
                self._wall0 = self.now_ns()
                self._paused = False
            played = self.played
        response.success, response.message = True, f'playing after {played} messages'
        return response

    # -- playback (worker thread) -----------------------------------------------------------
    def _wait_until(self, bag_time: int) -> bool:
        """Sleep until the playback clock reaches ``bag_time``; False if stopped."""
        while not self._stop.is_set():
            with self._lock:
                paused = self._paused
                now = self.now_ns()
                bag_now = self._bag0 if paused else self._bag_now(now)
                rate = self._rate
                if paused:
                    self.paused_checks += 1
            if self._clock_pub is not None and now >= self._next_clock:
                # never past the message about to be played: a late wake-up (a loaded machine)
                # must not tell a sim-time consumer that its time has passed before it came
                self._publish_clock(min(bag_now, bag_time))
                self._next_clock = now + self._clock_period_ns
            if not paused and bag_now >= bag_time:
                return True
            wait = _PAUSED_POLL_S if paused else (bag_time - bag_now) / rate / 1e9
            if self._clock_pub is not None:
                wait = min(wait, max(self._next_clock - now, 0) / 1e9)
            self._stop.wait(min(wait, 0.05))
        return False

    def _publish_clock(self, bag_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = split_nanoseconds(max(bag_ns, 0))
        if self._clock_pub is not None:          # called only when the player publishes /clock
            self._clock_pub.publish(msg)

    def _publish(self, topic: str, data: bytes) -> bool:
        """Publish one message exactly once (waiting out pauses and a full writer history).

        False if the player is stopping.
        """
        pub = self._publishers_by_topic[topic]
        while not self._stop.is_set():
            with self._lock:
                paused = self._paused
                if paused:
                    self.paused_checks += 1
                else:
                    try:
                        pub.publish(data)
                    except _rclpy.RCLError:
                        if not self.context.ok():
                            return False
                        self.held_back += 1    # writer history full: try again
                        if topic not in self._held_topics:
                            self._held_topics.add(topic)
                            self.get_logger().info(
                                f'{topic}: held back by a slow subscriber (writer history full);'
                                ' retrying')
                    else:
                        self.played += 1
                        return True
            self._stop.wait(_PAUSED_POLL_S if paused else _POLL_S)
        return False

    def _play_once(self) -> bool:
        """One pass through the bag; False if stopped before its end."""
        first = True
        for m in self.reader.messages(list(self._publishers_by_topic), decode=None):
            if first:
                with self._lock:
                    self._bag0 = m.log_time_ns
                    self._wall0 = self.now_ns()
                first = False
            elif not self._wait_until(m.log_time_ns):
                return False
            if not self._publish(m.topic, m.data):
                return False
        return not first

    def _wait_subscribed(self) -> bool:
        """Wait until every publisher has matched ``wait_for_subscribers`` subscriptions; False if stopped.

        The match counted is the writer's own, not the graph's: a subscriber that sees the player may
        not be seen by it yet, and a volatile writer gives what it publishes before the match to nobody.
        """
        logged = False
        while not self._stop.is_set():
            waiting = [topic for topic, pub in self._publishers_by_topic.items()
                       if pub.get_subscription_count() < self._wait_for_subscribers]
            if not waiting:
                return True
            if not logged:
                logged = True
                self.get_logger().info(f'waiting for {self._wait_for_subscribers} subscriber(s) on '
                                       f'{", ".join(waiting)}')
            self._stop.wait(_PAUSED_POLL_S)
        return False

    def _wait_all_acknowledged(self, timeout_s: float) -> bool:
        """Wait until every matched subscriber has acknowledged everything; False if stopped or timed out.

        A subscriber that leaves, or whose process died, is unmatched and no longer counts. The wait
        lasts at most ``timeout_s`` (0 = no limit).
        """
        t0 = time.monotonic()
        logged = False
        while not self._stop.is_set():
            if all(pub.wait_for_all_acked(_ZERO) for pub in self._publishers_by_topic.values()):
                return True
            waited = time.monotonic() - t0
            if timeout_s and waited >= timeout_s:
                return False
            if waited > 5.0 and not logged:
                logged = True
                self.get_logger().info('waiting for the subscribers to take the last messages')
            self._stop.wait(0.01)
        return False

    def _run(self) -> None:
        try:
            if self._delay and self._stop.wait(self._delay):
                return
            while self._paused and not self._stop.is_set():   # start_paused
                with self._lock:
                    self.paused_checks += 1
                self._stop.wait(_PAUSED_POLL_S)
            if self._wait_for_subscribers and not self._wait_subscribed():
                return
            t0 = time.monotonic()
            while not self._stop.is_set():
                if not self._play_once():
                    break
                self.passes += 1
                if self._passes and self.passes >= self._passes:
                    break
            wall = time.monotonic() - t0
            acked = self._wait_all_acknowledged(self._finish_timeout)
            span = self.reader.duration_ns / 1e9
            self.summary = (
                f'Played {self.played} messages on {len(self._publishers_by_topic)} topics in '
                f'{wall:.2f} s ({self.passes} pass{"es" if self.passes != 1 else ""}, bag span '
                f'{span:.2f} s, rate {self._rate}; held back {self.held_back} times by slow '
                f'subscribers'
                + ('; stopped' if self._stop.is_set() else '' if acked
                   else '; NOT all acknowledged before finish_timeout') + ')')
            self.get_logger().info(self.summary)
        except Exception as e:   # raised by done() in main(); the thread must not die silently
            self.error = e
        finally:
            self.finished.set()
            self._finished_gc.trigger()          # wake the executor to see it now

    def done(self) -> bool:
        """Return True once playback has ended (not looping); raises what stopped the worker."""
        if self.error is not None:
            raise self.error
        return self.finished.is_set()

    def stop(self) -> None:
        """Stop playback: end the worker (waiting up to 5 s) and close the bag."""
        self._stop.set()
        if self._worker.is_alive():
            self._worker.join(timeout=5.0)
        self.reader.close()

    def destroy_node(self):
        """Stop playback before the node's DDS teardown."""
        self.stop()
        return super().destroy_node()


def main(args=None):
    """Run the bag_player node until playback has ended (the console script)."""
    run(BagPlayerNode, 'bag_player', args, done=BagPlayerNode.done)


if __name__ == '__main__':
    main()
