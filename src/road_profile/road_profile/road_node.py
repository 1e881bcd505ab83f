"""road_profile_node: publishes the road under the front wheel, block by block.

Publishes
  /road/profile   nav_msgs/Path, frame ``road``: one pose per sample, pose.position.x = distance
                  along the road (m), .z = elevation (m), each pose with its own stamp
                  t = (x - x_start) / v (ride time, s); the Path's own stamp is its first pose's
  /clock          rosgraph_msgs/Clock, the ride time of the last published sample (with
                  ``publish_clock``), for tools running on sim time
Services
  ~/restart       std_srvs/Trigger  drive the road again from its start (same road, t = 0)

Source ``iso``: an endless (or ``length_m`` long) ISO 8608 road of ``road_class`` (or
``gd_n0``/``w``) synthesised from ``seed`` (:class:`road_profile.synthesis.RoadStream`, spacing
v / fs). Source ``file``: a measured profile (default: the shipped one), processed per ISO
8608 (de-averaged, detrended) and read under the wheel by linear interpolation.

Mode ``fast`` publishes as fast as the graph consumes it: it waits for ``wait_for_subscribers``
subscribers and stays at most ``max_lead_s`` of ride time ahead of the slowest of the
``pace_topics`` that have a publisher (the vehicle's /vehicle/state and the evaluator's
/comfort/metrics: their header stamps say how far each has got), or runs free when none does. Mode ``realtime`` keeps ride
time = wall time x ``rate_factor``, catching up by whole blocks so the average rate is exact.
"""

from __future__ import annotations

import importlib
import time

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from ridecomfort_ros import contract
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import seconds, set_stamp
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

from .iso8608 import RoadSpectrum
from .measured import load_measured_road
from .synthesis import RoadStream
from .units import from_kmh
from .wheel_inputs import front_wheel_input
#: Fast mode checks for consumer progress this often, s (wall time).
FAST_TICK = 0.002
#: Fast mode: with no progress reported for this long (wall time, s), publish one more block.
STALL_NUDGE_S = 0.5
#: Wall time (s) between the road's subscribers appearing and its first block: discovery needs
#: that long to show the consumers' progress topics (pacing would run blind otherwise).
DISCOVERY_SETTLE_S = 1.0


class RoadSource:
    """The road as consecutive blocks of (distance m, elevation m) at spacing v / fs."""

    def __init__(self, source: str, speed: float, fs: float, length_m: float, road_class: str = 'C',
                 gd_n0: float = 0.0, w: float = 2.0, seed: int = 0, path: str = ''):
        if source not in ('iso', 'file'):
            raise ValueError(f'source must be "iso" or "file", got {source!r}')
        self.source, self.speed, self.fs, self.dx = source, speed, fs, speed / fs
        if source == 'iso':
            self.spectrum = RoadSpectrum(gd_n0, w) if gd_n0 > 0 else RoadSpectrum.from_class(road_class, w)
            self.seed = seed
            self.x0 = 0.0
            self.total = int(np.floor(length_m / self.dx + 1e-9)) + 1 if length_m > 0 else None
            self.description = (f'ISO 8608 {"G_d(n0) = %g m^3" % gd_n0 if gd_n0 > 0 else "class " + road_class}, '
                                f'w = {w:g}, seed {seed}, ' + (f'{length_m:g} m' if length_m > 0 else 'endless'))
        else:
            road = load_measured_road(path or None)
            self.distance, self.elevation = road.distance, road.elevation
            self.x0 = float(road.distance[0])
            available = float(road.distance[-1] - road.distance[0])
            usable = min(available, length_m) if length_m > 0 else available
            self.total = int(np.floor(usable / self.dx + 1e-9)) + 1
            self.description = f'measured road {road.source} ({usable:g} m of {available:g} m)'
        self.restart()

    def restart(self):
        self.index = 0
        if self.source == 'iso':
            self._stream = RoadStream(self.spectrum, self.dx, seed=self.seed)

    @property
    def finished(self) -> bool:
        return self.total is not None and self.index >= self.total

    def next_block(self, n: int):
        """(ride time s, distance m, elevation m) of the next up to n samples."""
        if self.total is not None:
            n = min(n, self.total - self.index)
        k = self.index + np.arange(n)
        if self.source == 'iso':
            z = self._stream.next(n)
        else:
            z = front_wheel_input(self.distance, self.elevation, self.speed, self.fs, n_samples=n,
                                  first_sample=self.index)
        self.index += n
        return k / self.fs, self.x0 + k * self.dx, z


class RoadProfileNode(Node):

    def __init__(self, **kwargs):
        super().__init__('road_profile', **kwargs)
        d = self.declare_parameter
        d('source', 'iso', ParameterDescriptor(description='"iso" (synthetic ISO 8608) or "file" (measured)',
                                               read_only=True))
        d('road_class', 'C', ParameterDescriptor(description='ISO 8608 class A-H (source iso)', read_only=True))
        d('gd_n0', 0.0, ParameterDescriptor(description='explicit G_d(n0) [m^3], > 0 overrides road_class',
                                            read_only=True))
        d('w', 2.0, ParameterDescriptor(description='waviness w (source iso)', read_only=True))
        d('seed', 0, ParameterDescriptor(description='random seed of the synthetic road', read_only=True))
        d('file', '', ParameterDescriptor(description='profile file (source file); empty = the shipped '
                                                      'measured road', read_only=True))
        d('speed_kmh', 30.0, ParameterDescriptor(description='driving speed [km/h]', read_only=True,
                                                 floating_point_range=[FloatingPointRange(from_value=0.1, to_value=400.0)]))
        d('sample_rate_hz', 200.0, ParameterDescriptor(description='road samples per second of ride [Hz]',
                                                       read_only=True,
                                                       floating_point_range=[FloatingPointRange(from_value=1.0, to_value=100000.0)]))
        d('block_size', 50, ParameterDescriptor(description='samples per /road/profile message',
                                                integer_range=[IntegerRange(from_value=2, to_value=100000)]))
        d('length_m', 0.0, ParameterDescriptor(description='road length [m]; 0 = endless (iso) or the whole '
                                                           'file', read_only=True))
        d('mode', 'fast', ParameterDescriptor(description='"fast" (as fast as the graph consumes it) or '
                                                         '"realtime" (ride time = wall time x rate_factor)'))
        d('rate_factor', 1.0, ParameterDescriptor(description='realtime mode: ride seconds per wall second',
                                                  floating_point_range=[FloatingPointRange(from_value=0.01, to_value=1000.0)]))
        d('pace_topics', ['/vehicle/state', '/comfort/metrics'], ParameterDescriptor(
            description='fast mode: topics (with a std_msgs/Header) whose stamps show how far the graph has got',
            read_only=True))
        d('max_lead_s', 2.0, ParameterDescriptor(description='fast mode: ride time published ahead of the '
                                                             'pace topic [s]'))
        d('wait_for_subscribers', 1, ParameterDescriptor(
            description='publish only once this many subscribers are matched on /road/profile (e.g. the '
                        'vehicle and a recorder), so nobody misses the start of the road',
            integer_range=[IntegerRange(from_value=0, to_value=100)]))
        d('publish_clock', True, ParameterDescriptor(description='publish /clock with the ride time'))
        d('frame_id', 'road', ParameterDescriptor(description='frame of the road poses'))
        self.add_on_set_parameters_callback(self._check_parameters)

        p = {name: self.get_parameter(name).value for name in ('source', 'road_class', 'gd_n0', 'w', 'seed',
                                                               'file', 'speed_kmh', 'sample_rate_hz', 'length_m')}
        self.road = RoadSource(p['source'], from_kmh(p['speed_kmh']), p['sample_rate_hz'], p['length_m'],
                               p['road_class'], p['gd_n0'], p['w'], p['seed'], p['file'])
        self.road_pub = self.create_publisher(Path, contract.ROAD_PROFILE, contract.ROAD_QOS)
        self.clock_pub = self.create_publisher(Clock, contract.CLOCK, 10)
        self._progress = {}                 # pace topic -> latest stamp seen there, s
        self._subscribe_pace_topics()
        self.create_timer(0.5, self._subscribe_pace_topics)
        self.create_service(Trigger, '~/restart', self._on_restart)
        self.blocks = 0
        self.samples = 0
        self._start_wall = None             # realtime mode: wall time of ride time 0
        self._last_publish = 0.0            # wall time of the last block
        self._ready_since = None            # wall time the subscribers were first all there
        self._announced_end = False
        self.create_timer(FAST_TICK, self._tick)
        self.get_logger().info(f'{self.road.description} at {p["speed_kmh"]:g} km/h, '
                               f'{p["sample_rate_hz"]:g} Hz, mode {self.get_parameter("mode").value}')

    def _check_parameters(self, params):
        for param in params:
            if param.name == 'mode' and param.value not in ('fast', 'realtime'):
                return SetParametersResult(successful=False, reason='mode must be "fast" or "realtime"')
            if param.name == 'max_lead_s' and not param.value > 0:
                return SetParametersResult(successful=False, reason='max_lead_s must be > 0')
        return SetParametersResult(successful=True)

    def _subscribe_pace_topics(self):
        """Subscribe to each pace topic once its type is known in the graph."""
        types = dict(self.get_topic_names_and_types())
        for topic in self.get_parameter('pace_topics').value:
            if topic in self._progress or not types.get(topic):
                continue
            package, _, name = types[topic][0].partition('/msg/')
            msg_type = getattr(importlib.import_module(f'{package}.msg'), name)
            self._progress[topic] = -np.inf
            self.create_subscription(msg_type, topic, lambda msg, topic=topic: self._on_pace(topic, msg),
                                     contract.PACE_QOS)

    def _on_pace(self, topic: str, msg):
        self._progress[topic] = max(self._progress[topic], seconds(msg.header.stamp))

    def _consumed(self) -> float | None:
        """Ride time the slowest paced consumer has reached (None: nobody to pace on). A pace
        topic counts once it has reported: an evaluator that listens to another stream, or has
        no data yet, must not hold the road back."""
        live = [topic for topic in self.get_parameter('pace_topics').value if self.count_publishers(topic) > 0]
        reported = [self._progress[topic] for topic in live if self._progress.get(topic, -np.inf) > -np.inf]
        if reported:
            return max(min(reported), 0.0)
        return 0.0 if live else None

    def _on_restart(self, request, response):
        self.road.restart()
        self._progress = {topic: -np.inf for topic in self._progress}
        self._start_wall, self._announced_end, self._ready_since = None, False, None
        response.success, response.message = True, f'driving {self.road.description} again from t = 0'
        return response

    def _blocks_due(self) -> int:
        """How many blocks to publish now."""
        if self.road_pub.get_subscription_count() < max(1, self.get_parameter('wait_for_subscribers').value):
            self._ready_since = None
            return 0
        if self._ready_since is None:
            self._ready_since = time.monotonic()
        if self.road.index == 0 and time.monotonic() - self._ready_since < DISCOVERY_SETTLE_S:
            return 0                               # let discovery find the consumers' topics first
        block_s = self.get_parameter('block_size').value / self.road.fs
        if self.get_parameter('mode').value == 'realtime':
            now = time.monotonic()
            if self._start_wall is None:
                self._start_wall = now
            ride_t = (now - self._start_wall) * self.get_parameter('rate_factor').value
            return max(0, int(ride_t // block_s) + 1 - self._block_index())
        pace = self.get_parameter('pace_topics').value
        if any(topic not in self._progress and self.count_publishers(topic) for topic in pace):
            self._subscribe_pace_topics()          # listen to every consumer before driving
            return 0
        consumed = self._consumed()
        if consumed is not None and self.road.index / self.road.fs > consumed + self.get_parameter('max_lead_s').value:
            # a progress message lost in discovery must not stall the ride for good: nudge
            if time.monotonic() - self._last_publish < STALL_NUDGE_S:
                return 0
            self.get_logger().debug(f'no progress from the graph for {STALL_NUDGE_S:g} s: one more block',
                                    throttle_duration_sec=5.0)
        return 1

    def _block_index(self) -> int:
        return -(-self.road.index // self.get_parameter('block_size').value)

    def _tick(self):
        if self.road.finished:
            if not self._announced_end:
                self._announced_end = True
                self.get_logger().info(f'end of the road: {self.samples} samples in {self.blocks} blocks')
            return
        for _ in range(self._blocks_due()):
            if self.road.finished:
                break
            self._publish(*self.road.next_block(self.get_parameter('block_size').value))

    def _publish(self, t, x, z):
        frame = self.get_parameter('frame_id').value
        msg = Path()
        msg.header.frame_id = frame
        set_stamp(msg.header.stamp, float(t[0]))
        poses = []
        for ti, xi, zi in zip(t.tolist(), x.tolist(), z.tolist()):
            pose = PoseStamped()
            pose.header.frame_id = frame
            set_stamp(pose.header.stamp, ti)
            pose.pose.position.x, pose.pose.position.z = xi, zi
            pose.pose.orientation.w = 1.0
            poses.append(pose)
        msg.poses = poses
        self.road_pub.publish(msg)
        if self.get_parameter('publish_clock').value:
            clock = Clock()
            set_stamp(clock.clock, float(t[-1]))
            self.clock_pub.publish(clock)
        self.blocks += 1
        self.samples += t.size
        self._last_publish = time.monotonic()


def main(args=None):
    run(RoadProfileNode, 'road_profile_node', args)   # a bad road file or parameter: one line, exit 1


if __name__ == '__main__':
    main()
