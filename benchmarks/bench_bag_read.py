"""Reading an Imu topic from rosbag2 sqlite3 and ROS 1 bags: ride_bag against rosbags.

The same seat-IMU recording (``--messages`` sensor_msgs/Imu at 200 Hz, varying values, plus a
JointState topic at 20 Hz interleaved) is written by rosbags' own writers as

* a rosbag2 sqlite3 bag (``.db3``), plain and with MESSAGE zstd compression,
* a ROS 1 bag (format 2.0) with uncompressed, bz2 and lz4 chunks,

and the Imu topic is read back, open included, by

* ``BagReader(path).read_imu(topic)`` (ride_bag: vectorised numpy decoding of the payloads),
* rosbags as a user would to get the same arrays: ``AnyReader.messages`` + ``deserialize_cdr``
  / ``deserialize_ros1`` per message (and, as a floor, the bare ``messages()`` iteration that
  yields raw bytes only),
* ``BagReader.messages(topic, decode=False)``: ride_bag's generic path (CDR per message, ROS 1
  converted), what the player and the viewer use.

Values are checked equal between the two readers. Every reading is timed ``--repeats`` times;
medians and the ratios (messages/s ride_bag / rosbags) are printed.

    .venv/bin/python benchmarks/bench_bag_read.py [--messages 200000] [--repeats 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import tempfile

import numpy as np
from timing import median_time

IMU_TOPIC = '/imu/data'
JS_TOPIC = '/joint_states'
T0 = 1_700_000_000_000_000_000
FS = 200.0


def values(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Receive times (ns) and linear accelerations (n, 3) of the recording."""
    rng = np.random.default_rng(1)
    t = T0 + np.round(np.arange(n) * 1e9 / FS).astype(np.int64)
    acc = rng.normal(size=(n, 3)) + (0.0, 0.0, 9.80665)
    return t, acc


def _imu(store, ros1: bool, t: int, a, seq: int):
    T = store.types
    sec, nsec = divmod(int(t), 1_000_000_000)
    stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
    header = (T['std_msgs/msg/Header'](seq=seq, stamp=stamp, frame_id='imu_link') if ros1 else
              T['std_msgs/msg/Header'](stamp=stamp, frame_id='imu_link'))
    V = T['geometry_msgs/msg/Vector3']
    return T['sensor_msgs/msg/Imu'](
        header=header, orientation=T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
        orientation_covariance=np.zeros(9), angular_velocity=V(0.0, 0.0, 0.0),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=V(*map(float, a)),
        linear_acceleration_covariance=np.zeros(9))


def _payloads(store, ros1: bool, t, acc) -> list[bytes]:
    """Serialised Imu messages: one serialised by rosbags, the others patched from it (stamp,
    seq and acceleration at their offsets, checked on the first)."""
    ser = store.serialize_ros1 if ros1 else (lambda m, n: store.serialize_cdr(m, n, little_endian=True))
    template = np.frombuffer(bytes(ser(_imu(store, ros1, t[0], acc[0], 0), 'sensor_msgs/msg/Imu')),
                             dtype=np.uint8)
    size = template.size
    rows = np.repeat(template[None, :], t.size, axis=0)
    stamp_at = 4                                     # after seq (ROS 1) or encapsulation (CDR)
    acc_at = size - 8 * 12                           # linear_acceleration, then its covariance
    sec, nsec = np.divmod(t, 1_000_000_000)
    rows[:, stamp_at:stamp_at + 4] = sec.astype('<u4').view(np.uint8).reshape(-1, 4)
    rows[:, stamp_at + 4:stamp_at + 8] = nsec.astype('<u4').view(np.uint8).reshape(-1, 4)
    rows[:, acc_at:acc_at + 24] = acc.astype('<f8').view(np.uint8).reshape(-1, 24)
    if ros1:
        rows[:, 0:4] = np.arange(t.size, dtype='<u4').view(np.uint8).reshape(-1, 4)
    raw = rows.tobytes()
    out = [raw[i * size:(i + 1) * size] for i in range(t.size)]
    check = bytes(ser(_imu(store, ros1, t[-1], acc[-1], t.size - 1), 'sensor_msgs/msg/Imu'))
    assert out[-1] == check, 'patched payload differs from rosbags\' serialisation'
    return out


def _joint_state(store, ros1: bool, t: int) -> bytes:
    T = store.types
    sec, nsec = divmod(int(t), 1_000_000_000)
    stamp = T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec)
    header = (T['std_msgs/msg/Header'](seq=0, stamp=stamp, frame_id='') if ros1 else
              T['std_msgs/msg/Header'](stamp=stamp, frame_id=''))
    m = T['sensor_msgs/msg/JointState'](header=header, name=['a', 'b'], position=np.array([1.0, 2.0]),
                                        velocity=np.zeros(0), effort=np.zeros(0))
    return bytes(store.serialize_ros1(m, 'sensor_msgs/msg/JointState') if ros1 else
                 store.serialize_cdr(m, 'sensor_msgs/msg/JointState'))


def _write(w, store, ros1: bool, t, acc) -> None:
    """The Imu topic and a JointState topic at a tenth of its rate, through an open writer."""
    imu = _payloads(store, ros1, t, acc)
    ci = w.add_connection(IMU_TOPIC, 'sensor_msgs/msg/Imu', typestore=store)
    cj = w.add_connection(JS_TOPIC, 'sensor_msgs/msg/JointState', typestore=store)
    for i in range(t.size):
        w.write(ci, int(t[i]), imu[i])
        if i % 10 == 0:
            w.write(cj, int(t[i]) + 1, _joint_state(store, ros1, t[i]))


def write_sqlite(path: Path, t, acc, compression: str | None) -> Path:
    from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    w = Writer(path, version=9, storage_plugin=StoragePlugin.SQLITE3)
    if compression:
        w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    with w:
        _write(w, get_typestore(Stores.ROS2_JAZZY), False, t, acc)
    return path


def write_ros1(path: Path, t, acc, compression: str | None) -> Path:
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    w = Writer(path)
    if compression:
        w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    with w:
        _write(w, get_typestore(Stores.ROS1_NOETIC), True, t, acc)
    return path


def ours(path: Path) -> np.ndarray:
    from ride_bag import BagReader
    with BagReader(path) as r:
        return r.read_imu(IMU_TOPIC).linear_acceleration


def ours_messages(path: Path) -> int:
    from ride_bag import BagReader
    with BagReader(path) as r:
        return sum(1 for _ in r.messages(IMU_TOPIC, decode=False))


def rosbags_values(path: Path) -> np.ndarray:
    """What a rosbags user writes to get the accelerations of a topic."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    out = []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == IMU_TOPIC]
        for c, _, raw in r.messages(connections=conns):
            a = r.deserialize(raw, c.msgtype).linear_acceleration
            out.append((a.x, a.y, a.z))
    return np.asarray(out)


def rosbags_raw(path: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        conns = [c for c in r.connections if c.topic == IMU_TOPIC]
        return sum(1 for _ in r.messages(connections=conns))


def timed(fn, repeats: int):
    """Median time of ``repeats`` calls of ``fn`` (s) and its last result."""
    results = []
    return median_time(lambda: results.append(fn()), repeats), results[-1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=200_000, help='Imu messages per bag')
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--quick', action='store_true', help='20,000 messages, 3 runs')
    args = ap.parse_args()
    n, repeats = (20_000, 3) if args.quick else (args.messages, args.repeats)
    t, acc = values(n)
    rows = []
    with tempfile.TemporaryDirectory(prefix='bench_bag_read_') as d:
        tmp = Path(d)
        bags = {}
        for comp in (None, 'message'):
            name = 'sqlite3' + (', zstd per message' if comp else '')
            bags[name] = (write_sqlite(tmp / f'sql_{comp}', t, acc, comp), 'sqlite3')
        for comp in (None, 'bz2', 'lz4'):
            bags[f'ROS 1, {comp or "uncompressed"} chunks'] = (write_ros1(tmp / f'r1_{comp}.bag', t, acc, comp),
                                                                'ros1')
        print(f'{n:,} Imu messages at {FS:g} Hz (+{n // 10:,} JointState) per bag, written by rosbags; '
              f'median of {repeats} runs, open included')
        print(f'{"bag":<30}{"size MB":>9}{"ride_bag read_imu":>19}{"rosbags + deser.":>18}{"ratio":>8}'
              f'{"rosbags raw":>13}{"ratio":>8}{"ride_bag messages()":>21}')
        for name, (path, _) in bags.items():
            size = sum(f.stat().st_size for f in ([path] if path.is_file() else path.iterdir()))
            t_ours, a = timed(lambda: ours(path), repeats)
            t_rb, b = timed(lambda: rosbags_values(path), repeats)
            np.testing.assert_array_equal(a, acc)
            np.testing.assert_array_equal(b, acc)
            t_raw, k = timed(lambda: rosbags_raw(path), repeats)
            t_msg, m = timed(lambda: ours_messages(path), repeats)
            assert k == n and m == n
            rate = {key: n / v for key, v in (('ours', t_ours), ('rb', t_rb), ('raw', t_raw), ('msg', t_msg))}
            rows.append((name, rate))
            print(f'{name:<30}{size / 1e6:>9.1f}{rate["ours"]:>14,.0f} /s{rate["rb"]:>13,.0f} /s'
                  f'{rate["ours"] / rate["rb"]:>7.1f}x{rate["raw"]:>8,.0f} /s{rate["ours"] / rate["raw"]:>7.1f}x'
                  f'{rate["msg"]:>16,.0f} /s')
            sys.stdout.flush()
    print('values equal between the two readers for every bag')
    return 0


if __name__ == '__main__':
    sys.exit(main())
