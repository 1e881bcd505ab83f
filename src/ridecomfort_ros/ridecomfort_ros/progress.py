"""A consumer's ``~/progress``, written once for the vehicle, the comfort monitor and the recorder.

The road node in fast mode paces on these reports (:mod:`ride_common.names`, ``PROGRESS``):
``header.stamp`` = the ride time up to which the consumer has taken and processed everything,
``header.frame_id`` = the reporter's identity, unique per node instance. A reporter

* says from its creation that it is there but *waiting* (``PROGRESS_WAITING``) for its input
  subscriptions to match, then *ready* (``PROGRESS_READY``) once ``ready()`` is true (they have
  matched a publisher) while it has nothing to report in this ride yet: the road starts a ride
  on the ready ones (they hold it from its start; a waiting one would miss the ride's start and
  joins it with its first report), and waits for them at start-up (``wait_for_reporters``)
  instead of sleeping;
* sends a new value at once, or at most every ``min_period_s`` (the rest goes out when due);
* repeats its latest message every ``PROGRESS_HEARTBEAT_S`` of wall time while it lives (a
  heartbeat), so the road can tell a consumer that is gone (killed: DDS keeps its publisher
  matched for its lease, some 20 s) from one with nothing new to say;
* after :meth:`reset` (a new ride: the old value means nothing in it) says ready (or waiting)
  again until its next value;
* says when it leaves (:meth:`leave`, from the node's ``destroy_node``), so the road stops
  waiting for it at once.

A reporter may be used from a thread besides the executor's (the recorder's take thread): its
methods hold a lock of their own.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable
import uuid

from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from std_msgs.msg import Header

from ride_common import names
from ride_common.timestamps import split_nanoseconds

from . import profiles

#: Wall time (s) a leaving reporter waits for the road to acknowledge its goodbye.
LEAVE_ACK_S = 0.5


class ProgressReporter:
    """``~/progress`` of ``node`` (see the module docstring); ``report()`` the ride time in ns."""

    def __init__(self, node, ready: Callable[[], bool], min_period_s: float = 0.0,
                 heartbeat_s: float = names.PROGRESS_HEARTBEAT_S, topic: str = names.PROGRESS):
        self.node, self.ready = node, ready
        self.publisher = node.create_publisher(Header, topic, profiles.PROGRESS_QOS)
        self.identity = f'{node.get_fully_qualified_name()}#{uuid.uuid4().hex[:8]}'
        self.min_period_s = float(min_period_s)
        self.heartbeat_s = float(heartbeat_s)
        #: the last value sent (ns; None: nothing to repeat) and when (monotonic s)
        self.sent_ns: int | None = None
        self.sent_at = -math.inf
        self._pending: int | None = None
        self._left = False
        self._lock = threading.RLock()
        self._msg = Header()
        self._msg.frame_id = names.progress_frame(self.identity)
        self._state_msgs = {ready: Header(frame_id=names.progress_frame(
            self.identity, names.PROGRESS_READY if ready else names.PROGRESS_WAITING)) for ready in (False, True)}
        self.timer = node.create_timer(self.heartbeat_s / 2, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._announce(False)                # there from now on (latched: a later road hears it too)

    def report(self, t_ns: int) -> None:
        """Report that the consumer has processed everything up to ``t_ns`` (ride time, ns)."""
        with self._lock:
            t_ns = int(t_ns)
            if t_ns == self.sent_ns and self._pending is None:
                return
            if time.monotonic() - self.sent_at >= self.min_period_s:
                self._send(t_ns)
            else:
                self._pending = t_ns

    def flush(self) -> None:
        """Send a value held back by ``min_period_s`` if it is due."""
        with self._lock:
            if self._pending is not None and time.monotonic() - self.sent_at >= self.min_period_s:
                self._send(self._pending)

    def reset(self) -> None:
        """Start a new ride: stop repeating the old value (ready, or waiting, until the next report)."""
        with self._lock:
            self.sent_ns, self._pending = None, None

    def leave(self) -> None:
        """Say goodbye (once): the road stops pacing on this reporter at once."""
        with self._lock:
            if self._left:
                return
            self._left = True
            self.timer.cancel()
            msg = Header(frame_id=names.progress_frame(self.identity, names.PROGRESS_LEFT))
            msg.stamp.sec, msg.stamp.nanosec = split_nanoseconds(self.sent_ns or 0)
            if self._publish(msg):
                self.publisher.wait_for_all_acked(Duration(seconds=LEAVE_ACK_S))

    def _tick(self) -> None:
        with self._lock:
            self.flush()
            # ticks every half period, so no two messages are more than a period apart
            if time.monotonic() - self.sent_at < self.heartbeat_s / 2 or self._left:
                return
            if self.sent_ns is not None:
                self._send(self.sent_ns)
            else:
                self._announce(self.ready())

    def _announce(self, ready: bool) -> None:
        if self._publish(self._state_msgs[ready]):
            self.sent_at = time.monotonic()

    def _send(self, t_ns: int) -> None:
        if self._left:
            return
        self._msg.stamp.sec, self._msg.stamp.nanosec = split_nanoseconds(t_ns)
        if self._publish(self._msg):
            self.sent_ns, self._pending = t_ns, None
            self.sent_at = time.monotonic()

    def _publish(self, msg: Header) -> bool:
        try:
            self.publisher.publish(msg)
        except _rclpy.RCLError:
            if self.node.context.ok():
                raise
            return False                    # the context is already shut down
        return True
