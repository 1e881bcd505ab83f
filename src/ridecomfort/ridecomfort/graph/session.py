"""Driving the running graph from a script: rides, the optimiser service, the comfort summary.

What the README's main job, the end-to-end test and the graph benchmark do with the nodes,
through their public interfaces only (services and topics).
"""

from __future__ import annotations

import json
import math
import time

import rclpy
from rclpy.client import Client
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from ride_common import names
from ride_common.constants import AXLES
from ridecomfort_ros import profiles
from ridecomfort_ros.services import RESEND_S, call_idempotent
from ridecomfort_ros.stamps import seconds
from road_profile.wheel_inputs import TransportDelay, delay_samples

from .processes import GraphError


def road_samples(length_m: float, speed: float, fs: float) -> int:
    """Return the road samples over ``length_m`` at spacing v / fs (the first at distance 0)."""
    return int(math.floor(length_m / (speed / fs) + 1e-9)) + 1


def ride_samples(length_m: float, speed: float, fs: float, wheelbase: float) -> int:
    """Return the seat samples of a ride over ``length_m`` of road.

    They are the road's samples at spacing v / fs minus those that only feed the rear wheel.
    """
    return road_samples(length_m, speed, fs) - TransportDelay(delay_samples(wheelbase, speed, fs)).first_index


#: The comfort node's latest progress messages a session keeps (besides its first).
PROGRESS_KEPT = 10_000


class RideSession:
    """A probe node with clients for the graph's services (own context; close() when done).

    Service names are relative: ``namespace`` is the graph's.
    """

    def __init__(self, name: str = 'ride_session', namespace: str = ''):
        self.context = Context()
        # no rclpy signal handlers: SIGINT stays Python's KeyboardInterrupt (and the graph
        # command makes SIGTERM one), so the runner's finally stops the node processes
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node(name, namespace=namespace or None, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._clients: dict[str, Client] = {}
        self.drives = 0
        self._recorder_progress = -math.inf
        self._recorder_sub: Subscription | None = None
        #: the comfort node's ~/progress messages, (source time s, stamp s, a report?): what
        #: DriveClock times the drives' ends by. Subscribed for the session's life, from its
        #: start, so that it has matched before a drive's end (deep, as the road's: no report is
        #: displaced by the next before it is taken)
        self.comfort_progress: list[tuple[float, float, bool]] = []
        self.node.create_subscription(Header, 'comfort_eval/progress',
                                      self._on_comfort_progress,  # type: ignore[arg-type]
                                      profiles.PROGRESS_WATCH_QOS)

    def recorder_reached(self, stamp_s: float | None) -> bool:
        """Return whether the recorder's ~/progress says it has written the ride up to ``stamp_s``.

        True as well when ``stamp_s`` is None; subscribes on first use.
        """
        if self._recorder_sub is None:
            self._recorder_sub = self.node.create_subscription(
                Header, 'bag_recorder/progress', self._on_recorder, profiles.PROGRESS_QOS)
        return stamp_s is None or self._recorder_progress >= stamp_s - 1e-6

    def _on_recorder(self, msg: Header):
        if not names.parse_progress_frame(msg.frame_id)[1]:           # a report (not ready, left)
            self._recorder_progress = max(self._recorder_progress, seconds(msg.stamp))

    def _on_comfort_progress(self, msg: Header, info):
        # rclpy annotates the callback as taking the message only, but passes a two-parameter
        # callback the MessageInfo too (Subscription.CallbackType.WithMessageInfo)
        report = not names.parse_progress_frame(msg.frame_id)[1]      # not ready, waiting or left
        self.comfort_progress.append((info['source_timestamp'] * 1e-9, seconds(msg.stamp), report))
        if len(self.comfort_progress) > 2 * PROGRESS_KEPT:    # an endless road: the first and the latest
            del self.comfort_progress[1:-PROGRESS_KEPT]

    def spin(self, seconds: float):
        """Execute one ready callback of the session, waiting up to ``seconds`` s for one."""
        self.executor.spin_once(timeout_sec=seconds)

    def call(self, service: str, timeout: float = 60.0, idempotent: bool = False) -> Trigger.Response:
        """Call the Trigger ``service`` and return its answer; TimeoutError after ``timeout`` s.

        ``idempotent``: the request may be carried out twice (a summary, a reset), so it is sent
        again when its reply may have been lost (:mod:`ridecomfort_ros.services`).
        """
        client = self._clients.get(service) or self._clients.setdefault(
            service, self.node.create_client(Trigger, service))
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{service} is not available')
            self.spin(0.05)
        left = max(0.0, deadline - time.monotonic())
        answer = call_idempotent(client, Trigger.Request(), self._wait, left, resend_s=RESEND_S if idempotent
                                 else math.inf)
        if answer is None:
            raise TimeoutError(f'no answer from {service} within {timeout:g} s')
        return answer

    def _wait(self, future, seconds: float) -> bool:
        """Spin until ``future`` is done or ``seconds`` (s) pass; whether it is done."""
        deadline = time.monotonic() + seconds
        while not future.done() and time.monotonic() < deadline:
            self.spin(min(0.05, max(0.0, deadline - time.monotonic())))
        return future.done()

    def comfort_summary(self) -> dict | None:
        """Return the comfort node's summary of the ride so far (None before its first sample)."""
        answer = self.call('comfort_eval/summary', idempotent=True)
        return json.loads(answer.message) if answer.success else None

    def comfort_samples(self) -> int:
        """Return the seat samples the comfort node has evaluated."""
        summary = self.comfort_summary()
        return summary['samples'] if summary else 0

    def optimize(self, timeout: float = 300.0) -> dict:
        """Call the optimiser service and return its result; GraphError when it failed."""
        answer = self.call('suspension_optimizer/optimize', timeout)
        if not answer.success:
            raise GraphError(f'optimisation failed: {answer.message}')
        return json.loads(answer.message)

    def close(self):
        """Shut the executor, the probe node and the session's context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def drive_end(progress: list[tuple[float, float, bool]], first_wall: float,
              last_stamp_s: float) -> tuple[float | None, bool]:
    """Return when a drive's last sample was evaluated, and whether that is known.

    ``progress``: the comfort node's ``~/progress`` messages as heard, (source time s, stamp s,
    a report?); ``first_wall``: the source time of the drive's first sample, s. The end is the
    earliest report of ``last_stamp_s`` sent after ``first_wall`` (the latched report of the
    drive before, on the same road, ends at the same stamp but was sent before). It is known if
    some message was sent before it: then the subscription had matched before the report went
    out; otherwise what was heard may be a heartbeat's later repeat of it. (None, False): no
    such report yet.
    """
    ends = [t for t, stamp, report in progress if report and t >= first_wall and stamp >= last_stamp_s - 1e-6]
    if not ends:
        return None, False
    end = min(ends)
    return end, any(t < end for t, _, _ in progress)


def untimed_reason(progress: list[tuple[float, float, bool]], first_wall: float | None,
                   last_stamp_s: float | None) -> str | None:
    """Say why a drive has no wall time, with the figures (None: it has one; see :func:`drive_end`)."""
    if first_wall is None:
        return 'no wall time: the road\'s first sample was not heard'
    if last_stamp_s is None:
        return 'no wall time: an endless road has no last sample'
    end, known = drive_end(progress, first_wall, last_stamp_s)
    if end is None:
        return (f'no wall time: the comfort node\'s report of the last sample (t = {last_stamp_s:g} s) '
                f'was not heard')
    if not known:
        return (f'no wall time: the comfort node\'s report of the last sample (t = {last_stamp_s:g} s) was '
                f'heard only as its latched value, sent {end - first_wall:.2f} s after the first sample: this '
                f'process had not yet matched the node\'s ~/progress when the report went out, so when the '
                f'drive ended is unknown')
    return None


class DriveClock:
    """When a drive really ran, from the source timestamps of the messages that say so.

    The start: the source timestamp (the publisher's wall clock) of the road's ``~/started``
    (latched, sent just before its first block) or of its first /clock, whichever is earlier.
    The end: that of the comfort node's first ``~/progress`` report reaching ``last_stamp_s``,
    its last evaluated sample. Message source stamps say when the nodes did it, not when this
    process got round to reading them, and the messages are kept, so the order in which they
    arrive does not matter (the road's start can come after the end when its subscription
    matched late).

    The end is known only if the session's progress subscription (``RideSession.comfort_progress``)
    matched before the report was sent (:func:`drive_end`); else the wall time is None: not
    measured, rather than a heartbeat repeat's later time (a short drive looked as long as the
    time to the next repeat).
    """

    def __init__(self, session: RideSession, last_stamp_s: float | None):
        self.session, self.last_stamp_s = session, last_stamp_s
        #: the source time of the road's first published sample, s (None: not heard yet)
        self.first_wall: float | None = None
        node = session.node
        # rclpy annotates the callback as taking the message only, but passes a two-parameter
        # callback the MessageInfo too (Subscription.CallbackType.WithMessageInfo)
        self._subs = [
            node.create_subscription(Header, names.ROAD_STARTED_TOPIC, self._on_start,  # type: ignore[arg-type]
                                     profiles.LATCHED_QOS),
            # reliable, as the road offers it: the road starts once it has matched this reader
            node.create_subscription(Clock, names.CLOCK, self._on_start,  # type: ignore[arg-type]
                                     profiles.ROAD_QOS)]

    def _on_start(self, msg: Header | Clock, info):
        wall = info['source_timestamp'] * 1e-9
        if self.first_wall is None or wall < self.first_wall:
            self.first_wall = wall

    def _end(self) -> tuple[float | None, bool]:
        first = self.first_wall
        if first is None or self.last_stamp_s is None:
            return None, False
        return drive_end(self.session.comfort_progress, first, self.last_stamp_s)

    @property
    def untimed_reason(self) -> str | None:
        """Why the drive has no wall time, with the figures (None exactly when ``wall_s`` is known)."""
        return untimed_reason(self.session.comfort_progress, self.first_wall, self.last_stamp_s)

    @property
    def last_wall(self) -> float | None:
        """The source time of the comfort node's report of the last sample, s (None: not known)."""
        end, known = self._end()
        return end if known else None

    @property
    def done(self) -> bool:
        """Whether both the first sample and the report of the last one have been heard."""
        return self._end()[0] is not None

    @property
    def wall_s(self) -> float | None:
        """The wall time from the first published to the last evaluated sample, s (None: not measured)."""
        first, last = self.first_wall, self.last_wall
        return None if first is None or last is None else last - first

    def close(self):
        """Destroy the clock's subscriptions."""
        for sub in self._subs:
            self.session.node.destroy_subscription(sub)


def ride_table(before: dict, after: dict) -> str:
    """Render the before/after comparison of two comfort summaries as a text table."""
    rows = [
        ('seat a_w (W_k)', 'm/s^2', lambda s: s['aw']),
        ('MTVV', 'm/s^2', lambda s: s['mtvv']),
        ('VDV', 'm/s^1.75', lambda s: s['vdv']),
        ('crest factor', '', lambda s: s['crest_factor']),
        ('front RDL rms', '', lambda s: s['rdl']['front']['rms']),
        ('rear RDL rms', '', lambda s: s['rdl']['rear']['rms']),
        ('front RDL max |.|', '', lambda s: s['rdl']['front']['max_abs']),
        ('rear RDL max |.|', '', lambda s: s['rdl']['rear']['max_abs']),
        ('front deflection rms', 'm', lambda s: s['deflection']['front']['rms']),
        ('rear deflection rms', 'm', lambda s: s['deflection']['rear']['rms']),
        ('front deflection 3 sigma', 'm', lambda s: s['deflection']['front']['three_sigma']),
        ('rear deflection 3 sigma', 'm', lambda s: s['deflection']['rear']['three_sigma']),
    ]
    out = [f'{"":<26}{"unit":<10}{"before":>12}{"after":>12}{"change":>10}']
    for label, unit, get in rows:
        b, a = get(before), get(after)
        out.append(f'{label:<26}{unit:<10}{b:12.4f}{a:12.4f}{100 * (a / b - 1):+9.1f}%')
    for label, s in (('comfort before', before), ('comfort after', after)):
        out.append(f'{label:<26}{" / ".join(s["comfort"])}')
    lift = [f'{axle} {100 * s["rdl"][axle]["lift_off_fraction"]:.2f}%'
            for s in (before, after) for axle in AXLES]
    out.append(f'{"wheel off the ground":<26}before: {lift[0]}, {lift[1]}; after: {lift[2]}, {lift[3]}')
    return '\n'.join(out)
