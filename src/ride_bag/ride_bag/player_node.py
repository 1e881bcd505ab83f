"""bag_player_node: republish a bag with its original timing (a small ``ros2 bag play``).

Parameters:

* ``bag`` - bag directory, metadata.yaml or .mcap file (required);
* ``rate`` - playback speed factor (1.0 = recorded timing);
* ``loop`` - start again at the end;
* ``topics`` - topics to play (empty = all topics whose type is installed);
* ``start_paused`` - wait for the ``~/resume`` service (std_srvs/srv/Trigger; ``~/pause``
  pauses again);
* ``clock`` - publish ``/clock`` (rosgraph_msgs/msg/Clock) with the bag time at this rate in
  Hz (0 = off; the bag's own /clock is then not replayed);
* ``delay`` - seconds to wait before playing; ``queue_depth`` - publisher history depth.

Each topic is published with the recorded QoS (rosbag2's rule: the reliability and
durability the recorded publishers agreed on, else reliable/volatile), as the raw CDR bytes
of the bag (``Publisher.publish`` accepts ``bytes`` in Jazzy rclpy and sends them as a
serialized message). Messages go out at ``first + (log_time - bag_start) / rate`` on the
monotonic clock. A worker thread publishes; the executor only serves the services. When
playback ends (not looping) the node logs a summary and exits with status 0.
"""

from __future__ import annotations

import threading
import time

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange,
                                ParameterDescriptor)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from ridecomfort_ros.parameters import string_list
from ridecomfort_ros.runtime import run
from std_srvs.srv import Trigger

from . import qos as qos_mod
from .errors import BagError
from .reader import BagReader, message_class


class BagPlayer(Node):
    """Publishes the messages of a bag at their recorded times (scaled by ``rate``)."""

    def __init__(self, **kwargs):
        super().__init__('bag_player', **kwargs)
        self.declare_parameter('bag', '', ParameterDescriptor(
            description='bag directory, metadata.yaml or .mcap file to play', read_only=True))
        self.declare_parameter('rate', 1.0, ParameterDescriptor(
            description='playback speed factor',
            floating_point_range=[FloatingPointRange(from_value=0.001, to_value=1000.0)],
            read_only=True))
        self.declare_parameter('loop', False, ParameterDescriptor(
            description='play the bag again when it ends', read_only=True))
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            description='topics to play; empty = all', read_only=True))
        self.declare_parameter('start_paused', False, ParameterDescriptor(
            description='wait for ~/resume before playing', read_only=True))
        self.declare_parameter('clock', 0.0, ParameterDescriptor(
            description='publish /clock with the bag time at this rate, Hz (0 = off)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10000.0)],
            read_only=True))
        self.declare_parameter('delay', 0.0, ParameterDescriptor(
            description='seconds to wait before playing',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=3600.0)],
            read_only=True))
        self.declare_parameter('queue_depth', 1000, ParameterDescriptor(
            description='history depth of the publishers',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)],
            read_only=True))

        path = self.get_parameter('bag').value
        if not path:
            raise BagError('parameter "bag" is required (a bag directory or .mcap file)')
        self._rate = self.get_parameter('rate').value
        self._loop = self.get_parameter('loop').value
        self._delay = self.get_parameter('delay').value
        clock_hz = self.get_parameter('clock').value
        depth = self.get_parameter('queue_depth').value
        self.reader = BagReader(path)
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
            cls = message_class(info.type)
            if cls is None:
                self.get_logger().warning(f'not playing {topic}: type {info.type} is not installed')
                continue
            profile = qos_mod.adapt_offer_to_recorded_offers(info.offered_qos_profiles, depth)
            self._publishers_by_topic[topic] = self.create_publisher(cls, topic, profile)
        if not self._publishers_by_topic:
            raise BagError(f'{path}: nothing to play (no selected topic of an installed type)')
        self._clock_pub = None
        self._clock_period_ns = 0
        if clock_hz > 0:
            self._clock_pub = self.create_publisher(Clock, '/clock', QoSProfile(depth=1))
            self._clock_period_ns = int(1e9 / clock_hz)
        self.create_service(Trigger, '~/pause', self._on_pause)
        self.create_service(Trigger, '~/resume', self._on_resume)

        self.played = 0
        self.finished = threading.Event()
        self.error: Exception | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._paused = self.get_parameter('start_paused').value
        self._wall0 = 0          # monotonic ns when the bag time was _bag0
        self._bag0 = 0
        self._next_clock = 0     # monotonic ns of the next /clock message
        self._finished_gc = self.create_guard_condition(lambda: None)
        self._worker = threading.Thread(target=self._run, name='bag_player', daemon=True)
        topics = ', '.join(self._publishers_by_topic)
        self.get_logger().info(f'Playing {self.reader.path} at rate {self._rate}: {topics}'
                               + (' (paused; call ~/resume)' if self._paused else ''))
        self._worker.start()

    # -- pause / resume ---------------------------------------------------------------------
    def _bag_now(self, wall_ns: int) -> int:
        return self._bag0 + int((wall_ns - self._wall0) * self._rate)

    def _on_pause(self, request, response):
        with self._lock:
            if not self._paused:
                self._bag0 = self._bag_now(time.monotonic_ns())
                self._paused = True
        response.success, response.message = True, 'paused'
        return response

    def _on_resume(self, request, response):
        with self._lock:
            if self._paused:
                self._wall0 = time.monotonic_ns()
                self._paused = False
        response.success, response.message = True, 'playing'
        return response

    # -- playback (worker thread) -----------------------------------------------------------
    def _wait_until(self, bag_time: int) -> bool:
        """Sleep until the playback clock reaches ``bag_time``; False if stopped."""
        while not self._stop.is_set():
            with self._lock:
                paused = self._paused
                now = time.monotonic_ns()
                bag_now = self._bag0 if paused else self._bag_now(now)
            if self._clock_pub is not None and now >= self._next_clock:
                self._publish_clock(bag_now)
                self._next_clock = now + self._clock_period_ns
            if not paused and bag_now >= bag_time:
                return True
            if paused:
                wait = 0.05
            else:
                wait = (bag_time - bag_now) / self._rate / 1e9
            if self._clock_pub is not None:
                wait = min(wait, max(self._next_clock - now, 0) / 1e9)
            self._stop.wait(min(wait, 0.05))
        return False

    def _publish_clock(self, bag_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(max(bag_ns, 0), 1_000_000_000)
        self._clock_pub.publish(msg)

    def _play_once(self) -> int:
        n = 0
        first = True
        for m in self.reader.messages(list(self._publishers_by_topic), decode=False):
            if first:
                with self._lock:
                    self._bag0 = m.log_time_ns
                    self._wall0 = time.monotonic_ns()
                first = False
            elif not self._wait_until(m.log_time_ns):
                break
            if self._stop.is_set():
                break
            self._publishers_by_topic[m.topic].publish(m.data)
            n += 1
        return n

    def _run(self) -> None:
        try:
            if self._delay and self._stop.wait(self._delay):
                return
            while self._paused and not self._stop.is_set():   # start_paused
                self._stop.wait(0.02)
            t0 = time.monotonic()
            passes = 0
            while not self._stop.is_set():
                n = self._play_once()
                self.played += n
                passes += 1
                if not self._loop or n == 0:
                    break
            wall = time.monotonic() - t0
            span = self.reader.duration_ns / 1e9
            self.summary = (f'Played {self.played} messages on {len(self._publishers_by_topic)} '
                            f'topics in {wall:.2f} s ({passes} pass{"es" if passes != 1 else ""}, '
                            f'bag span {span:.2f} s, rate {self._rate})')
            self.get_logger().info(self.summary)
        except Exception as e:   # raised by done() in main(); the thread must not die silently
            self.error = e
        finally:
            self.finished.set()
            self._finished_gc.trigger()          # wake the executor to see it now

    def done(self) -> bool:
        """True once playback has ended (not looping); raises what stopped the worker."""
        if self.error is not None:
            raise self.error
        return self.finished.is_set()

    def stop(self) -> None:
        self._stop.set()
        if self._worker.is_alive():
            self._worker.join(timeout=5.0)
        self.reader.close()

    def destroy_node(self):
        self.stop()
        return super().destroy_node()


def main(args=None):
    run(BagPlayer, 'bag_player', args, errors=(BagError, ValueError), done=BagPlayer.done)


if __name__ == '__main__':
    main()
