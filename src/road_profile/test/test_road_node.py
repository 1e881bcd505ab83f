"""road_profile_node in-process over real DDS: spacing, stamps and statistics of its blocks."""

from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from ridecomfort_ros.testing import ros_graph
from road_profile.fit import fit_profile
from road_profile.iso8608 import ROAD_CLASSES
from road_profile.measured import load_measured_road
from road_profile.road_profile_node import RoadProfileNode


def node_with(g, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return g.add(RoadProfileNode(context=g.context, parameter_overrides=overrides))


def collect(g):
    msgs = []
    g.probe.create_subscription(Path, '/road/profile', msgs.append,
                                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
    return msgs


def samples(msgs):
    t = np.array([p.header.stamp.sec + 1e-9 * p.header.stamp.nanosec for m in msgs for p in m.poses])
    x = np.array([p.pose.position.x for m in msgs for p in m.poses])
    z = np.array([p.pose.position.z for m in msgs for p in m.poses])
    return t, x, z


def test_iso_road_blocks_have_the_right_spacing_stamps_and_spectrum():
    speed, fs = 30 / 3.6, 100.0
    with ros_graph() as g:
        msgs = collect(g)
        node = node_with(g, source='iso', road_class='C', seed=3, sample_rate_hz=fs, block_size=500,
                         length_m=3000.0, pace_topics=['/nobody/publishes/this'])
        assert g.spin_until(lambda: node.road.finished and sum(len(m.poses) for m in msgs) == node.samples, 30)
        t, x, z = samples(msgs)
        assert {m.header.frame_id for m in msgs} == {'road'}
        assert all(len(m.poses) == 500 for m in msgs[:-1])
        np.testing.assert_allclose(np.diff(x), speed / fs, rtol=1e-9)          # spacing v / fs
        np.testing.assert_allclose(t, x / speed, atol=1e-9)                     # t = s / v
        assert x[-1] == pytest.approx(3000.0, abs=1e-9)          # 3000 m is a whole number of samples
        # statistics: the ISO 8608 fit of the published road recovers class C and w = 2
        fit = fit_profile(z, speed / fs).fit
        assert fit.iso_class_w2 == 'C'
        assert abs(fit.w - 2.0) < 0.15
        assert ROAD_CLASSES['C'].lower <= fit.gd_n0_w2 < ROAD_CLASSES['C'].upper


def test_file_road_is_the_processed_profile_under_the_wheel():
    speed, fs = 20 / 3.6, 50.0
    road = load_measured_road()
    with ros_graph() as g:
        msgs = collect(g)
        clock = []
        g.probe.create_subscription(Clock, '/clock', clock.append, 10)
        node = node_with(g, source='file', speed_kmh=20.0, sample_rate_hz=fs, block_size=400,
                         pace_topics=['/nobody/publishes/this'])
        assert g.spin_until(lambda: node.road.finished and sum(len(m.poses) for m in msgs) == node.samples, 30)
        t, x, z = samples(msgs)
        assert x[0] == pytest.approx(road.distance[0])
        np.testing.assert_allclose(z, np.interp(x, road.distance, road.elevation), atol=1e-12)
        np.testing.assert_allclose(t, (x - x[0]) / speed, atol=1e-9)
        assert road.distance[-1] - speed / fs < x[-1] <= road.distance[-1] + 1e-9
        assert g.spin_until(lambda: clock and clock[-1].clock.sec + 1e-9 * clock[-1].clock.nanosec
                            == pytest.approx(t[-1], abs=1e-9), 5)

        # ~/restart drives the same road again from t = 0
        client = g.probe.create_client(Trigger, '/road_profile/restart')
        assert g.call(client, Trigger.Request()).success
        n = len(msgs)
        assert g.spin_until(lambda: node.road.finished and len(msgs) >= 2 * n, 30)
        t2, _, z2 = samples(msgs[n:])
        np.testing.assert_array_equal(z2, z)
        assert t2[0] == 0.0


def test_realtime_mode_never_runs_ahead_of_the_wall_clock():
    """Realtime mode at rate 2: no block is published before its ride time (/ rate) has passed on
    the publisher's clock (message source stamps, so this process's own delays do not count),
    with half a second of slack for the first block; it does publish meanwhile. Without the
    pacing the whole road would go out at once: 60 s of ride within a fraction of a second."""
    fs, rate, block = 200.0, 2.0, 20
    with ros_graph() as g:
        got = []
        g.probe.create_subscription(Path, '/road/profile', lambda m, info: got.append((m, info['source_timestamp'])),
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        node_with(g, source='iso', sample_rate_hz=fs, block_size=block, mode='realtime', rate_factor=rate,
                  length_m=500.0)
        assert g.spin_until(lambda: len(got) >= 20, 60)
        sent0 = got[0][1] * 1e-9
        for msg, sent in got:
            first = msg.poses[0].header.stamp
            ride_t = first.sec + 1e-9 * first.nanosec
            assert ride_t / rate <= sent * 1e-9 - sent0 + 0.5, (ride_t, sent * 1e-9 - sent0)
        assert sum(len(m.poses) for m, _ in got) < 500 / (30 / 3.6) * fs       # not the whole road yet


def test_missing_road_file_fails_at_start_up(tmp_path):
    with ros_graph() as g:
        with pytest.raises(OSError, match='nope.txt'):
            node_with(g, source='file', file=str(tmp_path / 'nope.txt'))


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def progress_message(t):
    msg = Header()
    msg.stamp.sec, msg.stamp.nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return msg


def published(msgs):
    return sum(len(m.poses) for m in msgs)


@pytest.mark.parametrize('lead', [{'max_lead_s': 1.0}, {'max_lead_s': 10.0, 'max_lead_samples': 200}])
def test_fast_mode_stays_within_the_lead_of_its_consumer_and_ignores_a_stale_report(lead):
    """A consumer's latched ~/progress from an earlier ride (100 s, more than this road has
    published) is not a licence to run: the road waits at the lead (1 s of ride at 200 Hz = 200
    samples, plus at most one block) until the consumer reports progress in this ride, then
    keeps that lead ahead of it."""
    fs, block = 200.0, 50
    with ros_graph() as g:
        consumer = g.probe.create_publisher(Header, '/halfcar_model/progress', LATCHED)
        consumer.publish(progress_message(100.0))                    # the drive before
        msgs = collect(g)
        node = node_with(g, source='iso', sample_rate_hz=fs, block_size=block, length_m=500.0,
                         pace_topics=['halfcar_model/progress'], **lead)
        assert g.spin_until(lambda: published(msgs) >= 200, 60)
        assert g.spin_until(lambda: node._pace_subs['halfcar_model/progress'].get_publisher_count(), 30)
        g.spin_for(2.0)                                              # it must not go on
        assert 200 <= published(msgs) <= 200 + block
        for reached in (0.5, 1.2):                                   # never past what was published
            consumer.publish(progress_message(reached))
            limit = int(reached * fs) + 200
            assert g.spin_until(lambda: published(msgs) >= limit, 60)
            g.spin_for(1.0)
            assert limit <= published(msgs) <= limit + block


def test_nothing_is_published_before_the_subscribers_are_there():
    with ros_graph() as g:
        node = node_with(g, source='iso', length_m=100.0, wait_for_subscribers=2)
        msgs = collect(g)                                             # one subscriber of two
        g.spin_for(2.0)
        assert node.samples == 0 and not msgs
        second = []
        g.probe.create_subscription(Path, '/road/profile', second.append,
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        assert g.spin_until(lambda: node.road.finished and published(msgs) == published(second) == node.samples, 60)
        t, x, _ = samples(msgs)
        assert t[0] == 0.0 and x[0] == 0.0                            # both heard the first sample


def test_the_rides_start_is_latched_for_a_subscriber_that_comes_after_it():
    """~/started: once per ride, before its first block, with the first sample's ride time; a
    subscriber matched after the whole ride still gets it (a volatile /clock reader cannot)."""
    with ros_graph() as g:
        early = []                    # /clock heard from the start: the reference source times
        g.probe.create_subscription(Clock, '/clock', lambda m, info: early.append(info['source_timestamp']),
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        msgs = collect(g)
        node = node_with(g, source='iso', length_m=100.0, block_size=50, wait_for_clock_subscribers=1,
                         pace_topics=['/nobody/publishes/this'])
        assert g.spin_until(lambda: node.road.finished and len(early) == node.blocks == len(msgs), 30)
        late_clock, started = [], []
        g.probe.create_subscription(Clock, '/clock', late_clock.append,
                                    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        g.probe.create_subscription(Header, '/road_profile/started', lambda m, info: started.append((m, info)),
                                    LATCHED)
        assert g.spin_until(lambda: started, 30)
        (msg, info), = started
        t, _, _ = samples(msgs)
        assert (msg.stamp.sec, msg.stamp.nanosec) == (0, 0) and t[0] == 0.0 and msg.frame_id == 'road'
        assert 0 < info['source_timestamp'] <= early[0]              # sent just before the first block
        assert not late_clock                                       # what the latched start is for

        # ~/restart: a new ride, a new start, after every /clock of the first ride
        n = len(early)
        assert g.call(g.probe.create_client(Trigger, '/road_profile/restart'), Trigger.Request()).success
        assert g.spin_until(lambda: len(started) == 2 and len(early) == 2 * n, 30)
        assert early[n - 1] <= started[1][1]['source_timestamp'] <= early[n]
        assert (started[1][0].stamp.sec, started[1][0].stamp.nanosec) == (0, 0)


def _two_consumers(g, report_timeout_s):
    """A road paced on two consumers' progress topics, both there: (fast, silent, msgs, node)."""
    fast = g.probe.create_publisher(Header, '/bag_recorder/progress', LATCHED)
    silent = g.probe.create_publisher(Header, '/halfcar_model/progress', LATCHED)
    msgs = collect(g)
    node = node_with(g, source='iso', sample_rate_hz=200.0, block_size=50, length_m=500.0, max_lead_s=1.0,
                     pace_topics=['halfcar_model/progress', 'bag_recorder/progress'],
                     report_timeout_s=report_timeout_s)
    assert g.spin_until(lambda: all(s.get_publisher_count() for s in node._pace_subs.values()), 30)
    assert g.spin_until(lambda: published(msgs) >= 200, 60)
    return fast, silent, msgs, node


def test_a_consumer_that_has_not_reported_holds_the_road_until_it_does_or_times_out():
    """Two consumers: one reports (a recorder that hears the road itself), the other is there
    but silent (a vehicle still loading its kernel). The silent one holds the road at the lead
    (1 s = 200 samples, plus at most one block of 50) from its start; once it reports, the
    slower of the two paces. A consumer that never reports stops holding the road after
    report_timeout_s (wall time), and the other paces alone."""
    fs, block = 200.0, 50
    with ros_graph() as g:
        fast, silent, msgs, node = _two_consumers(g, report_timeout_s=600.0)
        fast.publish(progress_message(published(msgs) / fs - 1 / fs))   # everything published so far
        g.spin_for(2.0)                                                  # the silent one holds it
        assert 200 <= published(msgs) <= 200 + block
        silent.publish(progress_message(0.5))                           # now both report: 0.5 s paces
        assert g.spin_until(lambda: published(msgs) >= 300, 60)
        g.spin_for(1.0)
        assert 300 <= published(msgs) <= 300 + block
    with ros_graph() as g:
        fast, silent, msgs, node = _two_consumers(g, report_timeout_s=0.5)
        fast.publish(progress_message(0.9))
        assert g.spin_until(lambda: published(msgs) >= 380, 60)          # paced on the reporting one
        g.spin_for(1.0)
        assert 380 <= published(msgs) <= 380 + block
        assert ('silent', 'halfcar_model/progress') in node.members.history
