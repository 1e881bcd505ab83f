"""`ridecomfort bag analyze` on bags written by an independent writer (rosbags, standing in
for `ros2 bag record`): the ISO 2631 and ride-safety numbers equal the batch evaluators'."""

import json
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from comfort_eval.evaluator import evaluate
from comfort_eval.safety import deflection_statistics, rdl_statistics
from halfcar_model.simulate import simulate
from halfcar_model.vehicle import load_vehicle
from ride_common.constants import GRAVITY

RIDECOMFORT = str(Path(sys.executable).with_name('ridecomfort'))
FS, SPEED = 200.0, 30 / 3.6
T0_NS = 1_800_000_000_000_000_000


def ride(n=3000, seed=0):
    q = np.cumsum(np.random.default_rng(seed).normal(size=n)) * 3e-4
    return simulate(load_vehicle(), q, FS, SPEED)


def rosbags_bag(path, r, extra_topic=False):
    """The ride as ros2 bag record would store it, written and serialised by rosbags."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Vec, Quat = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    v = load_vehicle()
    G = {'front': v.front_static_load, 'rear': v.rear_static_load}

    def header(t):
        ns = int(round(t * 1e9))
        return Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='seat')

    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    inf = QosTime(9223372036, 854775807)

    def offer(durability):
        return [Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, durability, inf, inf,
                    QosLiveliness.AUTOMATIC, inf, False)]

    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        imu = w.add_connection('/vehicle/seat/imu', 'sensor_msgs/msg/Imu', typestore=store,
                               offered_qos_profiles=offer(QosDurability.VOLATILE))
        axles = w.add_connection('/vehicle/axles', 'sensor_msgs/msg/JointState', typestore=store,
                                 offered_qos_profiles=offer(QosDurability.VOLATILE))
        static = w.add_connection('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState', typestore=store,
                                  offered_qos_profiles=offer(QosDurability.TRANSIENT_LOCAL))
        w.write(static, T0_NS, store.serialize_cdr(T['sensor_msgs/msg/JointState'](
            header=header(0.0), name=['front_tire', 'rear_tire'], position=np.zeros(0), velocity=np.zeros(0),
            effort=np.array([G['front'], G['rear']])), 'sensor_msgs/msg/JointState'))
        if extra_topic:
            from rosbags.typesys import get_types_from_msg
            store.register(get_types_from_msg('float64 speed\n', 'vendor_msgs/msg/WheelSpeed'))
            odd = w.add_connection('/vendor/wheel_speed', 'vendor_msgs/msg/WheelSpeed', typestore=store)
        zero9 = np.zeros(9)
        for i, t in enumerate(r.t):
            log = T0_NS + i * 5_000_000 + 50_000          # arrival order, as a recorder logs it
            msg = T['sensor_msgs/msg/Imu'](
                header=header(t), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0), orientation_covariance=zero9 - 1,
                angular_velocity=Vec(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=zero9,
                linear_acceleration=Vec(x=0.0, y=0.0, z=float(r.outputs['seat_accel'][i] + GRAVITY)),
                linear_acceleration_covariance=zero9)
            w.write(imu, log, store.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
            js = T['sensor_msgs/msg/JointState'](
                header=header(t), name=['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire'],
                position=np.array([r.outputs['front_deflection'][i], r.outputs['rear_deflection'][i], 0.0, 0.0]),
                velocity=np.zeros(4),
                effort=np.array([0.0, 0.0, r.outputs['front_tire_load'][i] + G['front'],
                                 r.outputs['rear_tire_load'][i] + G['rear']]))
            w.write(axles, log + 1000, store.serialize_cdr(js, 'sensor_msgs/msg/JointState'))
            if extra_topic and i % 10 == 0:
                w.write(odd, log + 2000, store.serialize_cdr(T['vendor_msgs/msg/WheelSpeed'](speed=8.3),
                                                             'vendor_msgs/msg/WheelSpeed'))
    return path


def analyze(*args, check=True):
    proc = subprocess.run([RIDECOMFORT, 'bag', 'analyze', *map(str, args), '--json'], capture_output=True,
                          text=True, timeout=120)
    if check:
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)
    return proc


@pytest.fixture(scope='module')
def recorded(tmp_path_factory):
    r = ride()
    return r, rosbags_bag(tmp_path_factory.mktemp('bags') / 'drive', r, extra_topic=True)


def test_rosbags_written_bag_gives_the_evaluators_numbers(recorded):
    r, path = recorded
    got = analyze(path)
    ref = evaluate(r.outputs['seat_accel'] + GRAVITY, FS).as_dict()
    for key in ('fs_hz', 'duration_s', 'aw', 'mtvv', 'vdv', 'crest_factor'):
        assert got[key] == pytest.approx(ref[key], rel=1e-9), key
    assert got['comfort'] == ref['comfort'] and got['weighting'] == 'Wk'
    assert got['timing'] == 'header' and got['stamps']['duplicates'] == got['stamps']['gaps'] == 0
    rdl = rdl_statistics({axle: r.outputs[f'{axle}_rdl'] for axle in ('front', 'rear')})
    defl = deflection_statistics({axle: r.outputs[f'{axle}_deflection'] for axle in ('front', 'rear')})
    for axle in ('front', 'rear'):
        assert got['rdl'][axle]['rms'] == pytest.approx(rdl[axle].rms, rel=1e-9)
        assert got['rdl'][axle]['max'] == pytest.approx(rdl[axle].max, rel=1e-9)
        assert got['deflection'][axle]['three_sigma'] == pytest.approx(defl[axle].three_sigma, rel=1e-9)
    counts = {t['name']: t['count'] for t in got['topics']}
    assert counts['/vehicle/seat/imu'] == r.t.size == counts['/vehicle/axles']
    # the unknown type is reported, the rest analysed
    assert got['unknown_types'] == {'vendor_msgs/msg/WheelSpeed': ['/vendor/wheel_speed']}


def test_bare_mcap_and_a_truncated_copy(recorded, tmp_path):
    r, path = recorded
    mcap = next(Path(path).glob('*.mcap'))
    bare = analyze(mcap)
    assert bare['aw'] == pytest.approx(analyze(path)['aw'], rel=1e-12)
    cut = tmp_path / 'cut.mcap'
    data = mcap.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.6)])
    got = analyze(cut)
    assert got['bag']['complete'] is False
    assert 0 < got['samples'] < r.t.size
    ref = evaluate(r.outputs['seat_accel'][: got['samples']] + GRAVITY, FS).as_dict()
    assert got['aw'] == pytest.approx(ref['aw'], rel=1e-9)     # the complete chunks, in full


def test_duplicates_and_disorder_in_the_stamps(tmp_path):
    r = ride(2000, seed=5)
    order = np.arange(r.t.size)
    order[[700, 701]] = order[[701, 700]]                                 # two swapped
    dup = np.insert(order, 1200, 1199)                                    # one duplicated
    shuffled = type(r)(t=r.t[dup], q_front=r.q_front, q_rear=r.q_rear,
                       outputs={k: v[dup] for k, v in r.outputs.items()}, fs=r.fs)
    got = analyze(rosbags_bag(tmp_path / 'odd', shuffled))
    assert got['stamps']['duplicates'] == 1 and got['stamps']['out_of_order'] == 1
    assert got['stamps']['out_of_order_dropped'] == 0                     # the late one is put in its place
    assert got['aw'] == pytest.approx(evaluate(r.outputs['seat_accel'] + GRAVITY, FS).as_dict()['aw'], rel=1e-9)
    assert any('1 samples arrived out of order: 1 put in place' in w for w in got['warnings'])


@pytest.mark.parametrize('make, expect', [
    (lambda p: p.write_text('not a bag'), 'not'),
    (lambda p: p.mkdir(), 'metadata.yaml'),
])
def test_not_a_bag(tmp_path, make, expect):
    path = tmp_path / 'thing.mcap'
    make(path)
    proc = analyze(path, check=False)
    assert proc.returncode == 2 and 'Traceback' not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and expect in proc.stderr


def test_missing_or_empty_imu_topic(recorded, tmp_path):
    _, path = recorded
    proc = analyze(path, '--imu-topic', '/nope', check=False)
    assert proc.returncode == 2 and '/nope' in proc.stderr and '/vehicle/seat/imu' in proc.stderr
    from ride_bag import BagWriter
    empty = tmp_path / 'empty'
    with BagWriter(empty) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
    proc = analyze(empty, check=False)
    assert proc.returncode == 2 and 'no messages' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
