"""BagWriter output read back by independent readers: rosbags (Reader and AnyReader with its
RIHS01 check) and the mcap library's own reader, plus the layout rules of
``ros2 bag record -s mcap`` and the metadata.yaml/channel consistency rosbags depends on."""

from __future__ import annotations

import struct

from mcap.reader import make_reader
import numpy as np
import pytest
from test_bag_format import assert_same, rosbags_store, sample_messages, write_samples
import yaml

from ride_bag import BagExistsError, BagReader, BagWriter, qos
from ride_bag.metadata import INT64_MAX
from ridecomfort_ros.messages import decoder, write_message

LATCHED = qos.default_offer('reliable', 'transient_local')
SENSOR = {**qos.default_offer('best_effort'), 'history': 'keep_last', 'depth': 5}


def _write_bag(path, **kwargs):
    samples = sample_messages()
    offers = {'/vehicle/static_tire_load': [LATCHED],
              '/suspension_optimizer/result': [LATCHED],
              '/vehicle/seat/imu': [SENSOR, qos.default_offer()]}   # two publishers
    with BagWriter(path, **kwargs) as w:
        w.add_topic('/never/published', 'std_msgs/msg/String')
        flat = write_samples(w, samples, offers)
    return samples, flat, offers


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp('w') / 'run1'
    samples, flat, offers = _write_bag(path, chunk_size=4096)
    return path, samples, flat, offers


def test_rosbags_reads_directory_and_file_field_by_field(bag):
    from rosbags.rosbag2 import Reader
    path, samples, flat, _ = bag
    store = rosbags_store()
    assert sorted(p.name for p in path.iterdir()) == ['metadata.yaml', 'run1_0.mcap']
    for target in (path, path / 'run1_0.mcap'):
        with Reader(target) as r:
            assert r.message_count == len(flat)
            counts = {c.topic: c.msgcount for c in r.connections}
            assert counts == {**{t: len(v[1]) for t, v in samples.items()}, '/never/published': 0}
            got = [(c.topic, t, store.deserialize_cdr(raw, c.msgtype))
                   for c, t, raw in r.messages()]
        assert len(got) == len(flat)
        for (topic, t, theirs), (log, topic0, msg) in zip(got, flat):
            assert (topic, t) == (topic0, log)
            assert_same(msg, theirs, topic)


def test_anyreader_checks_type_hashes(bag):
    from rosbags.highlevel import AnyReader
    path, _, flat, _ = bag
    with AnyReader([path]) as r:
        assert {c.topic: c.digest for c in r.connections}['/vehicle/seat/imu'] == \
            'RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b'
        n = sum(1 for c, _, raw in r.messages() if r.deserialize(raw, c.msgtype) is not None)
    assert n == len(flat)


def test_mcap_layout_as_rosbag2(bag):
    path, samples, flat, offers = bag
    f = path / 'run1_0.mcap'
    with open(f, 'rb') as stream:
        reader = make_reader(stream)
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == 'ros2'
        schemas = {s.name: s for s in summary.schemas.values()}
        assert len(schemas) == len(summary.schemas)                 # one schema per type
        assert {s.encoding for s in schemas.values()} == {'ros2msg'}
        assert set(schemas) == {v[0] for v in samples.values()} | {'std_msgs/msg/String'}
        channels = {c.topic: c for c in summary.channels.values()}
        assert len(channels) == len(samples) + 1                     # one channel per topic
        for topic, c in channels.items():
            assert c.message_encoding == 'cdr'
            assert set(c.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert c.metadata['topic_type_hash'].startswith('RIHS01_')
        assert qos.parse_offers(channels['/vehicle/seat/imu'].metadata['offered_qos_profiles']) \
            == offers['/vehicle/seat/imu']
        assert channels['/never/published'].metadata['offered_qos_profiles'] == '[]'
        assert summary.statistics.message_count == len(flat)
        assert len(summary.chunk_indexes) > 3                         # 4 KiB chunks
        assert all(ci.compression == '' for ci in summary.chunk_indexes)
        assert all(ci.message_index_offsets for ci in summary.chunk_indexes)   # indexes kept
        msgs = list(reader.iter_messages(log_time_order=False))
    assert len(msgs) == len(flat)
    for (_, channel, m), (log, topic, _) in zip(msgs, flat):
        assert (channel.topic, m.log_time, m.publish_time, m.sequence) == (topic, log, log - 50_000, 0)
    # data section: Header, rosbag2 record (initial), chunks..., rosbag2 record (final), DataEnd
    from mcap.records import Chunk, DataEnd, MessageIndex, Metadata
    from mcap.stream_reader import StreamReader
    with open(f, 'rb') as stream:
        kinds = []
        for rec in StreamReader(stream, emit_chunks=True).records:
            if isinstance(rec, DataEnd):
                break
            if not isinstance(rec, MessageIndex):
                kinds.append(rec)
    metas = [r for r in kinds if isinstance(r, Metadata)]
    assert isinstance(kinds[1], Metadata) and isinstance(kinds[-1], Metadata) and len(metas) == 2
    assert all(isinstance(r, Chunk) for r in kinds[2:-1])
    first = yaml.safe_load(metas[0].metadata['serialized_metadata'])
    last = yaml.safe_load(metas[1].metadata['serialized_metadata'])
    assert (first['message_count'], first['topics_with_message_count']) == (0, [])
    assert first['starting_time']['nanoseconds_since_epoch'] == INT64_MAX
    assert first['version'] == 9 and first['ros_distro'] == 'jazzy'
    meta_yaml = yaml.safe_load((path / 'metadata.yaml').read_text())
    assert last == meta_yaml['rosbag2_bagfile_information']


def test_metadata_yaml_consistent_with_channels(bag):
    """The silent-zero pitfalls: rosbags pairs yaml topics and channels by QoS and hash too."""
    path, samples, flat, _ = bag
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['run1_0.mcap']
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    logs = [x[0] for x in flat]
    assert info['starting_time']['nanoseconds_since_epoch'] == min(logs)
    assert info['duration']['nanoseconds'] == max(logs) - min(logs)
    assert info['message_count'] == len(flat)
    assert info['files'] == [{'path': 'run1_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': min(logs)},
                              'duration': {'nanoseconds': max(logs) - min(logs)},
                              'message_count': len(flat)}]
    with open(path / 'run1_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    stats = summary.statistics.channel_message_counts
    for entry in info['topics_with_message_count']:
        tm = entry['topic_metadata']
        c = channels[tm['name']]
        assert isinstance(tm['offered_qos_profiles'], list)
        assert tm['offered_qos_profiles'] == yaml.safe_load(c.metadata['offered_qos_profiles'])
        assert tm['type_description_hash'] == c.metadata['topic_type_hash']
        assert tm['serialization_format'] == 'cdr'
        assert entry['message_count'] == stats.get(c.id, 0)
        assert tm['type'] == summary.schemas[c.schema_id].name


@pytest.mark.parametrize('compression', ['zstd', 'lz4'])
def test_chunk_compression(tmp_path, compression):
    from rosbags.rosbag2 import Reader
    path = tmp_path / compression
    _, flat, _ = _write_bag(path, compression=compression, chunk_size=8192)
    with open(path / f'{compression}_0.mcap', 'rb') as stream:
        assert {ci.compression for ci in make_reader(stream).get_summary().chunk_indexes} == \
            {compression}
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    with Reader(path) as r:
        assert sum(1 for _ in r.messages()) == len(flat)
    with BagReader(path) as ours:
        assert sum(1 for _ in ours.messages()) == len(flat) and ours.complete


@pytest.mark.parametrize('split', ['size', 'duration'])
def test_split_files(tmp_path, split):
    from rosbags.rosbag2 import Reader
    from sensor_msgs.msg import Imu
    path = tmp_path / 'split'
    kwargs = {'max_bag_size': 40_000} if split == 'size' else {'max_bag_duration_ns': 300_000_000}
    t0 = 1_700_000_000_000_000_000
    with BagWriter(path, chunk_size=8192, **kwargs) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu', offered_qos=[qos.default_offer()])
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState')
        for i in range(600):   # 324 B messages at 1 kHz: 0.6 s, about 210 kB
            m = Imu()
            m.header.stamp.nanosec = i
            write_message(w, '/vehicle/seat/imu', m, t0 + i * 1_000_000)
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    names = info['relative_file_paths']
    assert names == [f'split_{i}.mcap' for i in range(len(names))] and len(names) >= 2
    assert sorted(p.name for p in path.glob('*.mcap')) == sorted(names)
    assert sum(f['message_count'] for f in info['files']) == 600
    if split == 'duration':
        assert all(f['duration']['nanoseconds'] <= 300_000_000 for f in info['files'])
    else:
        assert all((path / n).stat().st_size < 40_000 + 12_000 for n in names)
    for n, f in zip(names, info['files']):
        with open(path / n, 'rb') as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            # every file carries every channel (re-registered at the split)
            assert {c.topic for c in summary.channels.values()} == \
                {'/vehicle/seat/imu', '/vehicle/static_tire_load'}
            assert summary.statistics.message_count == f['message_count']
            assert len(list(reader.iter_metadata())) == 2
    with Reader(path) as r:
        stamps = [store_stamp(raw) for _, _, raw in r.messages()]
    assert stamps == list(range(600))
    with BagReader(path) as ours:
        s = ours.read_imu('/vehicle/seat/imu')
        assert list(s.stamp_ns) == list(range(600)) and ours.complete


def store_stamp(raw):
    return struct.unpack_from('<I', raw, 8)[0]


def test_existing_output_is_refused(tmp_path):
    (tmp_path / 'exists').mkdir()
    (tmp_path / 'exists' / 'keep.txt').write_text('x')
    with pytest.raises(BagExistsError, match='already exists') as e:
        BagWriter(tmp_path / 'exists')
    assert isinstance(e.value, ValueError) and '\n' not in str(e.value)
    assert [p.name for p in (tmp_path / 'exists').iterdir()] == ['keep.txt']


def test_unflushed_state_and_raw_bytes(tmp_path):
    """Bytes are stored exactly as given; metadata.yaml appears only at close."""
    path = tmp_path / 'raw'
    w = BagWriter(path)
    w.add_topic('/suspension_optimizer/progress', 'std_msgs/msg/String')
    payloads = [b'\x00\x01\x00\x00' + struct.pack('<I', 3) + b'ab\x00' + bytes([i]) for i in range(5)]
    for i, p in enumerate(payloads):
        w.write('/suspension_optimizer/progress', p, 1000 + i)
    assert not (path / 'metadata.yaml').exists()
    w.close()
    w.close()   # idempotent
    with BagReader(path) as r:
        raw = r.read_raw('/suspension_optimizer/progress')
        assert [raw[i] for i in range(len(raw))] == payloads
        np.testing.assert_array_equal(raw.publish_time_ns, raw.log_time_ns)   # unknown -> log
        assert [m.msg.data for m in r.messages(decode=decoder)] == ['ab'] * 5
