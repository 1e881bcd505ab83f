"""Crash safety: bag_recorder_node killed with SIGKILL in the middle of a recording fed over DDS
with a known count; what ``bag info`` says of the damaged bag; ``bag repair`` rewriting it as a
complete bag, read back by two independent readers (rosbags, and the mcap package's indexed
reader: summary, chunk indexes, message indexes, statistics). The writer's side: the flush
deadline without further writes, a refused chunk, repair of cut, damaged and split bags."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal

import numpy as np
import pytest
from test_bag_format import VENV_BIN, process, rosbags_store, spin_until
import yaml

from ride_bag import BagReader, BagWriter, WriteError, loss
from ride_bag.repair import repair_bag
from ridecomfort_ros.messages import write_message
from ridecomfort_ros.testing import ros_context

IMU = '/vehicle/seat/imu'
AXLES = '/vehicle/axles'


def _imu(i):
    from sensor_msgs.msg import Imu
    m = Imu()
    m.header.frame_id = 'seat'
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(1_000_000_000 + i * 1_000_000, 10**9)
    m.linear_acceleration.x = float(i)
    return m


def _axles(i):
    from sensor_msgs.msg import JointState
    m = JointState(name=['front_suspension'], position=[float(i)])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(1_000_000_000 + i * 1_000_000, 10**9)
    return m


def _cli(*args):
    import subprocess
    return subprocess.run([str(VENV_BIN / 'ridecomfort'), *map(str, args)], capture_output=True,
                          text=True, timeout=300)


def _indices_mcap(path):
    """Per topic, the sample indices the mcap package's indexed reader finds (log-time order),
    and its summary."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu, JointState
    (f,) = sorted(path.glob('*.mcap'))
    with open(f, 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        out = {IMU: [], AXLES: []}
        for _, channel, message in reader.iter_messages():
            if channel.topic == IMU:
                out[IMU].append(int(deserialize_message(message.data, Imu).linear_acceleration.x))
            else:
                out[AXLES].append(int(deserialize_message(message.data, JointState).position[0]))
    return out, summary


def test_killed_recorder_loses_at_most_the_open_chunk_and_repairs(tmp_path):
    """Phase 1: N1 samples (Imu + JointState each) published, then nothing; the recorder's
    deadline thread writes them out by itself (its ~/statistics says all N1 are flushed). Phase 2:
    N2 more, and SIGKILL as soon as the recorder has taken them all. The bag must then hold an
    unbroken prefix of every topic, at least everything reported flushed, at most what was
    published; bag info says so; bag repair makes a complete bag that rosbags and the mcap
    reader read whole, with the same counts."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from sensor_msgs.msg import Imu, JointState

    from ridecomfort_ros import profiles
    out = tmp_path / 'killed'
    n1, n2 = 1500, 1500
    args = [VENV_BIN / 'bag_recorder_node', '--ros-args', '-p', f'output:={out}',
            '-p', 'discovery_period:=0.1', '-p', 'flush_period:=2.0',
            '-p', f'topics:=[{IMU},{AXLES}]']
    stats = {}

    def on_statistics(msg):
        bag = {kv.key: kv.value for kv in msg.status[0].values}
        stats.update(written=int(bag['written']), flushed=int(bag['flushed']),
                     received=int(bag['received']))

    # killed: without shared memory, which can hang this test's publishers for good when its
    # subscriber process dies (Fast DDS 2.14, ridecomfort_ros.transport)
    with ros_context() as ctx, process(args, env={**os.environ, 'RIDECOMFORT_DDS': 'loopback-udp'}) as rec:
        node = Node('crash_test_publisher', context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        try:
            node.create_subscription(DiagnosticArray, '/bag_recorder/statistics', on_statistics,
                                     profiles.STATUS_QOS)
            imu_pub = node.create_publisher(Imu, IMU, profiles.STREAM_QOS)
            axles_pub = node.create_publisher(JointState, AXLES, profiles.STREAM_QOS)
            assert spin_until(ex, lambda: imu_pub.get_subscription_count() and
                              axles_pub.get_subscription_count(), 90.0), 'recorder not subscribed'
            for i in range(n1):
                imu_pub.publish(_imu(i))
                axles_pub.publish(_axles(i))
                if i % 100 == 99:
                    ex.spin_once(timeout_sec=0)
            # no more writes: only the deadline thread can flush them
            assert spin_until(ex, lambda: stats.get('flushed') == 2 * n1, 120.0), stats
            for i in range(n1, n1 + n2):
                imu_pub.publish(_imu(i))
                axles_pub.publish(_axles(i))
                if i % 100 == 99:
                    ex.spin_once(timeout_sec=0)
            assert spin_until(ex, lambda: stats.get('received') == 2 * (n1 + n2), 120.0), stats
            rec.send_signal(signal.SIGKILL)
            rec.wait(timeout=30)
        finally:
            node.destroy_node()
    assert rec.returncode == -signal.SIGKILL
    assert not (out / 'metadata.yaml').exists()

    # what the damaged bag holds: an unbroken prefix of each topic, at least what was flushed
    with BagReader(out) as r:
        assert not r.complete
        imu = r.read_imu(IMU).linear_acceleration[:, 0]
        axles = r.read_joint_state(AXLES).position[:, 0]
        times = {t: (r.topics[t].first_ns, r.topics[t].last_ns) for t in (IMU, AXLES)}
    for index in (imu, axles):
        m = index.size
        assert n1 <= m <= n1 + n2
        np.testing.assert_array_equal(index, np.arange(m))
    kept = {IMU: imu.size, AXLES: axles.size}
    print(f'SIGKILL after {n1 + n2} samples: kept {kept} (flushed before: {n1} each)')
    info = json.loads(_cli('bag', 'info', out, '--json').stdout)
    assert not info['complete'] and info['message_count'] == imu.size + axles.size
    assert {t['name']: t['message_count'] for t in info['topics']} == kept
    assert {t['name']: (t['first_ns'], t['last_ns']) for t in info['topics']} == times
    assert info['start_ns'] == min(v[0] for v in times.values())
    assert info['loss']['source'] == loss.NO_RECORD
    human = _cli('bag', 'info', out).stdout
    assert f'count {imu.size}' in human and 'Start:' in human and 'no metadata.yaml' in human

    # repair: a new complete bag, the original untouched
    before = sorted((p.name, p.stat().st_size) for p in out.iterdir())
    done = _cli('bag', 'repair', out, '--json')
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    repaired = out.with_name('killed-repaired')
    assert result['repaired'] and result['out'] == str(repaired)
    assert result['topics'] == kept and result['message_count'] == sum(kept.values())
    assert sorted((p.name, p.stat().st_size) for p in out.iterdir()) == before
    with BagReader(repaired) as r:
        assert r.complete and not r.problems
    # rosbags (metadata.yaml + the indexed file)
    from rosbags.rosbag2 import Reader
    store = rosbags_store()
    with Reader(repaired) as r:
        assert r.message_count == sum(kept.values())
        assert {c.topic: c.msgcount for c in r.connections} == kept
        got = {IMU: [], AXLES: []}
        for c, _, raw in r.messages():
            msg = store.deserialize_cdr(raw, c.msgtype)
            got[c.topic].append(int(msg.linear_acceleration.x if c.topic == IMU else
                                    msg.position[0]))
    assert {t: v for t, v in got.items()} == {t: list(range(n)) for t, n in kept.items()}
    # the mcap package: summary, statistics, chunk and message indexes
    got, summary = _indices_mcap(repaired)
    assert {t: v for t, v in got.items()} == {t: list(range(n)) for t, n in kept.items()}
    assert summary.statistics.message_count == sum(kept.values())
    by_topic = {c.topic: cid for cid, c in summary.channels.items()}
    assert {t: summary.statistics.channel_message_counts[by_topic[t]] for t in kept} == kept
    assert summary.chunk_indexes and all(ci.message_index_offsets for ci in summary.chunk_indexes)
    meta = yaml.safe_load((repaired / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['message_count'] == sum(kept.values())
    assert {e['topic_metadata']['name']: e['message_count']
            for e in meta['topics_with_message_count']} == kept
    assert meta['custom_data']['ride_bag.repaired_from'] == str(out)


# -- the writer's side (no ROS) -----------------------------------------------------------------

def _write(path, n, **kwargs):
    with BagWriter(path, chunk_size=4096, **kwargs) as w:
        w.add_topic(IMU, 'sensor_msgs/msg/Imu')
        w.add_topic(AXLES, 'sensor_msgs/msg/JointState')
        w.add_topic('/never/published', 'std_msgs/msg/String')
        for i in range(n):
            write_message(w, IMU, _imu(i), 10**9 + i * 10**6)
            if i % 2 == 0:
                write_message(w, AXLES, _axles(i), 10**9 + i * 10**6 + 1)
    return path


def _imu_indices(path):
    with BagReader(path) as r:
        return r.read_imu(IMU).linear_acceleration[:, 0].astype(int).tolist()


def test_deadline_thread_flushes_without_further_writes(tmp_path):
    """One message written, then nothing: it reaches the file (a reader of the unfinished file
    sees it) with no further call on the writer."""
    import time
    w = BagWriter(tmp_path / 'idle', flush_period_s=0.2)
    w.add_topic(IMU, 'sensor_msgs/msg/Imu')
    write_message(w, IMU, _imu(7), 10**9)
    deadline = time.monotonic() + 60
    while w.flushed_count < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert w.flushed_count == 1
    assert _imu_indices(tmp_path / 'idle') == [7]
    w.close()
    assert _imu_indices(tmp_path / 'idle') == [7]


def test_refused_chunk_is_cut_off_and_counted(tmp_path, monkeypatch):
    """The file system refuses one chunk (ENOSPC half-way through the write): WriteError says
    which messages are lost, the file is cut back, writing goes on, and the closed bag holds
    everything else."""
    from ride_bag import mcapwrite
    real = mcapwrite.write_all
    calls = {'n': 0}

    def flaky(fd, data):
        calls['n'] += 1
        if calls['n'] == 4:
            os.write(fd, bytes(data)[:100])          # a partial write, then the error
            raise OSError(errno.ENOSPC, 'No space left on device')
        real(fd, data)
    monkeypatch.setattr(mcapwrite, 'write_all', flaky)
    path = tmp_path / 'full'
    w = BagWriter(path, chunk_size=4096, flush_period_s=0.0)
    w.add_topic(IMU, 'sensor_msgs/msg/Imu')
    lost = 0
    for i in range(100):
        try:
            write_message(w, IMU, _imu(i), 10**9 + i)
        except WriteError as e:
            assert set(e.lost) == {IMU} and 'No space left' in str(e)
            lost += e.lost[IMU]
    w.close()
    got = _imu_indices(path)
    assert lost > 0 and len(got) == 100 - lost
    missing = sorted(set(range(100)) - set(got))
    assert missing == list(range(missing[0], missing[0] + lost))     # one whole chunk
    with BagReader(path) as r:
        assert r.complete and r.message_count == 100 - lost


@pytest.mark.parametrize('fraction', [0.35, 0.6, 0.9, 0.999])
def test_repair_of_a_cut_file_keeps_every_complete_chunk(tmp_path, fraction):
    """A bag cut at any point (a kill while a chunk was being written, no summary, no
    metadata.yaml): repair writes every message of the complete chunks, the same the tolerant
    reader finds, as a complete bag; the cut record is reported."""
    src = _write(tmp_path / 'src', 400)
    (f,) = src.glob('*.mcap')
    data = f.read_bytes()
    cut = tmp_path / 'cut'
    cut.mkdir()
    (cut / 'cut_0.mcap').write_bytes(data[:int(len(data) * fraction)])
    expected = _imu_indices(cut)
    assert 0 < len(expected) <= 400 and expected == list(range(len(expected)))
    result = repair_bag(cut)
    assert result.repaired
    if len(expected) < 400:          # cut inside the data section (else in the summary)
        assert [c['file'] for c in result.cut] == ['cut_0.mcap']
    with BagReader(result.out) as r:
        assert r.complete
        assert set(r.topics) == {IMU, AXLES, '/never/published'}      # even without messages
    assert _imu_indices(result.out) == expected
    from rosbags.rosbag2 import Reader
    with Reader(result.out) as r:
        assert {c.topic: c.msgcount for c in r.connections}[IMU] == len(expected)


def test_repair_leaves_out_a_corrupt_chunk_and_keeps_the_rest(tmp_path):
    src = _write(tmp_path / 'src', 400)
    (f,) = src.glob('*.mcap')
    data = bytearray(f.read_bytes())
    with BagReader(src) as r:
        second = r._storages[0].file.chunks[1]
    data[second.records_offset + 40] ^= 0xFF                  # flips a byte inside chunk 2
    f.write_bytes(bytes(data))
    result = repair_bag(src, tmp_path / 'fixed')
    assert any('CRC' in p for p in result.left_out)
    got = _imu_indices(tmp_path / 'fixed')
    assert 0 < len(got) < 400 and got == sorted(got)
    with BagReader(tmp_path / 'fixed') as r:
        assert r.complete


def test_repair_of_a_complete_bag_does_nothing_unless_forced(tmp_path):
    src = _write(tmp_path / 'ok', 50)
    result = repair_bag(src)
    assert not result.repaired and result.message_count == 75
    assert not (tmp_path / 'ok-repaired').exists()
    result = repair_bag(src, force=True)
    assert result.repaired and _imu_indices(result.out) == list(range(50))


def test_repair_in_place_keeps_the_original_and_refuses_to_overwrite(tmp_path):
    src = _write(tmp_path / 'bag', 200)
    (src / 'metadata.yaml').unlink()                          # as after a kill
    original = sorted(p.name for p in src.iterdir())
    result = repair_bag(src, in_place=True)
    assert result.out == str(src) and result.original == str(tmp_path / 'bag.orig')
    assert sorted(p.name for p in (tmp_path / 'bag.orig').iterdir()) == original
    assert (src / 'metadata.yaml').is_file() and _imu_indices(src) == list(range(200))
    assert sorted(p.name for p in tmp_path.iterdir()) == ['bag', 'bag.orig']
    (src / 'metadata.yaml').unlink()
    with pytest.raises(ValueError, match=r'bag\.orig already exists'):
        repair_bag(src, in_place=True)
    with pytest.raises(ValueError, match='already exists'):
        repair_bag(src, tmp_path / 'bag.orig')
    bare = next((tmp_path / 'bag.orig').glob('*.mcap'))
    with pytest.raises(ValueError, match='bag directory'):
        repair_bag(bare, in_place=True)
    out = _cli('bag', 'repair', src, '--in-place', '--out', tmp_path / 'x')
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_repair_of_a_split_bag_file_by_file_with_custom_data_and_loss(tmp_path):
    """Two files, the second cut; custom_data of the bag and the recorder's loss counters of
    its last ride_bag.statistics record are carried over, ``written`` = what was recovered."""
    src = tmp_path / 'split'
    counted = {IMU: loss.TopicLoss(received=900, written=890, lost=3, gaps=5, dropped=2)}
    with BagWriter(src, chunk_size=4096, max_bag_size=60_000,
                   custom_data={'vehicle': 'emorv', loss.SOURCE_KEY: loss.RECORDING}) as w:
        w.add_topic(IMU, 'sensor_msgs/msg/Imu')
        for i in range(600):
            write_message(w, IMU, _imu(i), 10**9 + i * 10**6)
            if i == 300:
                w.add_metadata(loss.RECORD_NAME, loss.to_custom_data(counted, 'record'))
        files = w.files
    assert len(files) >= 3
    (src / 'metadata.yaml').unlink()
    last = files[-1]
    last.write_bytes(last.read_bytes()[:-3000])
    expected = _imu_indices(src)
    result = repair_bag(src)
    assert len(result.files) == len(files)
    assert _imu_indices(result.out) == expected
    with BagReader(result.out) as r:
        assert r.complete and r.custom_data['vehicle'] == 'emorv'
        got = r.loss()
    assert got['topics'][IMU] == {'received': 900, 'written': len(expected), 'lost': 3,
                                  'gaps': 5, 'dropped': 2}
    assert got['source'].startswith('recovered by bag repair')
    shutil.rmtree(result.out)
    bare = tmp_path / 'bare.mcap'
    shutil.copy(files[0], bare)
    result = repair_bag(bare)                                  # a bare, finished file: complete
    assert not result.repaired


def test_bag_info_reports_the_cut(tmp_path):
    src = _write(tmp_path / 'src', 300)
    (f,) = src.glob('*.mcap')
    data = f.read_bytes()
    (src / 'metadata.yaml').unlink()
    f.write_bytes(data[:len(data) // 2])
    info = json.loads(_cli('bag', 'info', src, '--json').stdout)
    (cut,) = info['cut']
    assert cut['file'] == f.name and cut['offset'] + cut['bytes'] == len(data) // 2
    assert cut['record'] in ('Chunk', 'MessageIndex')
    human = _cli('bag', 'info', src).stdout
    assert 'Cut:' in human and f'the last {cut["bytes"]:,} bytes' in human


def test_loss_keys_round_trip():
    topics = {'/a': loss.TopicLoss(received=10, written=9, lost=1, gaps=None, dropped=0),
              '/b:c': loss.TopicLoss(received=5, written=5, lost=0, gaps=2, dropped=0)}
    data = loss.to_custom_data(topics)
    assert data['ride_bag.lost:/a'] == '1' and data['ride_bag.gaps'] == '2'
    assert 'ride_bag.gaps:/a' not in data
    back = loss.from_custom_data({**data, 'user': 'x'})
    assert back['source'] == 'final' and back['total']['received'] == 15
    assert back['topics']['/b:c']['gaps'] == 2
    assert loss.strip({**data, 'user': 'x'}) == {'user': 'x'}
