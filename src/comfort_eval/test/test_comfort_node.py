"""comfort_eval_node in-process over real DDS: its numbers equal the batch evaluator's."""

import json

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu, JointState
from std_srvs.srv import Trigger

from comfort_eval.comfort_node import ComfortEvalNode
from comfort_eval.metrics import evaluate
from comfort_eval.safety import deflection_statistics, rdl_statistics
from ridecomfort_ros.stamps import set_stamp as stamp
from ridecomfort_ros.testing import ros_graph

FS = 200.0
G = 9.80665
RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def imu(t, a):
    m = Imu()
    stamp(m.header.stamp, t)
    m.header.frame_id = 'seat'
    m.linear_acceleration.z = a
    m.orientation_covariance[0] = -1.0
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


def summary(g):
    client = g.probe.create_client(Trigger, '/comfort_eval/summary')
    answer = g.call(client, Trigger.Request())
    assert answer.success, answer.message
    return json.loads(answer.message)


def test_numbers_equal_the_batch_evaluator_with_gravity_duplicates_and_disorder():
    n = 1600
    t, a = signal(n)
    defl = np.column_stack([0.01 * np.sin(2 * np.pi * t), 0.012 * np.cos(2 * np.pi * t)])
    static = np.array([2900.0, 3100.0])
    load = static * (1 + np.column_stack([0.4 * np.sin(3 * t), 1.2 * np.sin(5 * t)]))   # rear lifts off
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context))
        metrics = []
        g.probe.create_subscription(DiagnosticArray, '/comfort/metrics', metrics.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        apub = g.probe.create_publisher(JointState, '/vehicle/axles', RELIABLE)
        spub = g.probe.create_publisher(JointState, '/vehicle/static_tire_load', LATCHED)
        spub.publish(JointState(name=['front_tire', 'rear_tire'], effort=static.tolist()))
        assert g.spin_until(lambda: pub.get_subscription_count() and apub.get_subscription_count()
                            and len(node.static_loads) == 2, 10)
        for i in range(n):
            pub.publish(imu(t[i], a[i] + G))
            apub.publish(axles(t[i], defl[i], load[i]))
            if i == 500:
                pub.publish(imu(t[i], a[i] + G))               # a duplicate
            if i == 900:
                pub.publish(imu(t[i - 3], 5.0))                # an out-of-order sample
            if i % 100 == 0:
                g.spin_for(0.01)
        assert g.spin_until(lambda: node.evaluation and node.evaluation.seat.samples == n
                            and node.evaluation.rdl['rear'].samples == n, 20)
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
        # once per second of data, and the rear wheel's lift-off raises the safety status
        assert g.spin_until(lambda: len(metrics) >= 7, 5)
        safety = metrics[-1].status[1]
        assert safety.name == 'comfort_eval: ride safety' and safety.level == DiagnosticStatus.ERROR
        assert 'rear wheel off the ground' in safety.message
        seat = metrics[-1].status[0]
        values = {kv.key: kv.value for kv in seat.values}
        assert float(values['aw']) > 0 and values['weighting'] == 'Wk'


def test_discomfort_threshold_gives_warn_and_restart_starts_a_new_evaluation():
    t, a = signal(800, seed=2)
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[
            Parameter('warn_aw', value=0.1), Parameter('axles_topic', value='')]))
        metrics = []
        g.probe.create_subscription(DiagnosticArray, '/comfort/metrics', metrics.append, 100)
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        assert g.spin_until(lambda: pub.get_subscription_count(), 10)
        for ride in range(2):
            for i in range(t.size):
                pub.publish(imu(t[i], a[i] + G))
                if i % 100 == 0:
                    g.spin_for(0.01)
            assert g.spin_until(lambda: node.evaluation and node.evaluation.seat.samples == t.size, 20)
        assert metrics and metrics[-1].status[0].level == DiagnosticStatus.WARN
        got = summary(g)                     # the second ride alone
        assert got['aw'] == pytest.approx(evaluate(a + G, FS).as_dict()['aw'], rel=1e-9)
        assert got['stamps']['out_of_order'] == 0


def test_gaps_are_counted():
    t, a = signal(600, seed=4)
    keep = np.r_[0:300, 320:600]                                # 20 samples missing
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context, parameter_overrides=[Parameter('sample_rate_hz', value=FS)]))
        pub = g.probe.create_publisher(Imu, '/vehicle/seat/imu', RELIABLE)
        assert g.spin_until(lambda: pub.get_subscription_count(), 10)
        for i in keep:
            pub.publish(imu(t[i], a[i]))
        assert g.spin_until(lambda: node.evaluation and node.evaluation.seat.samples == keep.size, 20)
        got = summary(g)
        assert got['stamps']['gaps'] == 1
        assert got['stamps']['gap_time_s'] == pytest.approx(20 / FS)


def test_bad_parameter_is_refused():
    with ros_graph() as g:
        node = g.add(ComfortEvalNode(context=g.context))
        result = node.set_parameters([Parameter('axis', value='q')])[0]
        assert not result.successful and 'axis' in result.reason
        assert node.get_parameter('axis').value == 'z'
