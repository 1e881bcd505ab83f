"""Consumers join and leave a running ride: the streams never rewind, repeat or stall for long,
the vehicle stays in one ride, and every bag is a gap-free copy of what was published while its
recorder was there.

Over real DDS. Road, vehicle, comfort monitor and a reference recorder (there from the start,
paced on like the others) are nodes of this process on one executor. The recorders that join
are processes started as a user starts them by hand (all named ``bag_recorder``; two of them at
once), stopped with SIGINT or killed with SIGKILL; a second comfort monitor and a plain
subscriber join and leave in-process. Every recorded topic of every bag must equal the
reference's messages from its first stamp to its last (no gap, duplicate or step back); the
reference's own sample streams must be the road's grid (k / 200 Hz, no sample missing).
"""

import os
import signal
import subprocess

from nav_msgs.msg import Path
import numpy as np
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from comfort_eval.comfort_eval_node import ComfortEvalNode
from halfcar_model.halfcar_model_node import HalfCarModelNode
from ride_bag.bag_recorder_node import BagRecorderNode
from ride_bag.bag_recording import cdr_stamp_ns
from ride_bag.cdr.encode import path_message
from ride_bag.reader import BagReader
from ridecomfort.graph.definition import handshake
from ridecomfort_ros.queued import take_queued
from ridecomfort_ros.testing import BIN, ros_graph
from road_profile.road_profile_node import RoadProfileNode

FS = 200.0
STEP_NS = 5_000_000                   # one sample at 200 Hz
BLOCK_NS = 50 * STEP_NS               # one road block
TIMEOUT = 180.0
LEAD_S = 1.0                          # the road's lead: a phase waits for a little more of the ride
SAMPLE_STREAMS = ('/vehicle/seat/imu', '/vehicle/axles', '/vehicle/body/front/imu', '/vehicle/body/rear/imu')
BLOCK_STREAMS = ('/road/profile', '/clock')
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)


def road(g, **extra):
    params = {'source': 'iso', 'road_class': 'C', 'seed': 2, 'sample_rate_hz': FS, 'length_m': 0.0, **extra}
    return RoadProfileNode(context=g.context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def vehicle(g, record):
    return HalfCarModelNode(context=g.context, parameter_overrides=[
        Parameter(k, value=v) for k, v in handshake(record)['vehicle'].items()])


def bag_stamps(path) -> dict[str, np.ndarray]:
    """Topic -> the header stamps (ns) of its messages in file order (a TFMessage's first
    transform's); a killed recording is read as far as it goes."""
    out = {}
    with BagReader(path) as bag:
        for topic, info in bag.topics.items():
            offset = 8 if info.type == 'tf2_msgs/msg/TFMessage' else 4
            raw = bag.read_raw(topic)
            out[topic] = np.array([cdr_stamp_ns(raw[i], offset) for i in range(len(raw))], dtype=np.int64)
    return out


def assert_copy_of_reference(bag: dict, reference: dict, what: str):
    """Every topic with two messages or more holds exactly the reference's messages from its
    first stamp to its last: strictly increasing, nothing missing, nothing repeated."""
    streams = 0
    for topic, stamps in bag.items():
        if stamps.size < 2:
            continue                                   # latched values
        assert np.all(np.diff(stamps) > 0), (what, topic)
        ref = reference[topic]
        window = ref[(ref >= stamps[0]) & (ref <= stamps[-1])]
        assert np.array_equal(stamps, window), (what, topic, stamps.size, window.size)
        streams += 1
    assert streams >= 8, (what, sorted(bag))


def contiguous(stamps, step_ns) -> bool:
    return stamps.size > 1 and bool(np.all(np.diff(stamps) == step_ns))


def assert_evaluated_without_gaps(comfort):
    ev = comfort.monitor.evaluation
    s = comfort.monitor.summary()['stamps']
    assert (s['duplicates'], s['out_of_order'], s['gaps'], s['rejected']) == (0, 0, 0, 0), s
    assert ev.samples == round((ev.last_t - ev.first_t) * FS) + 1


class Joiners:
    """The ride of this process's graph, and the recorder processes that join it."""

    def __init__(self, g, tmp_path):
        self.g, self.tmp_path = g, tmp_path
        self.procs = {}
        self.road = None

    def recorder(self, name, env=None):
        log = open(self.tmp_path / f'{name}.log', 'w')
        self.procs[name] = subprocess.Popen([str(BIN / 'bag_recorder_node'), '--ros-args', '-p',
                                             f'output:={self.tmp_path / name}'], stdout=log, stderr=subprocess.STDOUT,
                                            env=env)
        log.close()

    def events(self, event, prefix):
        return [label.split(' ')[0] for e, label in self.road.members.history
                if e == event and label.startswith(prefix)]

    def wait_for_events(self, event, prefix, n, what):
        assert self.g.spin_until(lambda: len(self.events(event, prefix)) >= n, TIMEOUT), \
            (what, self.road.members.history, self.logs())
        return self.events(event, prefix)

    def rides_on(self, seconds=1.5 * LEAD_S):
        """The road goes on: it publishes ``seconds`` more of ride (more than the lead)."""
        target = self.road._published_t + seconds
        assert self.g.spin_until(lambda: self.road._published_t >= target, TIMEOUT), \
            (self.road._published_t, target, self.road.members.history)

    def stop(self, name, sig):
        p = self.procs[name]
        p.send_signal(sig)
        assert self.g.spin_until(lambda: p.poll() is not None, 60), name
        return p.returncode

    def logs(self):
        return {name: (self.tmp_path / f'{name}.log').read_text() for name in self.procs}

    def close(self):
        for p in self.procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()


def test_recorders_a_comfort_monitor_and_a_subscriber_join_and_leave_a_running_ride(tmp_path):
    with ros_graph() as g:
        j = Joiners(g, tmp_path)
        try:
            j.road = g.add(road(g, max_lead_s=LEAD_S, **handshake(True)['road']))
            car = g.add(vehicle(g, record=True))
            comfort = g.add(ComfortEvalNode(context=g.context))
            g.add(BagRecorderNode(context=g.context, parameter_overrides=[
                Parameter('output', value=str(tmp_path / 'reference')), Parameter('discovery_period', value=0.1)]))
            assert g.spin_until(lambda: comfort.monitor.evaluation is not None
                                and comfort.monitor.evaluation.samples > 200, TIMEOUT)
            first_t = comfort.monitor.evaluation.first_t

            # recorders started by hand in the middle of the ride, all /bag_recorder on
            # /bag_recorder/progress, two of them at once: each holds the road once it reports
            for name in ('late', 'pair_a', 'pair_b'):
                # the one to be SIGKILLed without shared memory: with it, Fast DDS 2.14 can hang
                # a publisher of the dead process's topics for good (ridecomfort_ros.transport)
                j.recorder(name, {**os.environ, 'RIDECOMFORT_DDS': 'loopback-udp'} if name == 'pair_a' else None)
            recorders = j.wait_for_events('joined', '/bag_recorder#', 3, 'the recorders')
            assert len(set(recorders)) == 3
            j.rides_on()

            # a second comfort monitor (same name, its outputs elsewhere) and a plain subscriber
            second = g.add(ComfortEvalNode(context=g.context, cli_args=[
                '--ros-args', '-r', 'comfort/seat:=comfort2/seat', '-r', 'comfort/safety:=comfort2/safety',
                '-r', 'comfort/metrics:=comfort2/metrics', '-r', '/diagnostics:=/diagnostics2']))
            second_id = j.wait_for_events('joined', '/comfort_eval#', 1, 'the second comfort monitor')[0]
            seen = []
            sub = g.probe.create_subscription(Imu, '/vehicle/seat/imu', lambda data: seen.extend(
                [cdr_stamp_ns(data)] + [cdr_stamp_ns(m) for m, _ in take_queued(sub)]), RELIABLE, raw=True)
            assert g.spin_until(lambda: len(seen) > 300, TIMEOUT)
            g.probe.destroy_subscription(sub)
            j.rides_on()

            # one recorder killed: the road stops waiting for it after liveliness_timeout_s
            # (not after the DDS lease, some 20 s), and goes on
            j.stop('pair_a', signal.SIGKILL)
            killed = j.wait_for_events('lost', '/bag_recorder#', 1, 'the killed recorder')
            j.rides_on()
            # one stopped with Ctrl-C and the second monitor leaving: released at once
            assert j.stop('pair_b', signal.SIGINT) == 0
            g.executor.remove_node(second)
            g.nodes.remove(second)
            second.destroy_node()
            assert j.wait_for_events('left', '/comfort_eval#', 1, 'the second monitor leaving') == [second_id]
            stopped = j.wait_for_events('left', '/bag_recorder#', 1, 'the stopped recorder')
            j.rides_on()
            assert j.stop('late', signal.SIGINT) == 0
            stopped = j.wait_for_events('left', '/bag_recorder#', 2, 'the last recorder leaving')
            j.rides_on()
            assert sorted(killed + stopped) == sorted(recorders)            # each gone once, as it went

            assert (car.rides, car.dropped_blocks) == (1, 0)
            assert comfort.monitor.evaluation.first_t == first_t            # one evaluation throughout
            assert_evaluated_without_gaps(comfort)
            assert_evaluated_without_gaps(second)
            assert contiguous(np.array(seen), STEP_NS)
            assert not [e for e, _ in j.road.members.history if e == 'silent']
        finally:
            j.close()

    reference = bag_stamps(tmp_path / 'reference')
    for topic in SAMPLE_STREAMS:
        assert contiguous(reference[topic], STEP_NS), topic
    for topic in BLOCK_STREAMS:
        assert contiguous(reference[topic], BLOCK_NS), topic
    for name in ('late', 'pair_a', 'pair_b'):
        bag = bag_stamps(tmp_path / name)
        assert bag['/vehicle/seat/imu'].size > 100, name
        assert_copy_of_reference(bag, reference, name)


def test_a_second_road_waits_and_foreign_road_blocks_never_start_a_ride():
    """A second road node on road/profile (one left from an earlier run) publishes nothing while
    the first drives; blocks of a foreign publisher that go back to the start, back within the
    ride or jump ahead are dropped: one ride, strictly increasing and gap-free. The road's own
    restart does start a new ride."""
    with ros_graph() as g:
        first = g.add(road(g, wait_for_reporters=2))
        car = g.add(vehicle(g, record=False))
        comfort = g.add(ComfortEvalNode(context=g.context))
        assert g.spin_until(lambda: first._published_t > 3.0 and comfort.monitor.evaluation is not None, TIMEOUT)
        second = g.add(road(g))
        foreign = g.probe.create_publisher(Path, '/road/profile', RELIABLE)
        assert g.spin_until(lambda: foreign.get_subscription_count() >= 1 and first._published_t > 5.0, TIMEOUT)
        now = first._published_t
        k = np.arange(50)
        for start in (0.0, now - 1.0, now + 10.0):            # back to the start, back within, ahead
            t = start + k / FS
            foreign.publish(path_message(np.rint(t * 1e9).astype(np.int64),
                                         np.column_stack([t * 30 / 3.6, 0 * t, 0.01 + 0 * t]), 'road'))
        assert g.spin_until(lambda: car.dropped_blocks == 3, TIMEOUT), car.dropped_blocks
        target = first._published_t + 3.0
        assert g.spin_until(lambda: first._published_t > target, TIMEOUT)
        assert second.samples == 0 and second._first_block_wall is None   # it waits for the other
        assert car.rides == 1
        assert_evaluated_without_gaps(comfort)
        g.probe.destroy_publisher(foreign)
        g.executor.remove_node(second)
        g.nodes.remove(second)
        second.destroy_node()

        # the road starts again: that is a new ride, and the stamps run from its start
        assert g.call(g.probe.create_client(Trigger, '/road_profile/restart'), Trigger.Request()).success
        assert g.spin_until(lambda: car.rides == 2 and car._last_t > 2.0, TIMEOUT), (car.rides, car._last_t)
        assert car.dropped_blocks == 3
