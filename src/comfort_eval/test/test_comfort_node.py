"""comfort_eval_node in-process over real DDS: its numbers equal the batch evaluator's.

The publishers here are plain rclpy publishers of sensor_msgs types (not the suite's byte
encoders), as a real IMU driver's would be; the node subscribes raw and decodes the bytes.
"""

import json
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger

from comfort_eval.comfort import COMFORT_BANDS
from comfort_eval.comfort_eval_node import ComfortEvalNode, comfort_code
from comfort_eval.evaluator import evaluate, evaluate_axes
from comfort_eval.orientation import rotation_from_rpy
from comfort_eval.safety import deflection_statistics, rdl_statistics
from ride_comfort_interfaces.msg import ComfortMetrics, RideSafety
from ridecomfort_ros.stamps import set_stamp as stamp
from ridecomfort_ros.testing import ros_graph

FS = 200.0
G = 9.80665                      # standard gravity (ISO 80000-3), written out: an independent value
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 60.0                   # generous: a loaded 2-core machine


def imu(t, acc, q=None):
    m = Imu()
    stamp(m.header.stamp, t)
    m.header.frame_id = 'seat_imu'
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in acc)
    if q is None:
        m.orientation_covariance[0] = -1.0               # REP 145: no orientation
    else:
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = q
    return m


def axles(t, defl, load):
    m = JointState()
    stamp(m.header.stamp, t)
    m.name = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']
    m.position = [defl[0], defl[1], 0.0, 0.0]
    m.velocity = [0.0] * 4
    m.effort = [0.0, 0.0, load[0], load[1]]
    return m


def signal(n, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / FS
    a = 0.6 * np.sin(2 * np.pi * 4.0 * t) + 0.3 * rng.normal(size=n)
    return t, a


def vertical(a):
    """Seat specific force (N, 3): only the vertical vibration, gravity included."""
    return np.column_stack([np.zeros_like(a), np.zeros_like(a), a + G])


def summary(g, node='/comfort_eval'):
    client = g.probe.create_client(Trigger, f'{node}/summary')
    answer = g.call(client, Trigger.Request(), timeout=TIMEOUT, idempotent=True)
    assert answer.success, answer.message
    return json.loads(answer.message)


def publish_all(g, pub, stamps, acc, q=None, every=100):
    for i in range(len(stamps)):
        pub.publish(imu(stamps[i], acc[i], None if q is None else q))
        if i % every == 0:
            g.spin_for(0.005)


def evaluated(node, n):
    ev = node.monitor.evaluation
    return ev is not None and ev.samples == n


def wait_subscribed(g, node, *pubs):
    assert g.spin_until(lambda: node.imu_sub is not None and all(p.get_subscription_count() for p in pubs), TIMEOUT)


def test_numbers_equal_the_batch_evaluator_with_gravity_duplicates_and_disorder():
    n = 1600
    t, a = signal(n)
    defl = np.column_stack([0.01 * np.sin(2 * np.pi * t), 0.012 * np.cos(2 * np.pi * t)])
    static = np.array([2900.0, 3100.0])
    load = static * (1 + np.column_stack([0.4 * np.sin(3 * t), 1.2 * np.sin(5 * t)]))   # rear lifts off
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context))
        metrics, seats, safeties, progress = [], [], [], []
        g.probe.create_subscription(DiagnosticArray, '/comfort/metrics', metrics.append, 100)
        g.probe.create_subscription(ComfortMetrics, '/comfort/seat', seats.append, 100)
        g.probe.create_subscription(RideSafety, '/comfort/safety', safeties.append, 100)
        g.probe.create_subscription(Header, '/comfort_eval/progress', progress.append, LATCHED)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        apub = g.probe.create_publisher(JointState, '/vehicle/axles', RELIABLE)
        spub = g.probe.create_publisher(JointState, '/vehicle/static_tire_load', LATCHED)
        spub.publish(JointState(name=['front_tire', 'rear_tire'], effort=static.tolist()))
        # the node's outputs matched too: a status published before its subscription matched
        # reaches nobody (volatile), and the count below is exact
        assert g.spin_until(lambda: node.imu_sub is not None and node.axles_sub is not None
                            and pub.get_subscription_count() and apub.get_subscription_count()
                            and len(node.monitor.static_loads) == 2
                            and all(p.get_subscription_count() for p in
                                    (node.metrics_pub, node.seat_pub, node.safety_pub)), TIMEOUT)
        for i in range(n):
            pub.publish(imu(t[i], (0.0, 0.0, a[i] + G)))
            apub.publish(axles(t[i], defl[i], load[i]))
            if i == 500:
                pub.publish(imu(t[i], (0.0, 0.0, a[i] + G)))        # a duplicate
            if i == 900:
                pub.publish(imu(t[i - 3], (0.0, 0.0, 5.0)))         # an out-of-order sample
            if i % 100 == 0:
                g.spin_for(0.01)
        assert g.spin_until(lambda: evaluated(node, n) and node.monitor.evaluation.rdl['rear'].samples == n,
                            TIMEOUT)
        got = summary(g)
        ref = evaluate(a + G, FS).as_dict()
        for key in ('aw', 'mtvv', 'vdv', 'crest_factor', 'fs_hz', 'duration_s'):
            assert got[key] == pytest.approx(ref[key], rel=1e-9, abs=1e-12), key
        assert got['comfort'] == ref['comfort']
        assert got['stamps']['duplicates'] == 1 and got['stamps']['out_of_order'] == 1
        r = rdl_statistics({'front': load[:, 0] / static[0] - 1, 'rear': load[:, 1] / static[1] - 1})
        d = deflection_statistics({'front': defl[:, 0], 'rear': defl[:, 1]})
        for axle in ('front', 'rear'):
            for key in ('rms', 'max', 'lift_off_fraction'):
                assert got['rdl'][axle][key] == pytest.approx(getattr(r[axle], key), rel=1e-9, abs=1e-12)
            assert got['deflection'][axle]['rms'] == pytest.approx(d[axle].rms, rel=1e-9)
        # once per second of data at most (a callback that brings several seconds publishes once),
        # the three together, the last at 7 s of data; the rear wheel's lift-off raises the safety status
        assert g.spin_until(lambda: all(m and stamp_s(m[-1].header) >= 7.0 for m in (metrics, seats, safeties)),
                            TIMEOUT)
        assert len(metrics) == len(seats) == len(safeties) <= 7
        safety = metrics[-1].status[1]
        assert safety.name == 'comfort_eval: ride safety' and safety.level == DiagnosticStatus.ERROR
        assert 'rear wheel off the ground' in safety.message
        seat = metrics[-1].status[0]
        values = {kv.key: kv.value for kv in seat.values}
        assert float(values['aw']) > 0 and values['weighting'] == 'Wk'
        # the typed messages carry the same numbers as the summary of the same data time
        typed = seats[-1]
        assert typed.imu_topic == '/vehicle/seat/imu' and typed.sample_rate_hz == pytest.approx(FS)
        assert typed.aw == pytest.approx(float(values['aw']), rel=1e-12) and math.isnan(typed.aw_x)
        assert typed.aw_z == pytest.approx(typed.aw, rel=1e-12)
        assert typed.duplicates == 1 and typed.out_of_order == 1 and typed.rejected == 0
        rear = safeties[-1].rear
        assert rear.lift_off_events >= 1 and rear.min_tire_load_n < 0 and rear.lift_off_fraction > 0
        assert safeties[-1].front.lift_off_events == 0 and safeties[-1].front.static_load_n == static[0]
        # the progress topic reaches the last sample's stamp
        assert g.spin_until(lambda: progress and stamp_s(progress[-1]) == pytest.approx(t[-1]), TIMEOUT)


def stamp_s(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def test_discomfort_threshold_gives_warn_and_restart_starts_a_new_evaluation():
    t, a = signal(800, seed=2)
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[
            Parameter('warn_aw', value=0.1), Parameter('axles_topic', value='')]))
        metrics = []
        g.probe.create_subscription(DiagnosticArray, '/diagnostics', metrics.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        wait_subscribed(g, node, pub)
        for ride in range(2):
            publish_all(g, pub, t, vertical(a))
            assert g.spin_until(lambda: evaluated(node, t.size), TIMEOUT)
        assert g.spin_until(lambda: metrics and metrics[-1].status[0].level == DiagnosticStatus.WARN, TIMEOUT)
        got = summary(g)                     # the second ride alone
        assert got['aw'] == pytest.approx(evaluate(a + G, FS).as_dict()['aw'], rel=1e-9)
        assert got['stamps']['out_of_order'] == 0


def test_gaps_are_counted():
    t, a = signal(600, seed=4)
    keep = np.r_[0:300, 320:600]                                # 20 samples missing
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[Parameter('sample_rate_hz', value=FS)]))
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        wait_subscribed(g, node, pub)
        publish_all(g, pub, t[keep], vertical(a[keep]))
        assert g.spin_until(lambda: evaluated(node, keep.size), TIMEOUT)
        got = summary(g)
        assert got['stamps']['gaps'] == 1
        assert got['stamps']['gap_time_s'] == pytest.approx(20 / FS)


def test_jittery_best_effort_driver_is_heard_and_its_rate_estimated():
    """A live 200 Hz driver stamping with +-2 ms of jitter, publishing best effort (SensorDataQoS,
    as most IMU drivers do): the default subscription hears it, the rate is estimated from the
    stamps (within 1 %), and a_w is the batch a_w of the true signal within 1 %."""
    n = 3000
    t, a = signal(n, seed=6)
    jitter = np.random.default_rng(7).uniform(-0.002, 0.002, n)
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[Parameter('axles_topic', value='')]))
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', qos_profile_sensor_data)
        wait_subscribed(g, node, pub)
        assert node.imu_sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
        # best effort may drop under load: send in small bursts, each taken before the next
        for start in range(0, n, 50):
            stop = min(n, start + 50)
            for i in range(start, stop):
                pub.publish(imu(t[i] + jitter[i], (0.0, 0.0, a[i] + G)))
            g.spin_until(lambda: node.imu_messages >= stop, 5.0)
        assert g.spin_until(lambda: node.imu_messages >= n - 5, TIMEOUT)
        got = summary(g)
        assert got['rate']['changes'] == 0 and got['samples'] == node.imu_messages
        assert got['rate']['estimated'] and got['fs_hz'] == pytest.approx(FS, rel=0.01)
        assert got['aw'] == pytest.approx(evaluate(a + G, FS).aw, rel=0.01)


@pytest.mark.parametrize('how', ['mounting', 'orientation'])
def test_tilted_imu_three_axes_equal_the_batch_evaluation_of_the_seat_axes(how):
    """An IMU rolled 20 degrees about x: rotated back by mounting_rpy, or levelled by the IMU's
    own orientation; x, y and z evaluated together (W_d, W_d, W_k, seated k-factors) equal the
    batch vibration total value of the true seat signal."""
    n = 1200
    rng = np.random.default_rng(9)
    t = np.arange(n) / FS
    seat = np.column_stack([0.3 * np.sin(2 * np.pi * 1.5 * t) + 0.1 * rng.normal(size=n),
                            0.2 * np.sin(2 * np.pi * 0.9 * t) + 0.1 * rng.normal(size=n),
                            0.6 * np.sin(2 * np.pi * 5.0 * t) + 0.2 * rng.normal(size=n)])
    roll = math.radians(20.0)
    R = rotation_from_rpy(roll, 0.0, 0.0)                    # IMU frame in the seat frame
    f_imu = (seat + [0.0, 0.0, G]) @ R                       # f_imu = R^T f_seat, row-wise
    params = [Parameter('axes', value='xyz'), Parameter('axles_topic', value=''),
              Parameter('sample_rate_hz', value=FS)]
    q = None
    if how == 'mounting':
        params.append(Parameter('mounting_rpy', value=[roll, 0.0, 0.0]))
    else:
        params.append(Parameter('use_orientation', value=True))
        q = (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2))   # the IMU's tilt in a level frame
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=params))
        seats = []
        g.probe.create_subscription(ComfortMetrics, '/comfort/seat', seats.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        wait_subscribed(g, node, pub)
        publish_all(g, pub, t, f_imu, q)
        assert g.spin_until(lambda: evaluated(node, n), TIMEOUT)
        got = summary(g)
        ref = evaluate_axes({'x': seat[:, 0], 'y': seat[:, 1], 'z': seat[:, 2]}, FS)
        assert got['aw'] == pytest.approx(ref.aw, rel=1e-6)
        for axis in 'xyz':
            assert got['axes'][axis]['aw'] == pytest.approx(ref.axes[axis].aw, rel=1e-6)
        assert got['axis_factors'] == {'x': 1.4, 'y': 1.4, 'z': 1.0}     # ISO 2631-1 7.2.3, seated health
        assert g.spin_until(lambda: seats, TIMEOUT)
        assert not math.isnan(seats[-1].aw_x) and not math.isnan(seats[-1].aw_y)


@pytest.mark.parametrize('bad', [math.nan, math.inf, 1e300])
def test_a_bad_sample_is_counted_and_skipped(bad):
    """One non-finite or absurd sample among 2000 does not stop the monitor: it is counted in
    the status, and the rest equal the batch evaluation without it."""
    n = 2000
    t, a = signal(n, seed=11)
    acc = vertical(a)
    acc[700, 2] = bad
    keep = np.arange(n) != 700
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[
            Parameter('axles_topic', value=''), Parameter('sample_rate_hz', value=FS)]))
        seats = []
        g.probe.create_subscription(ComfortMetrics, '/comfort/seat', seats.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        wait_subscribed(g, node, pub)
        publish_all(g, pub, t, acc)
        assert g.spin_until(lambda: evaluated(node, n - 1), TIMEOUT)
        got = summary(g)
        assert got['stamps']['rejected'] == 1
        assert got['aw'] == pytest.approx(evaluate(a[keep] + G, FS).aw, rel=1e-9)
        assert g.spin_until(lambda: seats and seats[-1].rejected == 1, TIMEOUT)


def test_lost_seat_samples_are_reported():
    """A best-effort seat IMU floods a subscription deeper than Fast DDS holds (5000 samples,
    qos_overrides depth 10000) while the node takes nothing (same participant: delivery is
    synchronous, the counts exact): the refused samples are reported lost by DDS once a later
    one arrives, in ~/summary, comfort/seat and the seat status; taken + lost = published."""
    n, more = 8000, 400
    t, a = signal(n + 1 + more, seed=12)
    acc = vertical(a)
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[
            Parameter('axles_topic', value=''), Parameter('sample_rate_hz', value=FS),
            Parameter('qos_overrides./vehicle/seat/imu.subscription.depth', value=10000)]))
        seats, metrics = [], []
        g.probe.create_subscription(ComfortMetrics, '/comfort/seat', seats.append, 100)
        g.probe.create_subscription(DiagnosticArray, '/comfort/metrics', metrics.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', qos_profile_sensor_data)
        wait_subscribed(g, node, pub)
        assert node.imu_sub.qos_profile.depth == 10000
        pub.publish(imu(t[0], acc[0]))
        assert g.spin_until(lambda: node.imu_messages == 1, TIMEOUT)
        for i in range(1, n):                            # the node takes nothing meanwhile
            pub.publish(imu(t[i], acc[i]))
        assert g.spin_until(lambda: node.imu_messages == 1 + 5000, TIMEOUT), node.imu_messages
        pub.publish(imu(t[n], acc[n]))                   # a later sample: the loss is seen
        assert g.spin_until(lambda: node.imu_messages + node.lost == n + 1, TIMEOUT), \
            (node.imu_messages, node.lost)
        lost = n - 5000 - 1
        assert node.lost == lost and node.imu_messages == 5002
        # two more seconds of data, taken as they come: the next statuses carry the count
        publish_all(g, pub, t[n + 1:], acc[n + 1:], every=20)
        assert g.spin_until(lambda: node.imu_messages == 5002 + more, TIMEOUT)
        assert node.lost == lost and summary(g)['lost'] == lost
        assert g.spin_until(lambda: seats and seats[-1].lost == lost, TIMEOUT)
        values = {kv.key: kv.value for kv in metrics[-1].status[0].values}
        assert values['lost'] == str(lost) and f'{lost} samples lost' in metrics[-1].status[0].message


def test_comfort_code_follows_annex_c():
    """Annex C's overlapping bands: the code is the most severe band holding a_w."""
    assert comfort_code(0.2)[0] == ComfortMetrics.COMFORT_NOT_UNCOMFORTABLE
    assert comfort_code(0.9)[0] == ComfortMetrics.COMFORT_UNCOMFORTABLE          # 0.8-1.6 (and 0.5-1.0)
    assert comfort_code(3.0)[0] == ComfortMetrics.COMFORT_EXTREMELY_UNCOMFORTABLE
    assert comfort_code(math.nan)[0] == ComfortMetrics.COMFORT_UNKNOWN
    assert len(COMFORT_BANDS) == 6


def test_bad_parameter_is_refused():
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context))
        result = node.set_parameters([Parameter('warn_aw', value=5.0)])[0]
        assert not result.successful and 'warn_aw' in result.reason
        result = node.set_parameters([Parameter('publish_period_s', value=-1.0)])[0]
        assert not result.successful and 'publish_period_s' in result.reason
        assert node.get_parameter('publish_period_s').value == 1.0
