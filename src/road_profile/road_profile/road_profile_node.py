"""road_profile_node: publishes the road under the front wheel, block by block.

Publishes
  road/profile    nav_msgs/Path, frame ``road``: one pose per sample, pose.position.x = distance
                  along the road (m), .z = elevation (m), each pose with its own stamp
                  t = (x - x_start) / v (ride time, s); the Path's own stamp is its first pose's
  /clock          rosgraph_msgs/Clock, the ride time of the last published sample (with
                  ``publish_clock``), for tools running on sim time
  ~/started       std_msgs/Header, latched: once per ride, just before its first block; stamp =
                  the ride time of the first sample, frame ``road`` (the graph runner times a
                  drive from its source timestamp, which a late subscriber still gets)
Services
  ~/restart       std_srvs/Trigger  drive the road again from its start (same road, t = 0)

Source ``iso``: an endless (or ``length_m`` long) ISO 8608 road of ``road_class`` (or
``gd_n0``/``w``) synthesised from ``seed`` (:class:`road_profile.synthesis.RoadStream`, spacing
v / fs). Source ``file``: a measured profile (default: the shipped one), processed per ISO
8608 (de-averaged, detrended) and read under the wheel by linear interpolation.

Start: nothing is published until ``road/profile`` has ``wait_for_subscribers`` matched
subscribers (the vehicle, a recorder), ``wait_for_reporters`` consumers have said on the pace
topics that they are ready (their input subscriptions are matched: the vehicle, the comfort
monitor, a recorder), every subscriber of ``road/profile`` that paces the road (its node has one
of the ``pace_topics``: ``/halfcar_model`` and ``halfcar_model/progress``) is among them, and no
other publisher is on ``road/profile`` (another road, such as one left running from an earlier
run: this one waits, with a warning, rather than interleave a second ride). Conditions, no fixed
waits: a subscriber whose side of a match comes a moment after the publisher's gets the first
messages re-sent by the reliable protocol (the road keeps 200 blocks, the vehicle 2000 samples;
the start publishes at most the lead before every consumer there has reported). The vehicle
node in turn holds the ride until its own consumers are there, so every consumer hears the
first sample whatever order the nodes start in.

Mode ``fast`` publishes as fast as the graph consumes it. Every consumer reports the ride time
it has processed on its ``~/progress`` (std_msgs/Header, latched, ``header.frame_id`` = the
reporter's identity, and before its first report whether it is waiting for its inputs or ready;
``pace_topics`` names the topics). The road stays at most ``max_lead_s`` of
ride time, and at most ``max_lead_samples`` samples, ahead of the slowest consumer that holds it
(:mod:`road_profile.pacing`):

* the consumers ready when the ride starts (its first block) hold it, each at the lead from the
  start until it reports in this ride (a vehicle still loading its kernel), for at most
  ``report_timeout_s`` of wall time (a consumer that listens to another stream and never
  reports then no longer holds the road; a warning names it);
* a consumer that appears later (a recorder or a second comfort monitor started by hand, one
  whose subscriptions matched after the start) holds it from its first report inside this
  ride; before that, the ride goes on unchanged;
* a consumer that leaves cleanly releases it at once; one whose reports and heartbeats stop
  (killed) after ``liveliness_timeout_s`` of wall time (a warning names it and its last
  progress). That is the longest the road stalls on a consumer that has gone (one there at the
  start that never reported: ``report_timeout_s``); DDS alone would keep a killed process's
  publisher matched for its lease (Fast DDS: some 20 s).

Why that is enough for zero loss: every message a member has not yet taken lies within the
lead, so a queue of each stream that holds more than the lead (plus one block) never
overflows: the vehicle's publishers keep 2000 samples, the comfort monitor's and the
recorder's subscriptions 5000 (Fast DDS's cap), the lead is at most 1000 samples. A late joiner
gets every message from the moment its subscriptions match: until its first report reaches the
road, its queue takes what the graph publishes meanwhile. Mode ``realtime`` keeps ride time =
wall time x ``rate_factor``, catching up by whole blocks so the average rate is exact.
"""

from __future__ import annotations

import collections
import functools
import time

from nav_msgs.msg import Path
import numpy as np
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from ride_bag.cdr.encode import path_message
from ride_common import names
from ride_common.parameter_spec import ParameterSpec
from ride_common.timestamps import to_nanoseconds
from ride_common.units import from_kmh
from ridecomfort_ros import profiles
from ridecomfort_ros.parameters import check_changes, check_startup, declare_parameters, string_list
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.runtime import run
from ridecomfort_ros.stamps import seconds, set_stamp

from .iso8608 import ROAD_CLASSES, RoadSpectrum
from .measured import load_measured_road
from .pacing import PaceMembers
from .synthesis import RoadStream, check_seed
from .wheel_inputs import front_wheel_input

#: The road looks at its start conditions, and runs free or in real time, this often, s (steady clock).
FAST_TICK = 0.002
#: Fast mode, paced: each progress report publishes what it makes room for; the timer only looks
#: this often, s (for the pacing's timeouts): a 2 ms poll cost more CPU than the road itself.
PACED_TICK = 0.05
#: Most blocks published in one tick (the executor serves the progress topics in between).
BLOCKS_PER_TICK = 8
#: What the ROS graph says of an endpoint whose node it does not know yet.
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'

PARAMETERS = (
    ParameterSpec('source', 'iso', '"iso" (synthetic ISO 8608) or "file" (measured)', choices=('iso', 'file'),
                  read_only=True),
    ParameterSpec('road_class', 'C', 'ISO 8608 class A-H (source iso)', choices=tuple(ROAD_CLASSES), read_only=True),
    ParameterSpec('gd_n0', 0.0, 'explicit G_d(n0), > 0 overrides road_class (0 = the class)', 'm^3', minimum=0.0,
                  maximum=1.0, read_only=True),
    ParameterSpec('w', 2.0, 'waviness w (source iso)', minimum=0.0, strict_minimum=True, maximum=10.0, read_only=True),
    ParameterSpec('seed', 0, 'random seed of the synthetic road', minimum=0, read_only=True),
    ParameterSpec('file', '', 'profile file (source file); empty = the shipped measured road', read_only=True),
    ParameterSpec('speed_kmh', 30.0, 'driving speed', 'km/h', minimum=0.1, maximum=400.0, read_only=True),
    ParameterSpec('sample_rate_hz', 200.0, 'road samples per second of ride', 'Hz', minimum=1.0, maximum=100000.0,
                  read_only=True),
    ParameterSpec('block_size', 50, 'samples per road/profile message', minimum=2, maximum=100000),
    ParameterSpec('length_m', 0.0, 'road length; 0 = endless (iso) or the whole file', 'm', minimum=0.0,
                  maximum=1e7, read_only=True),
    ParameterSpec('mode', 'fast', '"fast" (as fast as the graph consumes it) or "realtime" (ride time = wall '
                  'time x rate_factor)', choices=('fast', 'realtime')),
    ParameterSpec('rate_factor', 1.0, 'realtime mode: ride seconds per wall second', minimum=0.01, maximum=1000.0),
    ParameterSpec('pace_topics', list(names.PACE_TOPICS), 'fast mode: the consumers\' progress topics '
                  '(std_msgs/Header) the road stays ahead of', read_only=True),
    ParameterSpec('max_lead_s', 2.0, 'fast mode: ride time published ahead of the slowest consumer', 's',
                  minimum=0.0, strict_minimum=True, maximum=3600.0),
    ParameterSpec('max_lead_samples', 1000, 'fast mode: samples published ahead of the slowest consumer (bounds '
                  'every queue of the graph)', minimum=1, maximum=1_000_000),
    ParameterSpec('report_timeout_s', 30.0, 'fast mode: a consumer there at the start of the ride that has '
                  'not reported this long (wall time) after the first block no longer holds the road', 's',
                  minimum=0.0, maximum=3600.0),
    ParameterSpec('liveliness_timeout_s', 3.0, 'fast mode: a consumer that has reported and then sends nothing '
                  '(no report, no heartbeat) this long (wall time) no longer holds the road: the longest stall on '
                  'one that was killed', 's', minimum=0.1, maximum=3600.0),
    ParameterSpec('wait_for_subscribers', 1, 'publish only once this many subscribers are matched on road/profile '
                  '(e.g. the vehicle and a recorder), so nobody misses the start of the road', minimum=0,
                  maximum=100),
    ParameterSpec('wait_for_reporters', 0, 'publish only once this many consumers have said on the pace_topics '
                  'that they are ready (e.g. the vehicle, the comfort monitor and a recorder), so each paces the '
                  'ride from its start', minimum=0, maximum=100),
    ParameterSpec('wait_for_clock_subscribers', 0, 'start only once this many subscribers are matched on /clock '
                  '(e.g. the graph runner and a recorder), so that they hear the first stamps', minimum=0,
                  maximum=100),
    ParameterSpec('publish_clock', True, 'publish /clock with the ride time'),
    ParameterSpec('frame_id', names.ROAD_FRAME, 'frame of the road poses'),
)


class RoadSource:
    """The road as consecutive blocks of (distance m, elevation m) at spacing v / fs."""

    def __init__(self, source: str, speed: float, fs: float, length_m: float, road_class: str = 'C',
                 gd_n0: float = 0.0, w: float = 2.0, seed: int = 0, path: str = ''):
        if source not in ('iso', 'file'):
            raise ValueError(f'source must be "iso" or "file", got {source!r}')
        self.source, self.speed, self.fs, self.dx = source, speed, fs, speed / fs
        if source == 'iso':
            self.spectrum = RoadSpectrum(gd_n0, w) if gd_n0 > 0 else RoadSpectrum.from_class(road_class, w)
            self.seed = check_seed(seed)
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
        """Go back to the road's start (an ISO road: the same seed again)."""
        self.index = 0
        if self.source == 'iso':
            self._stream = RoadStream(self.spectrum, self.dx, seed=self.seed)

    @property
    def finished(self) -> bool:
        """Whether a finite road has been published to its end."""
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
    """The road_profile node: publishes the road under the front wheel, paced by its consumers."""

    def __init__(self, **kwargs):
        super().__init__('road_profile', **kwargs)
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        self.add_on_set_parameters_callback(lambda params: check_changes(PARAMETERS, params))

        p = {name: self.get_parameter(name).value for name in ('source', 'road_class', 'gd_n0', 'w', 'seed',
                                                               'file', 'speed_kmh', 'sample_rate_hz', 'length_m')}
        self.road = RoadSource(p['source'], from_kmh(p['speed_kmh']), p['sample_rate_hz'], p['length_m'],
                               p['road_class'], p['gd_n0'], p['w'], p['seed'], p['file'])
        self.road_pub = self.create_publisher(Path, names.ROAD_PROFILE, profiles.ROAD_QOS)
        # one per block, as deep as road/profile: a message missed in transit is re-sent from it
        self.clock_pub = self.create_publisher(Clock, names.CLOCK, profiles.ROAD_QOS)
        self.started_pub = self.create_publisher(Header, names.ROAD_STARTED, profiles.LATCHED_QOS)
        self.members = PaceMembers(self.get_parameter('report_timeout_s').value,
                                   self.get_parameter('liveliness_timeout_s').value,
                                   info=self.get_logger().info, warn=self.get_logger().warning)
        self._pace_subs = {}
        self._pace_by_node = {}             # fully qualified node name -> its pace topic
        for topic in string_list(self, 'pace_topics'):
            self._pace_subs[topic] = self.create_subscription(
                Header, topic, functools.partial(self._on_report, topic), profiles.PROGRESS_WATCH_QOS)
            resolved = self.resolve_topic_name(topic)
            if resolved.endswith('/progress'):
                self._pace_by_node[resolved[:-len('/progress')]] = topic
        self._node_of = {topic: node for node, topic in self._pace_by_node.items()}
        self.create_service(Trigger, '~/restart', self._on_restart)
        self.blocks = 0
        self.samples = 0
        self._published_t = -np.inf         # ride time of the last published sample
        self._first_block_wall = None       # monotonic time of this ride's first block
        self._start_wall = None             # realtime mode: wall time of ride time 0
        self._waiting_since = None          # monotonic time the subscribers were first all there
        self._warned_start = False
        self._announced_end = False
        # steady clock: the road is the source of ride time, it never waits for /clock
        self._timer = self.create_timer(FAST_TICK, self._tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._tick_s = FAST_TICK
        self._paced = False                 # the last tick was paced by a consumer (fast mode)
        self.get_logger().info(f'{self.road.description} at {p["speed_kmh"]:g} km/h, '
                               f'{p["sample_rate_hz"]:g} Hz, mode {self.get_parameter("mode").value}')

    def _on_progress(self, topic: str, msg: Header):
        self.members.report(topic, msg.frame_id, seconds(msg.stamp), self._published_t, time.monotonic())

    def _on_report(self, topic: str, msg: Header):
        """Count a progress report as it arrives; while paced, publish the blocks it makes room for."""
        self._on_progress(topic, msg)
        if self._paced:
            self._tick()

    def _take_reports(self):
        """Take every progress report already received.

        Take every report already here, so that the road's own delays (a busy executor, a
        loaded machine) never make a live consumer look silent.
        """
        for topic, sub in self._pace_subs.items():
            for msg, _ in take_queued(sub):
                self._on_progress(topic, msg)

    def _progress_publishers(self) -> dict[str, int]:
        """Progress topic -> its publishers matched here."""
        return {topic: sub.get_publisher_count() for topic, sub in self._pace_subs.items()}

    def _consumed(self) -> float | None:
        """Return the ride time the slowest consumer holding the road has reached.

        Ride time the slowest consumer holding the road has reached (None: nobody holds it;
        -inf: one has not reported in this ride yet).
        """
        self.members.report_timeout_s = self.get_parameter('report_timeout_s').value
        self.members.liveliness_timeout_s = self.get_parameter('liveliness_timeout_s').value
        self._take_reports()
        return self.members.reached(time.monotonic(), self._progress_publishers())

    def _on_restart(self, request, response):
        self.road.restart()
        self._set_tick(FAST_TICK)
        self.members.restart()
        self._published_t = -np.inf
        self._first_block_wall = None
        self._start_wall, self._announced_end, self._waiting_since = None, False, None
        response.success, response.message = True, f'driving {self.road.description} again from t = 0'
        return response

    def _blind_spots(self, ready) -> list[str]:
        """Name the pacing subscribers of the road that are not ready yet.

        Subscribers of road/profile that pace the road (their node has a pace topic) but have
        not said they are ready here yet (or whose node the graph does not name yet).
        """
        wanted: collections.Counter[str] = collections.Counter()
        unknown = 0
        for info in self.get_subscriptions_info_by_topic(self.road_pub.topic_name):
            if info.node_name == UNKNOWN_NODE:
                unknown += 1
                continue
            node = info.node_namespace.rstrip('/') + '/' + info.node_name
            if node in self._pace_by_node:
                wanted[node] += 1
        heard = collections.Counter(m.node or self._node_of.get(m.topic) for m in ready)
        missing = [f'{node} ({self._pace_by_node[node]})' for node, n in wanted.items() if heard[node] < n]
        return missing + ([f'{unknown} subscriber(s) of a node not known yet'] if unknown else [])

    def _may_start(self) -> bool:
        """Return the start conditions of a ride (module docstring), checked before its first block."""
        now = time.monotonic()
        self._waiting_since = self._waiting_since or now
        self._take_reports()
        ready = self.members.ready(now)
        if len(ready) < self.get_parameter('wait_for_reporters').value:
            return False
        roads = self.count_publishers(self.road_pub.topic_name)
        if roads > 1:
            self.get_logger().warning(f'{roads - 1} other publisher(s) on {self.road_pub.topic_name}: another road '
                                      'is running; waiting for it to stop', throttle_duration_sec=10.0)
            return False
        missing = self._blind_spots(ready)
        if missing:
            if now - self._waiting_since < self.get_parameter('report_timeout_s').value:
                return False
            if not self._warned_start:
                self._warned_start = True
                self.get_logger().warning(f'starting without {", ".join(missing)}: not ready within '
                                          'report_timeout_s')
        return True

    def _blocks_due(self) -> int:
        """How many blocks to publish now."""
        if self.road_pub.get_subscription_count() < max(1, self.get_parameter('wait_for_subscribers').value):
            self._waiting_since = None
            return 0
        if self.road.index == 0 and (self.clock_pub.get_subscription_count()
                                     < self.get_parameter('wait_for_clock_subscribers').value
                                     or not self._may_start()):
            return 0
        block = self.get_parameter('block_size').value
        if self.get_parameter('mode').value == 'realtime':
            now = time.monotonic()
            if self._start_wall is None:
                self._start_wall = now
            ride_t = (now - self._start_wall) * self.get_parameter('rate_factor').value
            return max(0, int(ride_t * self.road.fs // block) + 1 - self._block_index())
        if self._first_block_wall is None:
            self._start_ride()
        consumed = self._consumed()
        self._paced = consumed is not None
        if consumed is None:
            return BLOCKS_PER_TICK                 # nobody to pace on: run free
        lead = min(self.get_parameter('max_lead_s').value,
                   self.get_parameter('max_lead_samples').value / self.road.fs)
        position = self.road.index / self.road.fs          # ride time of the next sample
        reached = max(consumed, 0.0) if consumed > -np.inf else 0.0
        room = (reached + lead - position) * self.road.fs  # samples that may still go out
        if room <= 0:
            return 0
        return min(BLOCKS_PER_TICK, max(1, int(room // block)))   # the lead, plus at most one block

    def _start_ride(self):
        self._take_reports()
        self._first_block_wall = time.monotonic()
        self.members.start_ride(self._first_block_wall, self._progress_publishers())
        holders = [r.label for r in self.members.reporters.values() if r.holds] + \
            [f'{n} silent publisher(s) of {topic}' for topic, n in self.members.pending.items() if n]
        self.get_logger().info(f'driving: {self.road_pub.get_subscription_count()} subscriber(s), pacing on '
                               + (', '.join(holders) or 'nobody'))

    def _block_index(self) -> int:
        return -(-self.road.index // self.get_parameter('block_size').value)

    def _tick(self):
        self._paced = False
        if self.road.finished:
            if not self._announced_end:
                self._announced_end = True
                self.get_logger().info(f'end of the road: {self.samples} samples in {self.blocks} blocks')
            self._set_tick(PACED_TICK)
            return
        due = self._blocks_due()
        for _ in range(due):
            if self.road.finished:
                break
            self._publish(*self.road.next_block(self.get_parameter('block_size').value))
        # paced: the next report comes when a consumer has taken these (a full tick: more room, look soon)
        self._set_tick(PACED_TICK if self._paced and due < BLOCKS_PER_TICK else FAST_TICK)

    def _set_tick(self, period_s: float) -> None:
        if period_s != self._tick_s:
            self._timer.timer_period_ns = to_nanoseconds(period_s)
            self._tick_s = period_s

    def _publish(self, t, x, z):
        # the Path's CDR bytes written by numpy for the whole block (a Path of message objects
        # costs some 300 Python objects per 50 poses, on both sides of the topic)
        stamps = to_nanoseconds(np.asarray(t))
        if self._published_t == -np.inf:            # the ride's first block (again after ~/restart)
            started = Header(frame_id=self.get_parameter('frame_id').value)
            set_stamp(started.stamp, float(t[0]))
            self.started_pub.publish(started)
        position = np.column_stack([x, np.zeros_like(x), z])
        self.road_pub.publish(path_message(stamps, position, self.get_parameter('frame_id').value))
        if self.get_parameter('publish_clock').value:
            clock = Clock()
            set_stamp(clock.clock, float(t[-1]))
            self.clock_pub.publish(clock)
        self.blocks += 1
        self.samples += t.size
        self._published_t = float(t[-1])


def main(args=None):
    """Run the road_profile node (the ``road_profile_node`` executable)."""
    run(RoadProfileNode, 'road_profile_node', args, blas_threads=1)   # a bad road file or parameter: one line, exit 2


if __name__ == '__main__':
    main()
