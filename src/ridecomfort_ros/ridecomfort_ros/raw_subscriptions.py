"""Subscriptions without rclpy's per-message callback, for a node that takes in bulk.

:class:`RawSubscription` is an rcl subscription with its events (message lost, incompatible
QoS), read by polling; :class:`RawSubscriptions` makes many of them one rclpy Waitable whose
execution hands the ready ones to a take function. The bag recorder takes its topics this way:
each rclpy callback, and each event handler waitable, costs every executor round trip
(``ride_bag/docs/bag_format.md``). rclpy has no public API for a subscription without a
callback, hence ``rclpy.impl``.
"""

from __future__ import annotations

from contextlib import ExitStack
from typing import Any, Callable, override

from rclpy.event_handler import QoSSubscriptionEventType, UnsupportedEventTypeError
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rclpy.type_support import check_is_valid_msg_type
from rclpy.waitable import NumberOfEntities, Waitable


class RawSubscription:
    """An rcl subscription and its events (message lost, incompatible QoS), without rclpy's per-message callback.

    The events are read (polled) every progress period, not waited on: in a wait set they woke their waiter on
    the subscription's messages, so the executor woke, found no event and went back to waiting for each message
    (docs/bag_format.md).
    """

    EVENTS = {'lost': QoSSubscriptionEventType.RCL_SUBSCRIPTION_MESSAGE_LOST,
              'incompatible_qos': QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS}

    def __init__(self, node: Node, cls, topic: str, qos: QoSProfile):
        check_is_valid_msg_type(cls)      # loads the type support, as create_subscription does
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, cls, topic, qos.get_c_qos_profile())
        self.msg_type, self.qos_profile, self.topic = cls, qos, topic
        self.events: dict[str, Any] = {}      # rclpy's EventHandle (its C extension carries no types)
        for kind, event_type in self.EVENTS.items():
            try:
                with self.handle:
                    self.events[kind] = _rclpy.EventHandle(self.handle, event_type)
            except UnsupportedEventTypeError:
                pass                       # this rmw does not report it

    @property
    def topic_name(self) -> str:
        """Return the subscription's fully qualified topic name."""
        with self.handle:
            return self.handle.get_topic_name()

    def get_publisher_count(self) -> int:
        """Return the number of publishers matched to the subscription."""
        with self.handle:
            return self.handle.get_publisher_count()

    def destroy(self) -> None:
        """Destroy the events and the subscription once they are not in use."""
        for event in self.events.values():
            event.destroy_when_not_in_use()
        self.handle.destroy_when_not_in_use()


class RawSubscriptions(Waitable):
    """Every recording subscription as one waitable, where the executor takes.

    That is with take_thread false, or without the compiled take loop: one execution takes what waits on
    each ready subscription.
    No per-message callback, no rclpy take of the first message (so the compiled take sees every
    message's publisher).
    """

    def __init__(self, node: Node, take: Callable[[list], None]):
        super().__init__(node.default_callback_group)
        self._take = take
        #: what is waited on: objects with a ``subscription`` (a RawSubscription)
        self.states: list = []
        self._waited: list = []
        self._indices: list[int] = []
        self._ready: list = []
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

    @override
    def get_num_entities(self):
        return NumberOfEntities(num_subs=len(self.states))

    @override
    def add_to_wait_set(self, wait_set):
        self._waited = list(self.states)
        self._indices = [wait_set.add_subscription(s.subscription.handle) for s in self._waited]

    @override
    def is_ready(self, wait_set):
        self._ready = [s for s, i in zip(self._waited, self._indices)
                       if wait_set.is_ready('subscription', i)]
        return bool(self._ready)

    @override
    def take_data(self):
        ready, self._ready = self._ready, []
        return ready

    @override
    async def execute(self, ready):
        self._take(ready)


