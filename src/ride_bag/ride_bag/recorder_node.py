"""bag_recorder_node: record the suite's topics to a rosbag2-compatible MCAP bag.

Parameters (the contract):

* ``output`` - bag directory to create (default ``bags/<UTC timestamp>`` under the working
  directory). An existing path is refused: the node logs an error and exits non-zero.
* ``topics`` - topic names to record; empty = every topic it discovers whose name is under
  one of ``topic_prefixes``, re-checked every ``discovery_period`` s while recording.
* ``topic_prefixes`` - default ``/road/``, ``/vehicle/``, ``/comfort/``,
  ``/suspension_optimizer/``, ``/clock`` (an entry matches that name and names below it).
* ``max_bag_size`` (bytes), ``max_bag_duration`` (s) - split into ``_1.mcap``, ... (0 = off).
* ``compression`` - ``''`` (off, as rosbag2), ``'zstd'`` or ``'lz4'`` chunk compression.
* ``chunk_size`` (bytes), ``flush_period`` (s) - the open chunk is written out when full and
  at least every ``flush_period``, so SIGKILL loses at most that much.
* ``queue_depth`` - subscription history depth.

Like ``ros2 bag record``: raw subscriptions (the CDR bytes are stored as received), QoS
adapted to the publishers' offers (reliable only if all offer reliable, transient local only
if all offer it), the offers stored as channel QoS metadata, ``log_time`` = rmw receive time
(the node clock under ``use_sim_time``; nothing is written before the first /clock) and
``publish_time`` = source time. SIGINT/SIGTERM close the bag properly.
"""

from __future__ import annotations

import datetime
import os

import rclpy
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                ParameterDescriptor)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from ridecomfort_ros import contract
from ridecomfort_ros.parameters import string_list
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.runtime import run

from . import qos as qos_mod
from .errors import BagError
from .reader import message_class
from .writer import DEFAULT_CHUNK_SIZE, BagWriter

DEFAULT_PREFIXES = list(contract.RECORDED_PREFIXES)


def default_output() -> str:
    return os.path.join('bags', datetime.datetime.now(datetime.timezone.utc)
                        .strftime('%Y_%m_%d-%H_%M_%S'))


def matches(topic: str, prefixes) -> bool:
    """True if ``topic`` is one of ``prefixes`` or below one (``/a/`` and ``/a`` match ``/a/b``)."""
    for p in prefixes:
        if not p:
            continue
        base = p.rstrip('/')
        if topic == base or topic.startswith(base + '/'):
            return True
    return False


class BagRecorder(Node):
    """Subscribes (raw) to the chosen topics and writes every message to a BagWriter."""

    def __init__(self, **kwargs):
        super().__init__('bag_recorder', **kwargs)
        self.declare_parameter('output', '', ParameterDescriptor(
            description='bag directory to create (must not exist); default bags/<UTC time>',
            read_only=True))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to record; empty = all discovered under topic_prefixes',
            read_only=True))
        self.declare_parameter('topic_prefixes', DEFAULT_PREFIXES, ParameterDescriptor(
            description='namespaces/topics recorded when topics is empty', read_only=True))
        self.declare_parameter('max_bag_size', 0, ParameterDescriptor(
            description='split the bag when a file reaches this many bytes (0 = off, else >= 1024)',
            integer_range=[IntegerRange(from_value=0, to_value=2**62, step=1)], read_only=True))
        self.declare_parameter('max_bag_duration', 0.0, ParameterDescriptor(
            description='split the bag when a file spans this many seconds (0 = off)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1e9)],
            read_only=True))
        self.declare_parameter('compression', '', ParameterDescriptor(
            description="chunk compression: '' (off), 'zstd' or 'lz4'", read_only=True))
        self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, ParameterDescriptor(
            description='uncompressed MCAP chunk size in bytes',
            integer_range=[IntegerRange(from_value=1024, to_value=1 << 30, step=1)],
            read_only=True))
        self.declare_parameter('flush_period', 1.0, ParameterDescriptor(
            description='write the open chunk out at least this often, s (0 = only when full)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0)],
            read_only=True))
        self.declare_parameter('queue_depth', 1000, ParameterDescriptor(
            description='history depth of the recording subscriptions',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)],
            read_only=True))
        self.declare_parameter('discovery_period', 0.5, ParameterDescriptor(
            description='how often new topics are looked for, s',
            floating_point_range=[FloatingPointRange(from_value=0.05, to_value=60.0)],
            read_only=True))

        output = self.get_parameter('output').value or default_output()
        self._topics = string_list(self, 'topics')
        self._prefixes = string_list(self, 'topic_prefixes')
        self._depth = self.get_parameter('queue_depth').value
        self._sim_time = self.get_parameter('use_sim_time').value
        self.writer = BagWriter(
            output,
            chunk_size=self.get_parameter('chunk_size').value,
            compression=self.get_parameter('compression').value,
            max_bag_size=self.get_parameter('max_bag_size').value,
            max_bag_duration_ns=int(self.get_parameter('max_bag_duration').value * 1e9),
            flush_period_s=self.get_parameter('flush_period').value)
        self._subscriptions_by_topic = {}
        self._warned: set[str] = set()
        self.received = 0
        self.get_logger().info(f'Recording to {self.writer.path}')
        self._discover()
        self.create_timer(self.get_parameter('discovery_period').value, self._discover)
        flush = self.get_parameter('flush_period').value
        if flush > 0:
            self.create_timer(min(flush, 1.0) / 2, self.writer.poll)

    def _wanted(self, topic: str) -> bool:
        if self._topics:
            return topic in self._topics
        return matches(topic, self._prefixes)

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
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or not self._wanted(topic):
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
            self._subscriptions_by_topic[topic] = self.create_subscription(
                cls, topic, self._callback_for(topic), qos, raw=True)
            self.get_logger().info(
                f'Subscribed to {topic} ({type_name}, {qos.reliability.short_key}, '
                f'{qos.durability.short_key})')

    def _callback_for(self, topic: str):
        def callback(data: bytes, info: dict) -> None:
            self.on_message(topic, data, info)
            self._drain(topic)
        return callback

    def _drain(self, topic: str) -> None:
        """Take the messages already queued on ``topic`` (see :mod:`ridecomfort_ros.queued`)."""
        for data, info in take_queued(self._subscriptions_by_topic[topic]):
            self.on_message(topic, data, info)

    def on_message(self, topic: str, data: bytes, info: dict) -> None:
        if self._sim_time:
            log_time = self.get_clock().now().nanoseconds
            if log_time <= 0:
                return   # as rosbag2: nothing is written before the first /clock
        else:
            log_time = info['received_timestamp']
        self.writer.write(topic, data, log_time, info.get('source_timestamp') or log_time)
        self.received += 1

    def close(self) -> None:
        """Close the bag (final metadata record, summary, metadata.yaml). Idempotent."""
        if not self.writer.closed:
            self.writer.close()
            # after SIGINT/SIGTERM the context is gone: log to the console only (no rosout)
            logger = self.get_logger() if self.context.ok() else \
                rclpy.logging.get_logger('bag_recorder.close')
            logger.info(
                f'Bag closed: {self.writer.path} ({self.writer.message_count} messages, '
                f'{len(self._subscriptions_by_topic)} topics)')

    def destroy_node(self):
        self.close()
        return super().destroy_node()


def main(args=None):
    # the bag is closed before the node's DDS teardown; the watchdog leaves its closing room
    run(BagRecorder, 'bag_recorder', args, errors=(BagError, ValueError), teardown_timeout_s=60.0)


if __name__ == '__main__':
    main()
