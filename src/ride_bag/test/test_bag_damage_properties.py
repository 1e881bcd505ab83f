"""Property tests of damaged bags: a real bag written with :class:`ride_bag.BagWriter`, then
cut, bit-flipped, stripped of files or given a wrong ``metadata.yaml``. Every such bag is
read (what survives, with the damage listed and ``complete`` False) or refused with one
:class:`ride_bag.BagError` line; never another exception, and never a damaged bag called
complete; ``bag repair`` of it is a complete bag holding exactly what was read. Claimed record
lengths far beyond the file are refused in bounded memory.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import resource
import shutil
import sqlite3
import struct
import subprocess
import sys

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from ride_bag import BagError, BagReader, BagWriter
from ride_bag.mcapfile import MAGIC
from ride_bag.repair import repair_bag
from ridecomfort_ros.messages import write_message

SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
T0 = 1_700_000_000_000_000_000
N_IMU = 600
FS = 200.0


def _imu(i: int):
    from sensor_msgs.msg import Imu
    m = Imu()
    t = T0 + int(i * 1e9 / FS)
    m.header.stamp.sec, m.header.stamp.nanosec = t // 10 ** 9, t % 10 ** 9
    m.header.frame_id = 'seat'
    m.linear_acceleration.z = 9.80665 + 0.5 * math.sin(2 * math.pi * 4.0 * i / FS)
    return m, t


def _axles(t: int, i: int):
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = t // 10 ** 9, t % 10 ** 9
    m.name = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']
    m.position = [0.01 * math.sin(i / 10), 0.01 * math.cos(i / 10), 0.001, 0.001]
    m.velocity = [0.0] * 4
    m.effort = [100.0, 100.0, 2500.0 + 100 * math.sin(i / 7), 2600.0]
    return m


def write_bag(path: Path, compression: str = '') -> Path:
    from sensor_msgs.msg import JointState
    with BagWriter(path, chunk_size=4096, compression=compression) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        w.add_topic('/vehicle/axles', 'sensor_msgs/msg/JointState')
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState')
        static = JointState(name=['front_tire', 'rear_tire'], effort=[2500.0, 2600.0])
        write_message(w, '/vehicle/static_tire_load', static, T0)
        for i in range(N_IMU):
            m, t = _imu(i)
            write_message(w, '/vehicle/seat/imu', m, t)
            write_message(w, '/vehicle/axles', _axles(t, i), t)
    return path


@pytest.fixture(scope='module')
def good_bag(tmp_path_factory) -> Path:
    return write_bag(tmp_path_factory.mktemp('bag') / 'drive')


def _mcap(bag: Path) -> Path:
    return next(bag.glob('*.mcap'))


def _analyze(path):
    from comfort_eval.bag_analysis import analyze_bag
    return analyze_bag(path).as_dict()


def check_contract(path, damaged: bool):
    """Read ``path`` (info and analysis): a result, or one BagError (ValueError) line."""
    try:
        with BagReader(path) as bag:
            bag.verify()
            info = bag.info()
            list(bag.messages(decode=False))
    except BagError as exc:
        assert '\n' not in str(exc), str(exc)
        return None
    if damaged:
        assert not info['complete'] or info['problems'], info
    try:
        result = _analyze(path)
    except ValueError as exc:            # e.g. too little of the Imu survived to evaluate
        assert '\n' not in str(exc), str(exc)
        return info
    for key in ('aw', 'mtvv', 'vdv', 'fs_hz'):
        assert math.isfinite(result[key]), (key, result[key])
    return info


def check_repair(path, out: Path) -> None:
    """``bag repair`` of ``path``: one BagError line, or a complete bag that reads exactly as the
    damaged one read (every message, in the same order, with the same times and bytes)."""
    def read(p):
        with BagReader(p) as bag:
            return [(m.topic, m.log_time_ns, m.publish_time_ns, m.data)
                    for m in bag.messages(decode=False)]
    try:
        before = read(path)
        result = repair_bag(path, out, force=True)
    except BagError as exc:
        assert '\n' not in str(exc), str(exc)
        return
    with BagReader(result.out) as bag:
        assert bag.verify() == [] and bag.complete and bag.metadata is not None
    assert read(result.out) == before
    assert result.message_count == len(before)


def test_the_bag_reads_whole(good_bag):
    info = check_contract(good_bag, damaged=False)
    assert info['complete'] and not info['problems'] and info['message_count'] == 2 * N_IMU + 1
    result = _analyze(good_bag)
    assert result['samples'] == N_IMU and set(result['rdl']) == {'front', 'rear'}


@SETTINGS
@given(st.floats(0.0, 1.0, exclude_max=True), st.booleans())
def test_any_cut_of_the_mcap(tmp_path_factory, good_bag, fraction, bare):
    work = tmp_path_factory.mktemp('cut')
    bag = work / 'drive'
    shutil.copytree(good_bag, bag)
    mcap = _mcap(bag)
    data = mcap.read_bytes()
    mcap.write_bytes(data[:int(fraction * len(data))])
    check_contract(mcap if bare else bag, damaged=True)
    check_repair(mcap if bare else bag, work / 'repaired')


@SETTINGS
@given(st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=8),
       st.booleans())
def test_any_byte_flips_of_the_mcap(tmp_path_factory, good_bag, flips, bare):
    work = tmp_path_factory.mktemp('flip')
    bag = work / 'drive'
    shutil.copytree(good_bag, bag)
    mcap = _mcap(bag)
    data = bytearray(mcap.read_bytes())
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    mcap.write_bytes(bytes(data))
    check_contract(mcap if bare else bag, damaged=False)
    check_repair(mcap if bare else bag, work / 'repaired')


def test_a_corrupt_chunk_is_not_complete(tmp_path, good_bag):
    bag = tmp_path / 'drive'
    shutil.copytree(good_bag, bag)
    mcap = _mcap(bag)
    data = bytearray(mcap.read_bytes())
    data[len(data) // 2] ^= 0xFF                # inside a chunk's records: its CRC no longer holds
    mcap.write_bytes(bytes(data))
    with BagReader(bag) as reader:
        assert reader.verify()
        info = reader.info()
        assert not reader.complete and not info['complete'] and info['problems']


metadata_texts = st.one_of(
    st.text(max_size=200),
    st.sampled_from(['', 'null', '[]', 'rosbag2_bagfile_information: null', 'rosbag2_bagfile_information: 5',
                     'rosbag2_bagfile_information: {version: nine}',
                     'rosbag2_bagfile_information: {version: 9, storage_identifier: sqlite3}',
                     'rosbag2_bagfile_information: {version: 9, storage_identifier: mcap, '
                     'relative_file_paths: [../../etc/passwd]}',
                     'rosbag2_bagfile_information: {version: 9, storage_identifier: mcap, relative_file_paths: 7}',
                     'rosbag2_bagfile_information: {version: 9, topics_with_message_count: [{}]}',
                     'rosbag2_bagfile_information: {version: 9, duration: {nanoseconds: -5}}',
                     'a: &a [*a]', 'rosbag2_bagfile_information: {version: 99999999999999999999999}']))


@SETTINGS
@given(metadata_texts)
def test_any_metadata_yaml(tmp_path_factory, good_bag, text):
    bag = tmp_path_factory.mktemp('meta') / 'drive'
    shutil.copytree(good_bag, bag)
    (bag / 'metadata.yaml').write_text(text, encoding='utf-8')
    check_contract(bag, damaged=False)


def test_missing_parts_and_other_formats(tmp_path, good_bag):
    no_meta = tmp_path / 'no_meta'
    shutil.copytree(good_bag, no_meta)
    (no_meta / 'metadata.yaml').unlink()
    assert check_contract(no_meta, damaged=True) is not None
    no_file = tmp_path / 'no_file'
    shutil.copytree(good_bag, no_file)
    _mcap(no_file).unlink()
    check_contract(no_file, damaged=True)
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(BagError):
        BagReader(empty)
    with pytest.raises(BagError):
        BagReader(tmp_path / 'missing')
    sqlite_bag = tmp_path / 'sqlite'
    sqlite_bag.mkdir()
    sqlite3.connect(sqlite_bag / 'sqlite_0.db3').close()
    (sqlite_bag / 'metadata.yaml').write_text('rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: '
                                              'sqlite3\n  relative_file_paths: [sqlite_0.db3]\n')
    with pytest.raises(BagError, match='sqlite3'):
        BagReader(sqlite_bag)
    text = tmp_path / 'notes.mcap'
    text.write_text('not a bag\n')
    with pytest.raises(BagError):
        BagReader(text)


def test_static_loads_without_efforts_or_zero(tmp_path):
    """A static-load message naming the tyres without efforts, or with a zero load."""
    from sensor_msgs.msg import JointState
    for efforts in ([], [0.0, 2600.0], [float('nan'), 2600.0]):
        path = tmp_path / f'static{len(efforts)}{efforts[:1]}'.replace(' ', '')
        with BagWriter(path, chunk_size=4096) as w:
            w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
            w.add_topic('/vehicle/axles', 'sensor_msgs/msg/JointState')
            w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState')
            write_message(w, '/vehicle/static_tire_load', JointState(name=['front_tire', 'rear_tire'],
                                                                    effort=efforts), T0)
            for i in range(N_IMU):
                m, t = _imu(i)
                write_message(w, '/vehicle/seat/imu', m, t)
                write_message(w, '/vehicle/axles', _axles(t, i), t)
        try:
            result = _analyze(path)
        except ValueError as exc:
            assert '\n' not in str(exc)
            continue
        for axle, stats in result.get('rdl', {}).items():
            assert all(math.isfinite(v) for v in stats.values() if isinstance(v, float)), stats


def _limited():
    resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))


def test_huge_claimed_record_length_in_bounded_memory(tmp_path):
    """An MCAP whose first record claims 2^63 bytes: one line, in a process limited to 1 GB."""
    path = tmp_path / 'claim.mcap'
    path.write_bytes(MAGIC + bytes([0x01]) + struct.pack('<Q', 2 ** 63 - 1) + b'\0' * 64)
    chunk = tmp_path / 'chunk.mcap'
    header = struct.pack('<I', 4) + b'ros2' + struct.pack('<I', 0)
    chunk_body = struct.pack('<QQQI', 0, 1, 2 ** 62, 0) + struct.pack('<I', 0) + struct.pack('<Q', 2 ** 40)
    chunk.write_bytes(MAGIC + bytes([0x01]) + struct.pack('<Q', len(header)) + header
                      + bytes([0x06]) + struct.pack('<Q', len(chunk_body) + 2 ** 40) + chunk_body)
    env = {**os.environ, 'PYTHONPATH': os.pathsep.join(sys.path)}
    env.pop('RIDECOMFORT_DEBUG', None)
    code = 'import sys\nfrom ridecomfort.cli import main\nsys.exit(main(sys.argv[1:]))'
    for target in (path, chunk):
        for verb in (['bag', 'info'], ['bag', 'analyze']):
            proc = subprocess.run([sys.executable, '-c', code, *verb, str(target)], capture_output=True, text=True,
                                  timeout=120, env=env, preexec_fn=_limited)
            assert 'Traceback' not in proc.stderr, proc.stderr
            if verb[1] == 'analyze' or target == path:
                assert proc.returncode == 2 and proc.stderr.strip().count('\n') == 0, proc.stderr
            else:                    # an unfinished bag whose one chunk is lost: its info, the loss listed
                assert proc.returncode == 0 and 'Problem:' in proc.stdout and 'incomplete' in proc.stdout
