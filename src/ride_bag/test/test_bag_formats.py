"""Every bag format a ROS user has, read against an independent writer and reader (rosbags):
rosbag2 sqlite3 bags (plain, zstd per message and per file, split in two files, older schemas,
without metadata.yaml, bare files, rows only in the write-ahead log) and ROS 1 bags
(uncompressed, bz2 and lz4 chunks, unindexed), written by rosbags' writers from known
sequences; two real bags nobody here wrote (rosbag2's split test bag, a wheeled robot's ROS 1
bag); and the one-line answer for files that are no bag."""

from __future__ import annotations

import json
from pathlib import Path
import shutil
import sqlite3
import struct

from bag_formats import (
    IMU_TOPIC,
    JOINTS,
    JS_TOPIC,
    ODOM_TOPIC,
    cli,
    drive,
    rosbags_counts,
    write_ros1,
    write_split_sqlite,
    write_sqlite,
)
import numpy as np
import pytest
from rclpy.serialization import deserialize_message

from ride_bag import BagReader, CorruptBagError, NotABagError, UnsupportedBagError
from ridecomfort_ros.messages import decoder

FIXTURES = Path(__file__).parent / 'fixtures'
WBAG = FIXTURES / 'rosbag2_wbag'
ROS1_REAL = FIXTURES / 'robot_localization_test2' / 'test2.bag'
D = drive()

FORMATS = {   # name -> (storage, compression mode, compression format)
    'ros1': ('ros1', 'none', ''), 'ros1_bz2': ('ros1', 'chunk', 'bz2'), 'ros1_lz4': ('ros1', 'chunk', 'lz4'),
    'sqlite3': ('sqlite3', 'none', ''), 'sqlite3_message': ('sqlite3', 'message', 'zstd'),
    'sqlite3_file': ('sqlite3', 'file', 'zstd'), 'split': ('sqlite3', 'none', ''),
    'split_message': ('sqlite3', 'message', 'zstd'), 'split_file': ('sqlite3', 'file', 'zstd'),
}


@pytest.fixture(scope='module')
def bags(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp('formats')
    out = {}
    for comp in (None, 'bz2', 'lz4'):
        name = 'ros1' + (f'_{comp}' if comp else '')
        out[name] = write_ros1(d / f'{name}.bag', D, comp, chunk_bytes=16384)
    for comp in (None, 'message', 'file'):
        suffix = f'_{comp}' if comp else ''
        out['sqlite3' + suffix] = write_sqlite(d / f'sqlite3{suffix}', D, comp)
        out['split' + suffix] = write_split_sqlite(d / f'split{suffix}', D, comp)
    return out


def assert_drive(r: BagReader, d=D, n_imu: int | None = None):
    """The Imu, JointState and Odometry topics equal the written values exactly."""
    imu = r.read_imu(IMU_TOPIC, covariances=True)
    n = d.imu_log.size if n_imu is None else n_imu
    assert len(imu) == n and imu.frame_ids == ['seat_imu_link'] and imu.slow_path_count == 0
    np.testing.assert_array_equal(imu.log_time_ns, d.imu_log[:n])
    np.testing.assert_array_equal(imu.publish_time_ns, d.imu_log[:n])     # no send time: the receive time
    np.testing.assert_array_equal(imu.stamp_ns, d.imu_stamp[:n])
    np.testing.assert_array_equal(imu.linear_acceleration, d.acc[:n])
    np.testing.assert_array_equal(imu.angular_velocity, d.gyro[:n])
    np.testing.assert_array_equal(imu.orientation, d.quat[:n])
    np.testing.assert_array_equal(imu.linear_acceleration_covariance, np.full((n, 9), 0.01))
    js = r.read_joint_state(JS_TOPIC)
    assert js.names == JOINTS and len(js) == d.js_log.size and js.slow_path_count == 0
    np.testing.assert_array_equal(js.log_time_ns, d.js_log)
    np.testing.assert_array_equal(js.stamp_ns, d.js_log - 50_000)
    for name in ('position', 'velocity', 'effort'):
        np.testing.assert_array_equal(getattr(js, name), getattr(d, f'js_{name}'))
    odom = r.read_odometry(ODOM_TOPIC)
    assert (odom.frame_ids, odom.child_frame_ids, odom.slow_path_count) == (['odom'], ['base_link'], 0)
    np.testing.assert_array_equal(odom.stamp_ns, d.odom_log - 70_000)
    np.testing.assert_array_equal(odom.linear, d.odom_linear)
    np.testing.assert_array_equal(odom.angular, d.odom_angular)
    np.testing.assert_array_equal(odom.position, d.odom_position)
    np.testing.assert_array_equal(odom.orientation, np.tile([0.0, 0.0, 0.0, 1.0], (len(odom), 1)))
    speed = r.read_speed()
    assert speed.topic == ODOM_TOPIC and speed.source == 'nav_msgs/msg/Odometry twist.twist.linear.x'
    np.testing.assert_array_equal(speed.speed, d.odom_linear[:, 0])
    np.testing.assert_array_equal(speed.t_ns, d.odom_log - 70_000)


@pytest.mark.parametrize('name', list(FORMATS))
def test_reads_exactly_what_rosbags_wrote(bags, name):
    path = bags[name]
    storage, mode, fmt = FORMATS[name]
    with BagReader(path) as r:
        assert r.verify() == [] and r.complete, r.problems
        assert r.storage == storage and r.compression == {'mode': mode, 'format': fmt}
        assert not r.unknown_types and not r.decode_errors
        assert_drive(r)
        # counts and spans per topic as rosbags reads them
        theirs = rosbags_counts(path)
        assert {t.name: (t.message_count, t.first_ns, t.last_ns) for t in r.topics.values()} == theirs
        assert r.message_count == D.message_count and (r.start_ns, r.end_ns) == (D.start_ns, D.end_ns)
        assert {t.name: t.type for t in r.topics.values()} == {
            IMU_TOPIC: 'sensor_msgs/msg/Imu', JS_TOPIC: 'sensor_msgs/msg/JointState',
            ODOM_TOPIC: 'nav_msgs/msg/Odometry'}
        # the generic path: CDR in log-time order across files, decoded by rclpy
        msgs = list(r.messages(decode=decoder))
        assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
        assert len(msgs) == D.message_count and all(m.msg is not None for m in msgs)
        imu = [m.msg for m in msgs if m.topic == IMU_TOPIC]
        np.testing.assert_array_equal([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
                                       for m in imu], D.acc)
        assert [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in imu] == D.imu_stamp.tolist()
        window = list(r.messages(JS_TOPIC, start_ns=int(D.js_log[5]), end_ns=int(D.js_log[9]), decode=decoder))
        assert [m.log_time_ns for m in window] == D.js_log[5:10].tolist()
        raw = r.read_raw(ODOM_TOPIC)
        assert len(raw) == D.odom_log.size
        assert deserialize_message(raw[3], __import__('nav_msgs.msg', fromlist=['Odometry']).Odometry
                                   ).twist.twist.linear.x == D.odom_linear[3, 0]
    status, out, err = cli('bag', 'info', path, '--json')
    assert status == 0, err
    info = json.loads(out)
    assert info['storage'] == storage and info['compression'] == {'mode': mode, 'format': fmt}
    assert info['message_count'] == D.message_count
    assert info['duration_s'] == pytest.approx((D.end_ns - D.start_ns) / 1e9, abs=1e-9)
    status, out, _ = cli('bag', 'info', path)
    assert f'Storage:    {storage} (' in out


def test_split_sqlite_bag_joins_files_by_topic_name(bags):
    path = bags['split']
    files = sorted(path.glob('*.db3'))
    ids = [dict(sqlite3.connect(f).execute('SELECT name, id FROM topics')) for f in files]
    assert ids[0] != ids[1] and set(ids[0]) == set(ids[1])    # the same topics under other ids
    with BagReader(path) as r:
        assert [p.name for p in r.files] == [f.name for f in files]
        assert r.kind == 'directory' and r.info()['format'].startswith('rosbag2 sqlite3, schema 4')


def test_unindexed_ros1_bag_keeps_every_written_chunk(tmp_path):
    """A ROS 1 recording killed before its index was written (``x.bag.active``)."""
    path = write_ros1(tmp_path / 'drive.bag.active', D, 'lz4', chunk_bytes=8192, finish=False)
    with BagReader(path) as r:
        assert not r.complete and any('without an index' in p for p in r.problems)
        n = r.topics[IMU_TOPIC].message_count
        assert 0 < n < D.imu_log.size                # the open chunk was never written
        assert_drive_prefix(r, n)
    status, out, err = cli('bag', 'info', path)
    assert status == 0 and 'incomplete' in out and 'Problem:' in out, err


def assert_drive_prefix(r, n):
    imu = r.read_imu(IMU_TOPIC)
    np.testing.assert_array_equal(imu.linear_acceleration, D.acc[:n])
    np.testing.assert_array_equal(imu.log_time_ns, D.imu_log[:n])


def test_truncated_ros1_bag_keeps_complete_chunks(bags, tmp_path):
    data = bags['ros1_bz2'].read_bytes()
    cut = tmp_path / 'cut.bag'
    cut.write_bytes(data[:len(data) * 2 // 3])
    with BagReader(cut) as r:
        assert not r.complete and r.problems
        n = r.topics[IMU_TOPIC].message_count
        assert 0 < n < D.imu_log.size
        assert_drive_prefix(r, n)


def test_ros1_connections_latching_and_type_names(tmp_path):
    path = write_ros1(tmp_path / 'latched.bag', D.part(D.start_ns, int(D.imu_log[50])), latched_static=True)
    with BagReader(path) as r:
        t = r.topics['/vehicle/static_tire_load']
        assert t.type == 'sensor_msgs/msg/JointState'
        assert [o['durability'] for o in t.offered_qos_profiles] == ['transient_local']
        assert r.topics[IMU_TOPIC].offered_qos_profiles == []
        (m,) = list(r.messages('/vehicle/static_tire_load', decode=decoder))
        assert list(m.msg.effort) == [2500.0, 2600.0] and list(m.msg.name) == ['front_tire', 'rear_tire']
        assert r.speed_topics() == [ODOM_TOPIC]


def _older_schema(src: Path, dst: Path, version: int, dashing_names: bool = False) -> Path:
    """A copy of a rosbags-written sqlite3 bag changed to rosbag2's schema ``version`` (1: no
    qos column, 2: + offered_qos_profiles, 3: + schema and metadata tables) and without its
    metadata.yaml, as a distribution of that era wrote it."""
    dst.mkdir()
    db3 = dst / f'{dst.name}_0.db3'
    shutil.copyfile(next(src.glob('*.db3')), db3)
    db = sqlite3.connect(db3)
    db.execute('DROP TABLE message_definitions')
    db.execute('ALTER TABLE topics DROP COLUMN type_description_hash')
    if version < 3:
        db.execute('DROP TABLE schema')
        db.execute('DROP TABLE metadata')
    else:
        db.execute('UPDATE schema SET schema_version = 3, ros_distro = ?', ('humble',))
        db.execute('DELETE FROM metadata')
    if version < 2:
        db.execute('ALTER TABLE topics DROP COLUMN offered_qos_profiles')
    if dashing_names:
        db.execute("UPDATE topics SET type = replace(type, '/msg/', '/')")
    db.commit()
    db.close()
    return dst


@pytest.mark.parametrize('version', [1, 2, 3])
def test_older_sqlite_schemas_without_metadata_yaml(bags, tmp_path, version):
    path = _older_schema(bags['sqlite3'], tmp_path / f'v{version}', version, dashing_names=version == 1)
    with BagReader(path) as r:
        assert r.kind == 'directory without metadata.yaml'
        assert r.problems == [f'{path}: no metadata.yaml (recording did not finish?); reading the bag files '
                              f'directly']
        assert f'schema {version}' in r.info()['format']
        assert r.ros_distro == ('humble' if version == 3 else '')
        assert_drive(r)


@pytest.mark.parametrize('version', [1, 2, 3, 4, 5])
def test_early_metadata_yaml_versions_with_sqlite3(bags, tmp_path, version):
    """metadata.yaml as Dashing to Humble wrote it (no QoS before 4, no compression keys before
    3, no files list before 5) beside the matching database."""
    path = _older_schema(bags['sqlite3'], tmp_path / f'm{version}', 1 if version < 4 else 2)
    topics = '\n'.join(f"""    - topic_metadata:
        name: {name}
        type: {type_name}
        serialization_format: cdr{chr(10) + '        offered_qos_profiles: ""' if version >= 4 else ''}
      message_count: {n}""" for name, type_name, n in (
        (IMU_TOPIC, 'sensor_msgs/msg/Imu', D.imu_log.size), (JS_TOPIC, 'sensor_msgs/msg/JointState', D.js_log.size),
        (ODOM_TOPIC, 'nav_msgs/msg/Odometry', D.odom_log.size)))
    (path / 'metadata.yaml').write_text(f"""rosbag2_bagfile_information:
  version: {version}
  storage_identifier: sqlite3
  relative_file_paths:
    - {path.name}_0.db3
  duration:
    nanoseconds: {D.end_ns - D.start_ns}
  starting_time:
    nanoseconds_since_epoch: {D.start_ns}
  message_count: {D.message_count}
  topics_with_message_count:
{topics}
""" + ('  compression_format: ""\n  compression_mode: ""\n' if version >= 3 else ''))
    with BagReader(path) as r:
        assert r.kind == 'directory' and r.metadata.version == version
        assert r.complete and not r.problems, r.problems
        assert_drive(r)


def test_bare_db3_and_compressed_files(bags, tmp_path):
    bare = next(bags['sqlite3'].glob('*.db3'))
    zstd = next(bags['sqlite3_file'].glob('*.zstd'))
    renamed = tmp_path / 'recording.bin'
    shutil.copyfile(zstd, renamed)                    # the name says nothing: the magic does
    for path, mode in ((bare, 'none'), (zstd, 'file'), (renamed, 'file'),
                       (next(bags['sqlite3_message'].glob('*.db3')), 'message')):
        with BagReader(path) as r:
            assert r.kind == 'file' and r.storage == 'sqlite3' and r.compression['mode'] == mode
            assert not r.problems
            assert_drive(r)


def test_rows_only_in_the_write_ahead_log_are_read(bags, tmp_path):
    """A WAL-mode recording killed before a checkpoint: its last rows live only in -wal."""
    db3 = tmp_path / 'wal_0.db3'
    shutil.copyfile(next(bags['sqlite3'].glob('*.db3')), db3)
    writer = sqlite3.connect(db3)
    writer.execute('PRAGMA journal_mode=WAL')
    writer.execute('PRAGMA wal_autocheckpoint=0')
    imu_id = writer.execute('SELECT id FROM topics WHERE name = ?', (IMU_TOPIC,)).fetchone()[0]
    last = writer.execute('SELECT timestamp, data FROM messages WHERE topic_id = ? ORDER BY timestamp DESC',
                          (imu_id,)).fetchone()
    writer.executemany('INSERT INTO messages (topic_id, timestamp, data) VALUES (?, ?, ?)',
                       [(imu_id, last[0] + k * 5_000_000, last[1]) for k in range(1, 101)])
    writer.commit()
    try:
        assert (tmp_path / 'wal_0.db3-wal').stat().st_size > 0
        with BagReader(db3) as r:
            assert r.topics[IMU_TOPIC].message_count == D.imu_log.size + 100
            assert len(r.read_imu(IMU_TOPIC)) == D.imu_log.size + 100
    finally:
        writer.close()


def test_real_rosbag2_split_bag():
    """rosbag2's own split test bag: topic ids reordered between files, a wrong starting time
    in metadata.yaml."""
    theirs = rosbags_counts(WBAG)
    with BagReader(WBAG) as r:
        assert r.storage == 'sqlite3' and len(r.files) == 5 and r.info()['format'].startswith(
            'rosbag2 sqlite3, schema 2 (Foxy/Galactic)')
        assert {t.name: (t.message_count, t.first_ns, t.last_ns) for t in r.topics.values()} == theirs
        assert r.message_count == 6074 == sum(v[0] for v in theirs.values())
        assert r.problems == [f'{WBAG}: metadata.yaml says the bag starts at 2623 ns, its first message '
                              f'is at 1000 ns (the files are used)']
        ours = [(m.topic, m.log_time_ns, m.msg.data) for m in r.messages(decode=decoder)]
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    with AnyReader([WBAG], default_typestore=get_typestore(Stores.ROS2_FOXY)) as rb:
        ref = [(c.topic, t, rb.deserialize(raw, c.msgtype).data) for c, t, raw in rb.messages()]
    assert sorted(ours) == sorted(ref) and [t for _, t, _ in ours] == sorted(t for _, t, _ in ref)


def test_real_ros1_bag_of_a_wheeled_robot():
    from rosbags.rosbag1 import Reader
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS1_NOETIC)
    ref: dict[str, list] = {}
    with Reader(ROS1_REAL) as rb:
        duration_ns = rb.duration
        for c, t, raw in rb.messages():
            ref.setdefault(c.topic, []).append((t, store.deserialize_ros1(raw, c.msgtype)))
    imu_ref, odom_ref = ref['/imu/data'], ref['/jackal_velocity_controller/odom']
    with BagReader(ROS1_REAL) as r:
        assert r.complete and r.storage == 'ros1' and r.compression == {'mode': 'chunk', 'format': 'bz2'}
        assert r.duration_ns + 1 == duration_ns          # rosbags' duration counts the last nanosecond
        assert {n: t.message_count for n, t in r.topics.items()} == {k: len(v) for k, v in ref.items()}
        imu = r.read_imu('/imu/data', covariances=True)
        np.testing.assert_array_equal(imu.log_time_ns, [t for t, _ in imu_ref])
        np.testing.assert_array_equal(imu.stamp_ns, [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                                                     for _, m in imu_ref])
        for field in ('linear_acceleration', 'angular_velocity'):
            np.testing.assert_array_equal(getattr(imu, field), [[getattr(m, field).x, getattr(m, field).y,
                                                                 getattr(m, field).z] for _, m in imu_ref])
        np.testing.assert_array_equal(imu.orientation_covariance, [m.orientation_covariance for _, m in imu_ref])
        speed = r.read_speed()
        assert speed.topic == '/jackal_velocity_controller/odom'
        np.testing.assert_array_equal(speed.speed, [m.twist.twist.linear.x for _, m in odom_ref])
    status, out, err = cli('bag', 'analyze', ROS1_REAL, '--json')
    assert status == 0, err
    result = json.loads(out)
    assert result['imu_topic'] == '/imu/data' and result['samples'] == len(imu_ref)


def _ros1_header(fields: dict) -> bytes:
    body = b''.join(struct.pack('<I', len(k) + 1 + len(v)) + k.encode() + b'=' + v for k, v in fields.items())
    return struct.pack('<I', len(body)) + body


@pytest.mark.parametrize('make, fragments', [
    (lambda p: p.write_text('time_s,ax,ay,az\n0.00,0.1,0.2,9.8\n0.01,0.1,0.2,9.8\n'),
     ['a CSV file (4 columns: time_s, ax, ay, az', 'ridecomfort evaluate']),
    (lambda p: p.write_bytes(__import__('zstandard').ZstdCompressor().compress(b'hello world\n' * 50)),
     ['a zstd-compressed file holding a text file']),
    (lambda p: p.write_bytes(__import__('bz2').compress(b'#ROSBAG V2.0\n' + b'x' * 100)),
     ['a bz2-compressed file', 'bunzip2']),
    (lambda p: p.write_bytes(__import__('gzip').compress(b'data')), ['a gzip-compressed file']),
    (lambda p: p.write_bytes(b'PK\x03\x04' + b'\0' * 60), ['a zip archive']),
    (lambda p: p.write_bytes(b''), ['an empty file']),
    (lambda p: p.write_bytes(b'#ROSBAG V1.2\n' + b'\0' * 64), ['ROS 1 bag of format 1.2', 'rosbag fix']),
    (lambda p: p.write_bytes(b'\x89HDF\r\n\x1a\n' + b'\0' * 64), ['an HDF5 file']),
    (lambda p: p.write_bytes(bytes(range(256)) * 4), ['a binary file of unknown format']),
    (lambda p: (sqlite3.connect(p).execute('CREATE TABLE samples(t REAL, a REAL)'), None)[1],
     ["an SQLite database without rosbag2's topics and messages tables (tables: samples)"]),
    (lambda p: p.write_bytes(b'#ROSBAG V2.0\n' + _ros1_header({'op': b'\x03', 'index_pos': bytes(8),
                                                               'conn_count': bytes(4), 'chunk_count': bytes(4),
                                                               'encryptor': b'rosbag/AesCbcEncryptor'})
                             + struct.pack('<I', 0)), ['an encrypted ROS 1 bag', 'rosbag decrypt']),
])
@pytest.mark.parametrize('verb', ['info', 'analyze'])
def test_a_file_that_is_no_bag_gets_one_line(tmp_path, make, fragments, verb):
    path = tmp_path / 'input.bag'
    make(path)
    status, out, err = cli('bag', verb, path)
    assert status == 2 and out == '' and err.count('\n') == 1 and 'Traceback' not in err, err
    for f in fragments:
        assert f in err, err


def test_errors_name_the_format_and_the_suffix(tmp_path):
    csv = tmp_path / 'log.mcap'
    csv.write_text('t,z\n0,1\n1,2\n')
    with pytest.raises(NotABagError, match='log.mcap: not an MCAP file: a CSV file'):
        BagReader(csv)
    db3 = tmp_path / 'x.db3'
    db3.write_bytes(b'#ROSBAG V2.0\n')
    with pytest.raises(CorruptBagError, match='ROS 1 bag'):        # sniffed, not taken by its name
        BagReader(db3)
    meta = tmp_path / 'other'
    meta.mkdir()
    (meta / 'metadata.yaml').write_text('rosbag2_bagfile_information: {version: 9, storage_identifier: '
                                        'my_plugin, relative_file_paths: [a.x]}')
    with pytest.raises(UnsupportedBagError, match='storage "my_plugin" is not supported'):
        BagReader(meta)
    mixed = tmp_path / 'mixed'
    mixed.mkdir()
    shutil.copyfile(ROS1_REAL, mixed / 'a_0.bag')
    shutil.copytree(WBAG, tmp_path / 'w')
    shutil.copyfile(tmp_path / 'w' / 'wbag_0.db3', mixed / 'a_1.db3')
    with pytest.raises(NotABagError, match=r'several storages \(ros1, sqlite3\)'):
        BagReader(mixed)
