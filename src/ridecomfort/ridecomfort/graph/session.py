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

    def spin(self, seconds: float):
        """Execute one ready callback of the session, waiting up to ``seconds`` s for one."""
        self.executor.spin_once(timeout_sec=seconds)

    def call(self, service: str, timeout: float = 60.0) -> Trigger.Response:
        """Call the Trigger ``service`` and return its answer; TimeoutError after ``timeout`` s."""
        client = self._clients.get(service) or self._clients.setdefault(
            service, self.node.create_client(Trigger, service))
        deadline = time.monotonic() + timeout
        while not client.service_is_ready():
            if time.monotonic() > deadline:
                raise TimeoutError(f'{service} is not available')
            self.spin(0.05)
        future = client.call_async(Trigger.Request())
        while not future.done():
            if time.monotonic() > deadline:
                raise TimeoutError(f'no answer from {service} within {timeout:g} s')
            self.spin(0.05)
        return future.result()

    def comfort_summary(self) -> dict | None:
        """Return the comfort node's summary of the ride so far (None before its first sample)."""
        answer = self.call('comfort_eval/summary')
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


class DriveClock:
    """When a drive really ran, from the source timestamps of the messages that say so.

    The source timestamp (the publisher's wall clock) of the road's first /clock message, i.e.
    its first published sample, and of the comfort node's ``~/progress`` reaching
    ``last_stamp_s``, its last evaluated sample. Message source stamps say when the nodes did
    it, not when this process got round to reading them.
    """

    def __init__(self, session: RideSession, last_stamp_s: float | None):
        self.session, self.last_stamp_s = session, last_stamp_s
        self.first_wall: float | None = None
        self.last_wall: float | None = None
        node = session.node
        # rclpy annotates the callback as taking the message only, but passes a two-parameter
        # callback the MessageInfo too (Subscription.CallbackType.WithMessageInfo)
        self._subs = [
            # reliable, as the road offers it: the road starts once it has matched this reader,
            # and keeps what it sent until the reader has it, so the first /clock is heard even
            # when this side matches the road a moment later (best effort lost it then)
            node.create_subscription(Clock, names.CLOCK, self._on_clock,  # type: ignore[arg-type]
                                     profiles.ROAD_QOS),
            node.create_subscription(Header, 'comfort_eval/progress', self._on_progress,  # type: ignore[arg-type]
                                     profiles.PROGRESS_QOS)]

    def _on_clock(self, msg: Clock, info):
        if self.first_wall is None:
            self.first_wall = info['source_timestamp'] * 1e-9

    def _on_progress(self, msg: Header, info):
        # the latched report of the drive before (the same road ends at the same stamp) was sent
        # before this drive's first sample: it is not this drive's end
        wall = info['source_timestamp'] * 1e-9
        if names.parse_progress_frame(msg.frame_id)[1]:
            return                                  # ready or left: not a report
        if self.last_stamp_s is not None and self.last_wall is None and self.first_wall is not None \
                and wall >= self.first_wall and seconds(msg.stamp) >= self.last_stamp_s - 1e-6:
            self.last_wall = wall

    @property
    def done(self) -> bool:
        """Whether both the first sample and the last evaluated one have been heard."""
        return self.first_wall is not None and self.last_wall is not None

    @property
    def wall_s(self) -> float | None:
        """The wall time from the first published to the last evaluated sample, s (None: not done)."""
        if self.first_wall is None or self.last_wall is None:
            return None
        return self.last_wall - self.first_wall

    def close(self):
        """Destroy the clock's two subscriptions."""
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
