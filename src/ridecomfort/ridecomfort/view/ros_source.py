"""The ROS source of ``ridecomfort view``: a running ROS 2 graph forwarded to Foxglove.

The view's only rclpy module, imported only when a graph is served.

Raw subscriptions (the CDR bytes as received), QoS adapted to the publishers as
``bag_recorder_node`` does (reliable only if every publisher offers it, transient local only if
every publisher offers it), topics discovered periodically; each message goes out with its rmw
receive time, and the wall time is broadcast as the server time. The subscriptions keep
``queue_depth`` messages each.
"""

from __future__ import annotations

import collections
import logging
import time
from typing import Sequence

from foxglove.websocket import Capability
import rclpy
from rclpy.context import Context as RosContext
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ride_bag import qos as qos_mod
from ride_common.names import RECORDED_PREFIXES, qualified
from ridecomfort_ros import profiles
from ridecomfort_ros.discovery import discover_topics
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.transport import configure_transport

from .server import (
    DEFAULT_BACKLOG,
    DEFAULT_HOST,
    DEFAULT_PORT,
    LATCHED_DEPTH,
    LATCHED_TOPICS,
    TIME_PERIOD_S,
    ViewServer,
    _Session,
    ros2_schema,
)

log = logging.getLogger('ridecomfort.view')

#: Topics below these are served live besides the recorder's (``ride_bag.bag_recorder_node``).
EXTRA_PREFIXES = ('/tf', '/tf_static', '/diagnostics')


def default_prefixes() -> list[str]:
    """Live topics served by default: the recorder's prefixes plus TF and diagnostics."""
    recorded = [qualified(p) for p in RECORDED_PREFIXES]
    return recorded + [p for p in EXTRA_PREFIXES if p not in recorded]


class GraphViewServer(ViewServer):
    """Forwards a running ROS 2 graph to Foxglove clients; see :func:`serve_graph`.

    ``received`` counts the messages taken per topic (all of them go to the subscribed
    clients; the SDK drops a client's oldest ones only if that client falls ``backlog``
    behind). A client subscribing to a topic gets every message taken after its subscription
    is registered, and before them the latched topic's last ``LATCHED_DEPTH``.
    """

    mode = 'graph'

    def __init__(self, *, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 topics: Sequence[str] | None = None, prefixes: Sequence[str] | None = None,
                 discovery_period: float = 0.5, queue_depth: int = 1000,
                 backlog: int = DEFAULT_BACKLOG, name: str | None = None, context=None,
                 node_name: str = 'ridecomfort_view'):
        configure_transport()
        if not discovery_period > 0:
            raise ValueError('discovery_period must be > 0')
        if queue_depth < 1:
            raise ValueError('queue_depth must be >= 1')
        super().__init__(name=name or 'ridecomfort view: live graph', host=host, port=port,
                         backlog=backlog)
        self._topics_wanted = list(topics) if topics else []
        self._prefixes = list(prefixes) if prefixes else default_prefixes()
        self._depth = int(queue_depth)
        self.received: dict[str, int] = collections.Counter()
        self._subscriptions: dict[str, object] = {}
        self._latched: dict[str, collections.deque] = {}     # under the stream lock
        self._warned: set[str] = set()
        self._start_server(capabilities=[Capability.Time])
        self._own_context = context is None
        self._ros_context = RosContext() if context is None else context
        try:
            if self._own_context:
                # a private context: no rclpy signal handlers, the caller owns SIGINT/SIGTERM
                rclpy.init(context=self._ros_context,
                           signal_handler_options=SignalHandlerOptions.NO)
            self.node = Node(node_name, context=self._ros_context)
            self._executor = SingleThreadedExecutor(context=self._ros_context)
            self._executor.add_node(self.node)
            self.node.create_timer(discovery_period, self._discover)
            self.node.create_timer(TIME_PERIOD_S, self._tick)
        except BaseException:
            self._close_listener()
            if self._own_context:
                self._ros_context.try_shutdown()
            raise
        self._start_thread(self._spin, 'ridecomfort-view-graph')

    def _spin(self) -> None:
        self._discover()
        while not self._stop.is_set() and self._ros_context.ok():
            self._executor.spin_once(timeout_sec=0.1)

    def _tick(self) -> None:
        self._broadcast_time(time.time_ns())

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            log.warning('%s', text)

    def _discover(self) -> None:
        try:
            self._discover_topics()
        except RuntimeError:        # rclpy's RCLError: the context is shutting down
            if self._ros_context.ok() and not self._stop.is_set():
                raise

    def _discover_topics(self) -> None:
        # hidden topics too: the view serves what it is asked for
        for found in discover_topics(self.node, self._subscriptions, topics=self._topics_wanted,
                                     prefixes=self._prefixes, hidden=True):
            topic, type_name, cls = found.name, found.type_name, found.message_class
            if len(found.types) > 1:
                self._warn_once(topic, f'{topic} has several types {list(found.types)}; serving {type_name}')
            schema = ros2_schema(type_name) if cls is not None else None
            if schema is None:
                self._warn_once(topic, f'cannot serve {topic}: type {type_name} is not '
                                       f'installed')
                continue
            qos = profiles.profile_from_offer(qos_mod.adapted_request(found.offers, self._depth))
            latched = topic in LATCHED_TOPICS or qos.durability.short_key == 'transient_local'
            with self._stream_lock:
                if latched:
                    self._latched[topic] = collections.deque(maxlen=LATCHED_DEPTH)
                self.received[topic] += 0
                self._add_channel(topic, schema)
            self._subscriptions[topic] = self.node.create_subscription(
                cls, topic, self._callback_for(topic, latched), qos, raw=True)
            log.info('serving %s (%s, %s, %s)', topic, type_name, qos.reliability.short_key,
                     qos.durability.short_key)

    def _callback_for(self, topic: str, latched: bool):

        def forward(data: bytes, info: dict) -> None:
            t = info.get('received_timestamp') or time.time_ns()
            with self._stream_lock:
                if latched:
                    self._latched[topic].append((t, data))
                self._deliver(topic, data, t)
                self.received[topic] += 1

        def callback(data: bytes, info: dict) -> None:
            forward(data, info)
            for d, i in take_queued(self._subscriptions[topic]):
                forward(d, i)
        return callback

    def _joined(self, session: _Session, topic: str) -> None:
        for t, data in self._latched.get(topic, ()):
            session.send(topic, data, t)

    def _teardown(self) -> None:
        self._executor.remove_node(self.node)
        self.node.destroy_node()
        self._executor.shutdown(timeout_sec=1.0)
        if self._own_context:
            self._ros_context.try_shutdown()

    def info(self) -> dict:
        """Return the summary with the messages received per topic."""
        return super().info() | {'received': dict(self.received)}


def serve_graph(host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                topics: Sequence[str] | None = None, prefixes: Sequence[str] | None = None, *,
                discovery_period: float = 0.5, queue_depth: int = 1000,
                backlog: int = DEFAULT_BACKLOG, name: str | None = None,
                context=None) -> GraphViewServer:
    """Serve the topics of a running ROS 2 graph to Foxglove over WebSocket; return the running server.

    Its rclpy node spins in a thread of its own.

    :param topics: exact topic names to serve; empty/None = every topic discovered under
        ``prefixes`` (default :func:`default_prefixes`: /road, /vehicle, /comfort,
        /suspension_optimizer, /clock, /tf, /tf_static, /diagnostics).
    :param discovery_period: how often new topics are looked for, s.
    :param queue_depth: history depth of the subscriptions.
    :param context: an initialised rclpy Context to use (default: a private one, created and
        shut down by the server, with no signal handlers).
    """
    return GraphViewServer(host=host, port=port, topics=topics, prefixes=prefixes,
                           discovery_period=discovery_period, queue_depth=queue_depth,
                           backlog=backlog, name=name, context=context)
