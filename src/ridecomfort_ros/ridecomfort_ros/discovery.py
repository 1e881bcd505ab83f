"""The topics of a running graph that a recorder or a live view takes, with their publishers' QoS.

One rule for ``bag_recorder_node`` and ``ridecomfort view``'s ROS source: a topic is taken once
it has a publisher (its QoS is known then), by exact name or below a prefix, hidden ones only
when asked; each comes with the publishers of its first type and their offered QoS (the offers
of :mod:`ride_bag.qos`, from which the caller adapts its request). Uses only the node given:
importing it loads no rclpy.
"""

from __future__ import annotations

from collections.abc import Collection, Container, Sequence
import dataclasses
from typing import Any

from ride_common.names import is_hidden, matches

from .messages import message_class
from .profiles import offer_from_profile


@dataclasses.dataclass(frozen=True)
class GraphTopic:
    """A topic found on the graph.

    ``types``: every type it is published or subscribed with (the first, ``type_name``, is
    taken); ``publishers``: rclpy's endpoint infos of its publishers of that type; ``offers``:
    their offered QoS (:func:`ridecomfort_ros.profiles.offer_from_profile`); ``message_class``:
    the installed message class of the type, or None.
    """

    name: str
    types: tuple[str, ...]
    publishers: tuple[Any, ...]
    offers: list[dict]
    message_class: type | None

    @property
    def type_name(self) -> str:
        """The type taken: the first the graph lists."""
        return self.types[0]


def wanted(topic: str, *, topics: Collection[str] = (), prefixes: Sequence[str] = (), hidden: bool = True,
           exclude: Container[str] = ()) -> bool:
    """Tell whether ``topic`` is taken.

    Not if it is in ``exclude``; else if it is one of ``topics``, when any are given; else if it
    is below one of ``prefixes`` (:func:`ride_common.names.matches`) and, unless ``hidden``, not
    hidden (:func:`ride_common.names.is_hidden`).
    """
    if topic in exclude:
        return False
    if topics:
        return topic in topics
    return matches(topic, prefixes) and (hidden or not is_hidden(topic))


def discover_topics(node, known: Container[str] = (), *, topics: Collection[str] = (),
                    prefixes: Sequence[str] = (), hidden: bool = True,
                    exclude: Container[str] = ()) -> list[GraphTopic]:
    """Return the graph's topics that ``node`` sees, not in ``known``, :func:`wanted` and published.

    A topic with subscribers only is left for a later call (its QoS comes with a publisher).
    In the graph's order.
    """
    found = []
    for topic, types in node.get_topic_names_and_types():
        if topic in known or not wanted(topic, topics=topics, prefixes=prefixes, hidden=hidden,
                                        exclude=exclude):
            continue
        publishers = node.get_publishers_info_by_topic(topic)
        if not publishers:
            continue
        type_name = types[0]
        taken = tuple(p for p in publishers if p.topic_type == type_name)
        found.append(GraphTopic(topic, tuple(types), taken, [offer_from_profile(p.qos_profile) for p in taken],
                                message_class(type_name)))
    return found
