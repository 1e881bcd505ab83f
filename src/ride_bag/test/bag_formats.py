"""Bags of every format written by rosbags (the independent writer) from known sequences: a
drive with a seat Imu, a JointState and an Odometry topic, whose values the tests compare with
what ride_bag reads. Messages are built with rosbags' own typestores and serialised by rosbags
(ROS 1 with the Noetic store, CDR with the Jazzy store), so nothing here shares code with the
reader under test."""

from __future__ import annotations

import contextlib
import dataclasses
import io
from pathlib import Path
import shutil

import numpy as np
import yaml

T0 = 1_700_000_000_000_000_000
IMU_TOPIC = '/vehicle/seat/imu'
JS_TOPIC = '/vehicle/axles'
ODOM_TOPIC = '/odom'
JOINTS = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']


@dataclasses.dataclass
class Drive:
    """The known values: Imu at ``imu_hz`` with jittered receive times, JointState and
    Odometry at a tenth of that rate."""

    imu_log: np.ndarray
    imu_stamp: np.ndarray
    acc: np.ndarray
    gyro: np.ndarray
    quat: np.ndarray
    js_log: np.ndarray
    js_position: np.ndarray
    js_velocity: np.ndarray
    js_effort: np.ndarray
    odom_log: np.ndarray
    odom_position: np.ndarray
    odom_linear: np.ndarray
    odom_angular: np.ndarray

    @property
    def message_count(self) -> int:
        return self.imu_log.size + self.js_log.size + self.odom_log.size

    @property
    def start_ns(self) -> int:
        return int(min(self.imu_log.min(), self.js_log.min(), self.odom_log.min()))

    @property
    def end_ns(self) -> int:
        return int(max(self.imu_log.max(), self.js_log.max(), self.odom_log.max()))

    def part(self, lo: int, hi: int) -> 'Drive':
        """The messages with log times in [lo, hi)."""
        def cut(log, *arrays):
            keep = (log >= lo) & (log < hi)
            return [log[keep]] + [a[keep] for a in arrays]
        imu = cut(self.imu_log, self.imu_stamp, self.acc, self.gyro, self.quat)
        js = cut(self.js_log, self.js_position, self.js_velocity, self.js_effort)
        odom = cut(self.odom_log, self.odom_position, self.odom_linear, self.odom_angular)
        return Drive(*imu, *js, *odom)


def drive(n_imu: int = 600, imu_hz: float = 200.0, seed: int = 3) -> Drive:
    rng = np.random.default_rng(seed)
    i = np.arange(n_imu)
    stamp = T0 + np.round(i * 1e9 / imu_hz).astype(np.int64)
    log = stamp + rng.integers(100_000, 900_000, n_imu)           # received a little later
    t = i / imu_hz
    acc = np.column_stack([0.3 * np.sin(2 * np.pi * 1.3 * t), 0.2 * np.cos(2 * np.pi * 0.7 * t),
                           9.80665 + 0.5 * np.sin(2 * np.pi * 4.0 * t)]) + 0.01 * rng.normal(size=(n_imu, 3))
    gyro = rng.normal(size=(n_imu, 3))
    quat = rng.normal(size=(n_imu, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    k = i[::10]
    js_log = stamp[k] + 50_000
    js_position = np.column_stack([0.01 * np.sin(k / 10), 0.01 * np.cos(k / 10), 1e-3 + 0 * k, 2e-3 + 0 * k])
    js_velocity = rng.normal(size=(k.size, 4))
    js_effort = np.column_stack([100.0 + 0 * k, 110.0 + 0 * k, 2500.0 + 100 * np.sin(k / 7), 2600.0 + 0 * k])
    odom_log = stamp[k] + 70_000
    speed = 5.0 + 0.5 * np.sin(k / 50)
    odom_position = np.column_stack([np.cumsum(speed) / imu_hz * 10, 0 * k, 0 * k])
    odom_linear = np.column_stack([speed, 0.01 * rng.normal(size=k.size), 0 * k])
    odom_angular = np.column_stack([0 * k, 0 * k, 0.1 * rng.normal(size=k.size)])
    return Drive(log, stamp, acc, gyro, quat, js_log, js_position, js_velocity, js_effort,
                 odom_log, odom_position, odom_linear, odom_angular)


def _messages(store, d: Drive, ros1: bool):
    """``(log_ns, topic, type, message)`` of the drive in log-time order, as rosbags messages."""
    T = store.types
    Time = T['builtin_interfaces/msg/Time']

    def header(ns, frame, seq):
        sec, nsec = divmod(int(ns), 1_000_000_000)
        if ros1:
            return T['std_msgs/msg/Header'](seq=seq, stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)
        return T['std_msgs/msg/Header'](stamp=Time(sec=sec, nanosec=nsec), frame_id=frame)

    V, Q = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion']
    out = []
    for j in range(d.imu_log.size):
        m = T['sensor_msgs/msg/Imu'](
            header=header(d.imu_stamp[j], 'seat_imu_link', j),
            orientation=Q(*map(float, d.quat[j])), orientation_covariance=np.zeros(9),
            angular_velocity=V(*map(float, d.gyro[j])), angular_velocity_covariance=np.zeros(9),
            linear_acceleration=V(*map(float, d.acc[j])),
            linear_acceleration_covariance=np.full(9, 0.01))
        out.append((int(d.imu_log[j]), IMU_TOPIC, 'sensor_msgs/msg/Imu', m))
    for j in range(d.js_log.size):
        m = T['sensor_msgs/msg/JointState'](
            header=header(d.js_log[j] - 50_000, '', j), name=list(JOINTS),
            position=d.js_position[j].copy(), velocity=d.js_velocity[j].copy(), effort=d.js_effort[j].copy())
        out.append((int(d.js_log[j]), JS_TOPIC, 'sensor_msgs/msg/JointState', m))
    P, Pose, Tw = T['geometry_msgs/msg/Point'], T['geometry_msgs/msg/Pose'], T['geometry_msgs/msg/Twist']
    for j in range(d.odom_log.size):
        m = T['nav_msgs/msg/Odometry'](
            header=header(d.odom_log[j] - 70_000, 'odom', j), child_frame_id='base_link',
            pose=T['geometry_msgs/msg/PoseWithCovariance'](
                pose=Pose(position=P(*map(float, d.odom_position[j])), orientation=Q(0.0, 0.0, 0.0, 1.0)),
                covariance=np.zeros(36)),
            twist=T['geometry_msgs/msg/TwistWithCovariance'](
                twist=Tw(linear=V(*map(float, d.odom_linear[j])), angular=V(*map(float, d.odom_angular[j]))),
                covariance=np.zeros(36)))
        out.append((int(d.odom_log[j]), ODOM_TOPIC, 'nav_msgs/msg/Odometry', m))
    out.sort(key=lambda x: x[0])
    return out


def write_ros1(path: Path, d: Drive, compression: str | None = None, chunk_bytes: int | None = None,
               finish: bool = True, latched_static: bool = False) -> Path:
    """A ROS 1 bag of the drive written by rosbags (``compression`` None, 'bz2', 'lz4';
    ``finish`` False: the writer aborts, leaving an unindexed bag with the chunks written)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    w = Writer(path)
    if compression:
        w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    if chunk_bytes:
        w.chunk_threshold = chunk_bytes
    w.open()
    conns = {}
    try:
        for log, topic, type_name, msg in _messages(store, d, ros1=True):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, type_name, typestore=store, callerid='/driver')
            w.write(conns[topic], log, store.serialize_ros1(msg, type_name))
        if latched_static:
            c = w.add_connection('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState',
                                 typestore=store, latching=1)
            T = store.types
            m = T['sensor_msgs/msg/JointState'](
                header=T['std_msgs/msg/Header'](seq=0, stamp=T['builtin_interfaces/msg/Time'](sec=0, nanosec=0),
                                                frame_id=''),
                name=['front_tire', 'rear_tire'], position=np.zeros(0), velocity=np.zeros(0),
                effort=np.array([2500.0, 2600.0]))
            w.write(c, d.start_ns, store.serialize_ros1(m, 'sensor_msgs/msg/JointState'))
    except BaseException:
        w.abort()
        raise
    if finish:
        w.close()
    else:
        w.abort()
    return path


def write_sqlite(path: Path, d: Drive, compression: str | None = None, version: int = 9) -> Path:
    """A rosbag2 sqlite3 bag directory of the drive written by rosbags (``compression`` None,
    'file' or 'message': zstd)."""
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=version, storage_plugin=StoragePlugin.SQLITE3)
    if compression:
        w.set_compression(getattr(CompressionMode, compression.upper()), CompressionFormat.ZSTD)
    with w:
        conns = {}
        for log, topic, type_name, msg in _messages(store, d, ros1=False):
            if topic not in conns:
                conns[topic] = w.add_connection(topic, type_name, typestore=store)
            w.write(conns[topic], log, store.serialize_cdr(msg, type_name))
    return path


def write_split_sqlite(path: Path, d: Drive, compression: str | None = None) -> Path:
    """A rosbag2 sqlite3 bag split in two files ``<name>_0.db3``, ``<name>_1.db3`` (each written
    by rosbags, the second with its topics registered in another order so that the topic ids
    differ, as in a real split bag), with one metadata.yaml listing both."""
    mid = int(d.imu_log[d.imu_log.size // 2])
    parts = [d.part(d.start_ns, mid), d.part(mid, d.end_ns + 1)]
    path.mkdir(parents=True)
    metas = []
    for k, part in enumerate(parts):
        tmp = path.parent / f'{path.name}_part{k}'
        if k == 0:
            write_sqlite(tmp, part, compression)
        else:                                         # the topics registered in reverse order
            _write_reversed(tmp, part, compression)
        src = next(f for f in tmp.iterdir() if f.name != 'metadata.yaml')
        suffix = ''.join(src.suffixes)
        shutil.move(src, path / f'{path.name}_{k}{suffix}')
        metas.append(yaml.safe_load((tmp / 'metadata.yaml').read_text())['rosbag2_bagfile_information'])
        shutil.rmtree(tmp)
    info = metas[0]
    info['relative_file_paths'] = [f'{path.name}_{k}.db3' + ('.zstd' if compression == 'file' else '')
                                   for k in range(2)]
    info['message_count'] = sum(m['message_count'] for m in metas)
    info['duration'] = {'nanoseconds': d.end_ns - d.start_ns}
    info['starting_time'] = {'nanoseconds_since_epoch': d.start_ns}
    counts = {}
    for m in metas:
        for t in m['topics_with_message_count']:
            counts[t['topic_metadata']['name']] = counts.get(t['topic_metadata']['name'], 0) + t['message_count']
    for t in info['topics_with_message_count']:
        t['message_count'] = counts[t['topic_metadata']['name']]
    info['files'] = [dict(f, path=info['relative_file_paths'][k]) for k, f in
                     enumerate(m['files'][0] for m in metas)]
    (path / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    return path


def _write_reversed(path: Path, d: Drive, compression: str | None) -> Path:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3)
    if compression:
        w.set_compression(getattr(CompressionMode, compression.upper()), CompressionFormat.ZSTD)
    msgs = _messages(store, d, ros1=False)
    with w:
        conns = {}
        for topic, type_name in sorted({(m[1], m[2]) for m in msgs}, reverse=True):
            conns[topic] = w.add_connection(topic, type_name, typestore=store)
        for log, topic, type_name, msg in msgs:
            w.write(conns[topic], log, store.serialize_cdr(msg, type_name))
    return path


def rosbags_counts(path) -> dict[str, tuple[int, int, int]]:
    """Topic -> (count, first, last log time) as rosbags' AnyReader reads the bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    paths = [Path(path)]
    out: dict[str, list[int]] = {}
    with AnyReader(paths, default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for c, t, _ in r.messages():
            o = out.setdefault(c.topic, [0, t, t])
            o[0] += 1
            o[1], o[2] = min(o[1], t), max(o[2], t)
    return {k: tuple(v) for k, v in out.items()}


def cli(*args):
    """``ridecomfort`` in this process (its error handling included): status, stdout, stderr."""
    from ridecomfort.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main([str(a) for a in args])
    return status, out.getvalue(), err.getvalue()
