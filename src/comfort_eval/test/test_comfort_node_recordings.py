"""comfort_eval_node over real DDS on IMUs as robots carry them: mounted y-up and tilted (the
default ``vertical: auto``), and a driver stamping on receipt with jitter and dropouts (the rate
estimated). One graph, three nodes in namespaces, plain rclpy publishers; every message sent is
counted in. Known answers: the untilted record's vertical a_w, the samples delivered, the slots
dropped."""

import json
import math

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from comfort_eval.comfort_eval_node import ComfortEvalNode
from comfort_eval.evaluator import evaluate
from comfort_eval.orientation import rotation_from_rpy
from ridecomfort_ros.stamps import set_stamp
from ridecomfort_ros.testing import ros_graph

G = 9.80665
FS = 200.0
TIMEOUT = 90.0
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
MOUNTS = {'yup': rotation_from_rpy(math.pi / 2, 0.0, 0.0),
          'tilted': rotation_from_rpy(math.radians(12.0), math.radians(-7.0), math.radians(30.0))}


def seat_signal(t):
    return np.column_stack([0.25 * np.sin(2 * np.pi * 1.0 * t + 0.3), 0.2 * np.sin(2 * np.pi * 2.0 * t + 1.1),
                            G + 0.8 * np.sin(2 * np.pi * 5.0 * t + 0.7) + 0.3 * np.sin(2 * np.pi * 1.6 * t)])


def message(t, acc):
    m = Imu()
    set_stamp(m.header.stamp, float(t))
    m.header.frame_id = 'imu_link'
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (float(v) for v in acc)
    m.orientation_covariance[0] = -1.0
    return m


def receipt(seconds=20.0, fs=183.0, seed=5):
    """A driver stamping on receipt: exponential latency (mean half a period) and pairs delivered
    together, 2 % of the samples dropped and a 1 s dropout; (stamps s, samples, slots)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    k = np.arange(n)
    keep = rng.random(n) >= 0.02
    keep[int(8 * fs):int(9 * fs)] = False
    keep[:300] = keep[-100:] = True                 # the start and the end whole: every gap decided
    k = k[keep]
    t = (k + rng.exponential(0.5, k.size) + np.where(k % 2 == 0, 1.0, 0.0)) / fs
    order = np.argsort(t, kind='stable')
    return 1000.0 + t[order], seat_signal(k[order] / fs), k[order]


@pytest.fixture(scope='module')
def graph():
    n = int(15 * FS)
    t = np.arange(n) / FS
    seat = seat_signal(t)
    rt, racc, rk = receipt()
    streams = {ns: (t, seat @ R) for ns, R in MOUNTS.items()}          # f_imu = R^T f_seat, row-wise
    streams['receipt'] = (rt, racc)
    with ros_graph() as g:
        nodes = {ns: g.add(ComfortEvalNode(context=g.context, namespace=f'/{ns}')) for ns in streams}
        pubs = {ns: g.probe.create_publisher(Imu, f'/{ns}/vehicle/seat/imu', RELIABLE) for ns in streams}
        assert g.spin_until(lambda: all(nodes[ns].imu_sub is not None and pubs[ns].get_subscription_count()
                                        for ns in streams), TIMEOUT)
        for ns, (ts, acc) in streams.items():
            for i in range(ts.size):
                pubs[ns].publish(message(ts[i], acc[i]))
                if i % 200 == 0:
                    g.spin_for(0.005)
        assert g.spin_until(lambda: all(nodes[ns].imu_messages == streams[ns][0].size for ns in streams), TIMEOUT)
        assert g.spin_until(lambda: all(nodes[ns].monitor.evaluation is not None and
                                        nodes[ns].monitor.evaluation.samples == streams[ns][0].size
                                        for ns in streams), TIMEOUT)
        summaries = {}
        for ns in streams:
            client = g.probe.create_client(Trigger, f'/{ns}/comfort_eval/summary')
            answer = g.call(client, Trigger.Request(), timeout=TIMEOUT, idempotent=True)
            assert answer.success, answer.message
            summaries[ns] = json.loads(answer.message)
        yield {'summaries': summaries, 'seat': seat, 'receipt': (rt, racc, rk)}


@pytest.mark.parametrize('mount', list(MOUNTS))
def test_a_y_up_and_a_tilted_imu_give_the_vertical_aw_by_default(graph, mount):
    got = graph['summaries'][mount]
    ref = evaluate(graph['seat'][:, 2], FS)
    for key in ('aw', 'mtvv', 'vdv'):
        assert got[key] == pytest.approx(getattr(ref, key), rel=0.005), key
    v = got['vertical']
    assert v['method'] == 'auto' and v['axis'] == {'yup': '+y', 'tilted': '+z'}[mount]
    assert v['residual_tilt_deg'] < 0.5 and got['fs_hz'] == FS
    if mount == 'tilted':
        cos = math.cos(math.radians(12.0)) * math.cos(math.radians(-7.0))
        assert v['tilt_deg'] == pytest.approx(math.degrees(math.acos(cos)), abs=0.1)


def test_a_driver_stamping_on_receipt_with_dropouts(graph):
    """The rate within 0.5 % from the first window of stamps (0.05 % here, with latency up to two
    periods), MTVV and VDV those of the samples delivered, the gaps counted as the slots
    dropped, duration + gap time = span."""
    got = graph['summaries']['receipt']
    t, acc, k = graph['receipt']
    fs = 183.0
    assert got['rate']['estimated'] and got['fs_hz'] == pytest.approx(fs, rel=0.005)
    st = got['stamps']
    assert st['rate_method'] == 'grid fit' and st['resample_method'] == 'grid' and st['jitter'] > 0.2
    ref = evaluate(acc[:, 2], fs)
    assert got['mtvv'] == pytest.approx(ref.mtvv, rel=1e-3) and got['vdv'] == pytest.approx(ref.vdv, rel=1e-3)
    assert got['samples'] == t.size and st['duplicates'] == st['out_of_order'] == 0
    missing = int(k.max() - k.min() + 1 - k.size)
    assert st['gap_time_s'] == pytest.approx(missing / fs, abs=3 / fs)
    assert st['longest_gap_s'] == pytest.approx(1.0 + 1 / fs, abs=4 / fs)
    assert got['duration_s'] + st['gap_time_s'] == pytest.approx(st['span_s'], abs=3 / fs)
