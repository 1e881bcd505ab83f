"""BagReader on bags written by an independent writer (rosbags, standing in for
``ros2 bag record``), on damaged and unfinished bags, and the vectorised Imu path checked
against deserialize_message."""

from __future__ import annotations

import shutil
import struct
import subprocess
import sys

from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from test_bag_format import rosbags_store, sample_messages, write_samples
import yaml

from ride_bag import BagReader, BagWriter, CorruptBagError, NotABagError, TopicNotFoundError, qos
from ridecomfort_ros import messages
from ridecomfort_ros.messages import decoder, write_message

T0 = 1_700_000_000_000_000_000


# -- bags written by rosbags ---------------------------------------------------------------------

def _rosbags_bag(path, version=9, compression=None):
    """A rosbag2 bag written by rosbags' Writer from the suite's sample messages."""
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    store = rosbags_store()
    inf = QosTime(9223372036, 854775807)
    offer = Qos(QosHistory.UNKNOWN, 0, QosReliability.RELIABLE, QosDurability.VOLATILE, inf, inf,
                QosLiveliness.AUTOMATIC, inf, False)
    samples = sample_messages()
    flat = sorted(((log, topic, msg) for topic, (_, items) in samples.items()
                   for log, msg in items), key=lambda x: x[0])
    w = Writer(path, version=version, storage_plugin=StoragePlugin.MCAP)
    if compression is not None:
        from rosbags.rosbag2 import CompressionFormat
        w.set_compression(compression, CompressionFormat.ZSTD)
    with w:
        conns = {topic: w.add_connection(topic, type_name, typestore=store,
                                         offered_qos_profiles=[offer])
                 for topic, (type_name, _) in samples.items()}
        for log, topic, msg in flat:
            w.write(conns[topic], log, messages.serialize(msg))
    return samples, flat


@pytest.mark.parametrize('version', [9, 8])
def test_reads_rosbags_written_bag(tmp_path, version):
    path = tmp_path / f'rb{version}'
    samples, flat = _rosbags_bag(path, version)
    for target in (path, path / f'rb{version}.mcap'):
        with BagReader(target) as r:
            assert r.complete and not r.problems and not r.unknown_types
            assert {t.name: (t.type, t.message_count) for t in r.topics.values()} == \
                {t: (v[0], len(v[1])) for t, v in samples.items()}
            assert r.message_count == len(flat)
            assert (r.start_ns, r.end_ns) == (flat[0][0], flat[-1][0])
            imu = r.topics['/vehicle/seat/imu']
            assert imu.offered_qos_profiles == [qos.default_offer()]
            assert imu.first_ns == samples['/vehicle/seat/imu'][1][0][0]
            got = list(r.messages(decode=decoder))
            assert len(got) == len(flat)
            for m, (log, topic, msg) in zip(got, flat):
                assert (m.topic, m.log_time_ns) == (topic, log)
                assert m.msg == msg
    with BagReader(path) as r:
        assert r.kind == 'directory' and r.ros_distro == 'rosbags'
        assert r.metadata.version == version


def test_reads_rosbags_zstd_storage_compression(tmp_path):
    from rosbags.rosbag2 import CompressionMode
    path = tmp_path / 'rbz'
    _, flat = _rosbags_bag(path, compression=CompressionMode.STORAGE)
    with open(path / 'rbz.mcap', 'rb') as f:
        assert {c.compression for c in make_reader(f).get_summary().chunk_indexes} == {'zstd'}
    with BagReader(path) as r:
        assert [m.msg for m in r.messages(decode=decoder)] == [x[2] for x in flat]


def test_reads_rosbag2_file_compression(tmp_path):
    """rosbag2 FILE compression (.mcap.zstd) is decompressed to a temporary file."""
    from rosbags.rosbag2 import CompressionMode
    path = tmp_path / 'rbf'
    _, flat = _rosbags_bag(path, compression=CompressionMode.FILE)
    assert (path / 'rbf.mcap.zstd').is_file()
    with BagReader(path) as r:
        assert r.message_count == len(flat)
        assert sum(1 for _ in r.messages()) == len(flat)


# -- the Imu fast path ---------------------------------------------------------------------------

def _imu_bag(path, n=400, chunk_size=8192, frames=('seat_imu', '', 'a', 'abcdefg', 'abcdefgh')):
    from sensor_msgs.msg import Imu
    rng = np.random.default_rng(3)
    msgs = []
    with BagWriter(path, chunk_size=chunk_size) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        w.add_topic('/vehicle/state', 'sensor_msgs/msg/JointState')
        from sensor_msgs.msg import JointState
        for i in range(n):
            m = Imu()
            m.header.stamp.sec, m.header.stamp.nanosec = 100 + i // 1000, (i % 1000) * 1_000_000
            m.header.frame_id = frames[(i // 50) % len(frames)]
            for f in ('orientation', 'angular_velocity', 'linear_acceleration'):
                v = rng.normal(size=4)
                obj = getattr(m, f)
                obj.x, obj.y, obj.z = v[:3]
                if f == 'orientation':
                    obj.w = v[3]
            for f in ('orientation_covariance', 'angular_velocity_covariance',
                      'linear_acceleration_covariance'):
                setattr(m, f, rng.normal(size=9).tolist())
            msgs.append(m)
            write_message(w, '/vehicle/seat/imu', m, T0 + i * 1_000_000, T0 + i * 1_000_000 - 7)
            if i % 10 == 0:
                write_message(w, '/vehicle/state', JointState(name=['a'], position=[1.0 * i]),
                                T0 + i * 1_000_000 + 1)
    return msgs


def test_read_imu_equals_deserialize_message(tmp_path):
    path = tmp_path / 'imu'
    msgs = _imu_bag(path)
    with BagReader(path) as r:
        s = r.read_imu('/vehicle/seat/imu', covariances=True)
        ref = [m.msg for m in r.messages('/vehicle/seat/imu', decode=decoder)]
        raw = r.read_raw('/vehicle/seat/imu')
    assert len(s) == len(msgs) == len(ref) == len(raw) and s.slow_path_count == 0
    assert ref == msgs
    np.testing.assert_array_equal(s.log_time_ns, T0 + np.arange(len(msgs)) * 1_000_000)
    np.testing.assert_array_equal(s.publish_time_ns, s.log_time_ns - 7)
    for i, m in enumerate(msgs):
        assert deserialize_message(raw[i], type(m)) == m
        assert s.stamp_ns[i] == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        q, w, a = m.orientation, m.angular_velocity, m.linear_acceleration
        assert tuple(s.orientation[i]) == (q.x, q.y, q.z, q.w)
        assert tuple(s.angular_velocity[i]) == (w.x, w.y, w.z)
        assert tuple(s.linear_acceleration[i]) == (a.x, a.y, a.z)
        for f in ('orientation_covariance', 'angular_velocity_covariance',
                  'linear_acceleration_covariance'):
            np.testing.assert_array_equal(getattr(s, f)[i], np.asarray(getattr(m, f)))
    assert s.frame_ids == sorted({'seat_imu', '', 'a', 'abcdefg', 'abcdefgh'})


def test_read_imu_slow_path_for_big_endian_cdr(tmp_path):
    """A big-endian message (rosbags writes it) decodes on the vectorised path as well."""
    from sensor_msgs.msg import Imu
    store = rosbags_store()
    m = Imu()
    m.header.frame_id = 'be'
    m.linear_acceleration.z = 9.81
    m.header.stamp.sec = 5
    le = messages.serialize(m)
    be = bytes(store.serialize_cdr(store.deserialize_cdr(le, 'sensor_msgs/msg/Imu'),
                                   'sensor_msgs/msg/Imu', little_endian=False))
    assert be[:2] == b'\x00\x00'
    path = tmp_path / 'be'
    with BagWriter(path) as w:
        w.add_topic('/imu', 'sensor_msgs/msg/Imu')
        w.write('/imu', le, 1)
        w.write('/imu', be, 2)
    with BagReader(path) as r:
        s = r.read_imu('/imu')
    assert s.slow_path_count == 1
    np.testing.assert_array_equal(s.linear_acceleration[:, 2], [9.81, 9.81])
    np.testing.assert_array_equal(s.stamp_ns, [5 * 10**9] * 2)
    assert s.frame_ids == ['be']


def test_log_time_order_across_chunks_and_files(tmp_path):
    """Messages written out of time order come out sorted (MCAP file order is not time order)."""
    from std_msgs.msg import String
    path = tmp_path / 'order'
    rng = np.random.default_rng(1)
    times = rng.permutation(3000) * 1000 + T0
    with BagWriter(path, chunk_size=2048, max_bag_size=20_000) as w:
        w.add_topic('/a', 'std_msgs/msg/String')
        w.add_topic('/b', 'std_msgs/msg/String')
        for i, t in enumerate(times):
            write_message(w, '/a' if i % 3 else '/b', String(data=str(int(t))), int(t))
    with BagReader(path) as r:
        assert len(r.files) > 3
        got = [m.log_time_ns for m in r.messages()]
        assert got == sorted(times.tolist())
        assert all(int(m.msg.data) == m.log_time_ns for m in r.messages('/b', decode=decoder))
        assert r.topics['/b'].message_count == 1000
        assert [m.log_time_ns for m in r.messages(['/a'], start_ns=T0 + 10_000, end_ns=T0 + 20_000)] \
            == [t for t in range(T0 + 10_000, T0 + 20_001, 1000) if (t - T0) // 1000 in
                {int((x - T0) // 1000) for i, x in enumerate(times) if i % 3}]
        raw = r.read_raw('/a')
        assert np.all(np.diff(raw.log_time_ns) > 0)
    with pytest.raises(TopicNotFoundError, match='not in the bag'):
        BagReader(path).read_raw('/missing')


# -- unfinished and damaged bags -----------------------------------------------------------------

def _chunk_table(mcap_path):
    """(chunk end offset, cumulative message count) from the summary of a finished file."""
    with open(mcap_path, 'rb') as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        out, total = [], 0
        for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            f.seek(ci.chunk_start_offset)
            n = 0
            for off in ci.message_index_offsets.values():
                f.seek(off)
                op, length = struct.unpack('<BQ', f.read(9))
                cid, nbytes = struct.unpack('<HI', f.read(6))
                n += nbytes // 16
            total += n
            out.append((ci.chunk_start_offset + ci.chunk_length, total))
    return out


def test_crashed_directory_without_metadata(tmp_path):
    src = tmp_path / 'src'
    samples = sample_messages()
    with BagWriter(src, chunk_size=4096) as w:
        flat = write_samples(w, samples)
    crashed = tmp_path / 'crashed'
    shutil.copytree(src, crashed)
    (crashed / 'metadata.yaml').unlink()
    with BagReader(crashed) as r:
        assert r.kind == 'directory without metadata.yaml' and not r.complete
        assert 'no metadata.yaml' in r.problems[0]
        assert [m.msg for m in r.messages(decode=decoder)] == [x[2] for x in flat]
        assert r.ros_distro == 'jazzy'    # from the last rosbag2 record in the file


def test_truncated_file_keeps_every_complete_chunk(tmp_path):
    path = tmp_path / 'trunc'
    msgs = _imu_bag(path, n=600, chunk_size=6000)
    f = path / 'trunc_0.mcap'
    data = f.read_bytes()
    table = _chunk_table(f)
    assert len(table) > 10
    cuts = sorted({len(data) - 1, len(data) - 40, table[-1][0] + 3, table[len(table) // 2][0],
                   table[len(table) // 2][0] + 20, table[3][0] - 5, 200})
    for cut in cuts:
        part = tmp_path / f'cut_{cut}.mcap'
        part.write_bytes(data[:cut])
        expected = max([n for end, n in table if end <= cut], default=0)
        with BagReader(part) as r:
            assert not r.complete and r.problems, cut
            assert all('\n' not in p for p in r.problems)
            got = list(r.messages(decode=decoder))
            imu = [m for m in got if m.topic == '/vehicle/seat/imu']
            assert len(got) == r.message_count, cut
            if cut < len(data) - 100:   # the cut at the very end only loses the summary
                assert len(got) == expected, cut
            else:
                assert len(got) == table[-1][1]
            assert [m.msg for m in imu] == msgs[:len(imu)]
            if expected:
                assert len(r.read_imu('/vehicle/seat/imu')) == len(imu)
            else:   # nothing complete: the channels were in the lost chunk too
                assert r.topics == {} and r.message_count == 0
    # rosbags refuses the unfinished file, as the notes say
    from rosbags.rosbag2 import Reader
    with pytest.raises(Exception, match='magic'):
        with Reader(tmp_path / f'cut_{cuts[-1]}.mcap'):
            pass


def test_unknown_type_is_reported_and_others_read(tmp_path):
    path = tmp_path / 'unknown'
    samples = sample_messages(n_imu=20)
    custom_def = 'float64 stiffness\nstring label\n'
    with BagWriter(path) as w:
        w.add_topic('/vehicle/custom', 'ride_private_msgs/msg/Tuning',
                    definition=('ros2msg', custom_def), type_hash='')
        flat = write_samples(w, {k: samples[k] for k in ('/vehicle/seat/imu', '/vehicle/state')})
        payload = b'\x00\x01\x00\x00' + struct.pack('<d', 1.5) + struct.pack('<I', 2) + b'x\x00'
        for i in range(5):
            w.write('/vehicle/custom', payload, T0 + i)
    with BagReader(path) as r:
        assert r.unknown_types == {'ride_private_msgs/msg/Tuning': ['/vehicle/custom']}
        assert r.topics['/vehicle/custom'].definition == custom_def
        got = list(r.messages(decode=decoder))
        custom = [m for m in got if m.topic == '/vehicle/custom']
        assert len(custom) == 5 and all(m.msg is None and m.data == payload for m in custom)
        assert [m.msg for m in got if m.topic != '/vehicle/custom'] == [x[2] for x in flat]
        assert len(r.read_imu('/vehicle/seat/imu')) == 20
        assert r.info()['unknown_types'] == {'ride_private_msgs/msg/Tuning': ['/vehicle/custom']}


def test_decode_failure_is_reported_per_topic(tmp_path):
    path = tmp_path / 'baddata'
    with BagWriter(path) as w:
        w.add_topic('/vehicle/state', 'sensor_msgs/msg/JointState')
        w.add_topic('/suspension_optimizer/progress', 'std_msgs/msg/String')
        w.write('/vehicle/state', b'\x00\x01\x00\x00\xff\xff', T0)
        write_message(w, '/suspension_optimizer/progress',
                        __import__('std_msgs.msg').msg.String(data='ok'), T0 + 1)
    with BagReader(path) as r:
        got = list(r.messages(decode=decoder))
        assert got[0].msg is None and got[1].msg.data == 'ok'
        assert list(r.decode_errors) == ['/vehicle/state']
        assert '\n' not in r.decode_errors['/vehicle/state']


@pytest.mark.parametrize('compression', ['', 'zstd'])
def test_corrupt_chunk_is_reported_and_the_rest_read(tmp_path, compression):
    path = tmp_path / f'corrupt{compression}'
    msgs = _imu_bag(path, n=300, chunk_size=5000, frames=('seat',))
    f = path / f'{path.name}_0.mcap'
    with open(f, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    victim = chunks[len(chunks) // 2]
    data = bytearray(f.read_bytes())
    mid = victim.chunk_start_offset + victim.chunk_length // 2
    data[mid:mid + 16] = bytes(16)
    data[mid + 1] ^= 0xFF
    f.write_bytes(bytes(data))
    with BagReader(path) as r:
        got = [m.msg for m in r.messages('/vehicle/seat/imu', decode=decoder)]
        assert len(r.problems) == 1 and ('CRC' in r.problems[0] or 'decompress' in r.problems[0])
        assert '\n' not in r.problems[0]
        lost = len(msgs) - len(got)
        assert 0 < lost < len(msgs) / 3
        assert all(m in msgs for m in got)
        assert len(r.read_imu('/vehicle/seat/imu')) == len(got)
    with pytest.raises(CorruptBagError):
        with BagReader(path, strict=True) as r:
            list(r.messages(decode=decoder))


def test_not_a_bag(tmp_path):
    cases = {}
    (tmp_path / 'text.mcap').write_text('hello, this is not a bag\n' * 10)
    cases['text.mcap'] = 'not an MCAP file: a text file'
    (tmp_path / 'empty.mcap').write_bytes(b'')
    cases['empty.mcap'] = 'not an MCAP file'
    (tmp_path / 'plain_dir').mkdir()
    (tmp_path / 'plain_dir' / 'notes.txt').write_text('x')
    cases['plain_dir'] = 'not a bag'
    cases['missing'] = 'no such file'
    for name, text in cases.items():
        with pytest.raises(NotABagError, match=text) as e:
            BagReader(tmp_path / name)
        assert isinstance(e.value, ValueError) and '\n' not in str(e.value)
    (tmp_path / 'old').mkdir()
    (tmp_path / 'old' / 'metadata.yaml').write_text(
        'rosbag2_bagfile_information: {version: 5, storage_identifier: sqlite3, '
        'relative_file_paths: [old_0.db3], topics_with_message_count: []}')
    with pytest.raises(NotABagError, match='lists old_0.db3'):
        BagReader(tmp_path / 'old')


def test_broken_metadata_yaml_falls_back_to_files(tmp_path):
    path = tmp_path / 'brokenmeta'
    samples = sample_messages(n_imu=10)
    with BagWriter(path) as w:
        flat = write_samples(w, samples)
    (path / 'metadata.yaml').write_text('rosbag2_bagfile_information: [unclosed')
    with BagReader(path) as r:
        assert any('metadata.yaml' in p for p in r.problems)
        assert r.message_count == len(flat)


def test_older_metadata_yaml_version(tmp_path):
    """A v5-style metadata.yaml (QoS as a v8 integer string, no hash/distro keys) is read."""
    path = tmp_path / 'v5'
    samples = sample_messages(n_imu=10)
    with BagWriter(path) as w:
        flat = write_samples(w, samples)
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    info['version'] = 5
    for entry in info['topics_with_message_count']:
        tm = entry['topic_metadata']
        tm['offered_qos_profiles'] = ('- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n'
                                      '  deadline: {sec: 0, nsec: 0}\n  lifespan: {sec: 0, nsec: 0}\n'
                                      '  liveliness: 1\n  liveliness_lease_duration: {sec: 0, nsec: 0}\n'
                                      '  avoid_ros_namespace_conventions: false')
        del tm['type_description_hash']
    del info['custom_data'], info['ros_distro']
    (path / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': info}))
    with BagReader(path) as r:
        assert r.metadata.version == 5 and not r.problems
        assert r.message_count == len(flat)
        assert sum(1 for _ in r.messages()) == len(flat)


@pytest.mark.parametrize('layout', ['unchunked', 'no_message_index'])
def test_other_mcap_layouts(tmp_path, layout):
    """rosbag2's ``fastwrite`` preset (no chunks, no message index) and a chunked file without
    message indexes: messages are found by walking the records; also when cut short."""
    from mcap.writer import CompressionType, IndexType, Writer

    from ride_bag import definitions
    samples = sample_messages(n_imu=200)
    flat = sorted(((log, topic, msg) for topic, (_, items) in samples.items()
                   for log, msg in items), key=lambda x: x[0])
    path = tmp_path / f'{layout}.mcap'
    with open(path, 'wb') as f:
        w = Writer(f, chunk_size=4096, compression=CompressionType.NONE,
                   use_chunking=layout != 'unchunked',
                   index_types=IndexType.CHUNK | IndexType.METADATA)
        w.start(profile='ros2', library='test')
        schema_ids, channel_ids = {}, {}
        for topic, (type_name, _) in samples.items():
            if type_name not in schema_ids:
                enc, text = definitions.message_definition(type_name)
                schema_ids[type_name] = w.register_schema(type_name, enc, text.encode())
            channel_ids[topic] = w.register_channel(topic, 'cdr', schema_ids[type_name], {})
        for log, topic, msg in flat:
            w.add_message(channel_ids[topic], log, messages.serialize(msg), log)
        w.finish()
    with BagReader(path) as r:
        assert not r.problems and r.message_count == len(flat)
        assert [m.msg for m in r.messages(decode=decoder)] == [x[2] for x in flat]
        assert len(r.read_imu('/vehicle/seat/imu')) == 200
    data = path.read_bytes()
    cut = tmp_path / f'{layout}_cut.mcap'
    cut.write_bytes(data[:len(data) * 2 // 3])
    with BagReader(cut) as r:
        got = [m.msg for m in r.messages(decode=decoder)]
        assert r.problems and 0 < len(got) < len(flat)
        if layout == 'unchunked':   # every complete record up to the cut
            assert got == [x[2] for x in flat][:len(got)]
        assert all(m in [x[2] for x in flat] for m in got)


JOINT_STATE = 'sensor_msgs/msg/JointState'


def test_read_joint_state_equals_deserialize_message(tmp_path):
    """The vehicle topics: fixed layouts decode vectorised, odd ones through rclpy, same values."""
    from sensor_msgs.msg import JointState
    rng = np.random.default_rng(11)
    names = ['z_body', 'pitch', 'z_seat', 'z_front', 'z_rear']
    msgs = []
    for i in range(300):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = 50, i * 1000
        m.header.frame_id = 'base_link'
        m.name = list(names)
        m.position = rng.normal(size=5).tolist()
        m.velocity = rng.normal(size=5).tolist()
        if i % 100 == 7:       # a different layout now and then
            m.header.frame_id = 'other'
            m.effort = [1.0, 2.0]
            m.name = names[:2] + ['extra']
            m.position, m.velocity = [1.0, 2.0, 3.0], []
        msgs.append(m)
    path = tmp_path / 'js'
    store = rosbags_store()
    with BagWriter(path, chunk_size=4096) as w:
        w.add_topic('/vehicle/state', 'sensor_msgs/msg/JointState')
        for i, m in enumerate(msgs):
            data = messages.serialize(m)
            if i == 150:   # big-endian CDR: a layout of its own
                data = bytes(store.serialize_cdr(store.deserialize_cdr(data, JOINT_STATE),
                                                 JOINT_STATE, little_endian=False))
            w.write('/vehicle/state', data, T0 + i * 5_000_000)
    with BagReader(path) as r:
        s = r.read_joint_state('/vehicle/state')
        with pytest.raises(Exception, match='not sensor_msgs/msg/Imu'):
            r.read_imu('/vehicle/state')
    assert len(s) == 300 and s.names == names + ['extra'] and s.slow_path_count == 1
    np.testing.assert_array_equal(s.log_time_ns, T0 + np.arange(300) * 5_000_000)
    for i, m in enumerate(msgs):
        assert s.stamp_ns[i] == 50 * 10**9 + i * 1000
        for f in ('position', 'velocity', 'effort'):
            expected = np.full(len(s.names), np.nan)
            values = list(getattr(m, f))
            for name, v in zip(m.name, values):
                expected[s.names.index(name)] = v
            np.testing.assert_array_equal(getattr(s, f)[i], expected)
    np.testing.assert_array_equal(s.column('position', 'z_seat')[:7], [m.position[2] for m in msgs[:7]])


def test_read_imu_leaves_out_invalid_messages(tmp_path):
    from sensor_msgs.msg import Imu
    path = tmp_path / 'badimu'
    with BagWriter(path) as w:
        w.add_topic('/imu', 'sensor_msgs/msg/Imu')
        for i in range(3):
            write_message(w, '/imu', Imu(), T0 + i)
        w.write('/imu', b'\x00\x01\x00\x00\x01', T0 + 3)      # not an Imu, last in its chunk
    with BagReader(path) as r:
        s = r.read_imu('/imu')
        assert len(s) == 3 and list(s.log_time_ns) == [T0, T0 + 1, T0 + 2]
        assert '1 messages are not valid' in r.decode_errors['/imu']


def test_trailing_padding_big_endian_and_other_encodings_without_rclpy(tmp_path):
    """What the rclpy fallback served, on the vectorised path: rmw's over-long buffers (trailing
    alignment padding, ``serialize_message`` of a positions-only JointState) and big-endian CDR
    (rosbags writes it) decode to rosbags' values; XCDR2 (``00 07``) and garbage are counted as
    failed and left out. Checked in a process that never loads rclpy."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState
    store = rosbags_store()
    js = JointState(name=['front_suspension', 'rear_suspension'], position=[0.01, -0.02])
    js.header.stamp.sec, js.header.frame_id = 7, 'base_link'
    padded_js = bytes(serialize_message(js))
    exact_js = messages.serialize(js)
    assert len(padded_js) > len(exact_js)
    imu = Imu()
    imu.header.stamp.sec, imu.header.frame_id = 8, 'seat'
    imu.linear_acceleration.z = 9.5
    odom = Odometry()
    odom.header.stamp.nanosec, odom.header.frame_id, odom.child_frame_id = 9, 'odom', 'base_link'
    odom.twist.twist.linear.x = 4.25

    def big(data, type_name):
        return bytes(store.serialize_cdr(store.deserialize_cdr(data, type_name), type_name, little_endian=False))

    def xcdr2(data):
        return b'\x00\x07' + data[2:]

    path = tmp_path / 'variants'
    topics = {'/js': (JOINT_STATE, exact_js), '/imu': ('sensor_msgs/msg/Imu', messages.serialize(imu)),
              '/odom': ('nav_msgs/msg/Odometry', messages.serialize(odom))}
    with BagWriter(path) as w:
        for topic, (type_name, data) in topics.items():
            w.add_topic(topic, type_name)
            variants = [data, data + b'\x00' * 8, big(data, type_name), xcdr2(data), b'\x00\x01\x00\x00\x05']
            if topic == '/js':
                variants[1] = padded_js
            for i, v in enumerate(variants):
                w.write(topic, v, T0 + i)
    code = f'''
import sys, numpy as np
from ride_bag import BagReader
with BagReader({str(path)!r}) as r:
    js, imu, odom = r.read_joint_state('/js'), r.read_imu('/imu'), r.read_odometry('/odom')
    errors = r.decode_errors
assert 'rclpy' not in sys.modules
print(len(js), js.slow_path_count, js.column('position', 'rear_suspension').tolist(), js.stamp_ns.tolist())
print(len(imu), imu.slow_path_count, imu.linear_acceleration[:, 2].tolist(), imu.stamp_ns.tolist(), imu.frame_ids)
print(len(odom), odom.slow_path_count, odom.linear[:, 0].tolist(), odom.stamp_ns.tolist(), odom.child_frame_ids)
print(sorted(errors.items()))
'''
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == f'3 2 {[-0.02] * 3} {[7 * 10**9] * 3}'
    assert lines[1] == f"3 2 {[9.5] * 3} {[8 * 10**9] * 3} ['seat']"
    assert lines[2] == f"3 2 {[4.25] * 3} {[9] * 3} ['base_link']"
    assert lines[3] == str(sorted({'/js': f'2 messages are not valid {JOINT_STATE}; left out',
                                   '/imu': '2 messages are not valid sensor_msgs/msg/Imu; left out',
                                   '/odom': '2 messages are not valid nav_msgs/msg/Odometry; left out'}.items()))
