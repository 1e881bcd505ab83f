"""Property tests of damaged sqlite3 and ROS 1 bags (written by rosbags, then cut, bit-flipped,
stripped of tables, given wrong chunk headers or values of the wrong type): ``ridecomfort bag
info`` and ``bag analyze`` either read what survives (the damage listed) or give one line and
exit status 2; never a traceback, never a hang (each run is bounded by an alarm)."""

from __future__ import annotations

import contextlib
import json
import math
from pathlib import Path
import shutil
import signal
import sqlite3
import struct

from bag_formats import IMU_TOPIC, cli, drive, write_ros1, write_sqlite
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import pytest

from ride_bag import BagError, BagReader
from ridecomfort_ros.messages import decoder

SETTINGS = settings(max_examples=12, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
#: A run of one verb on one damaged bag takes well under a second; this much is a hang.
HANG_S = 60
KINDS = ('ros1', 'ros1_bz2', 'ros1_lz4', 'sqlite3', 'sqlite3_message')


@pytest.fixture(scope='module')
def good(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp('good')
    data = drive(n_imu=400)
    out = {}
    for comp in (None, 'bz2', 'lz4'):
        name = 'ros1' + (f'_{comp}' if comp else '')
        out[name] = write_ros1(d / f'{name}.bag', data, comp, chunk_bytes=4096)
    for comp in (None, 'message'):
        name = 'sqlite3' + (f'_{comp}' if comp else '')
        out[name] = next(write_sqlite(d / name, data, comp).glob('*.db3'))
    return out


@contextlib.contextmanager
def bounded(seconds: float = HANG_S):
    """Fail (instead of hanging the suite) if the block takes longer than ``seconds``."""
    def on_alarm(signum, frame):
        raise TimeoutError(f'no answer within {seconds} s: a hang')
    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def check_contract(path: Path, must_report: bool = False):
    """bag info and bag analyze: a result or one line with status 2; ``must_report``: damage the
    reader can see (a cut ROS 1 bag loses its index), so a result must list it."""
    with bounded():
        status, out, err = cli('bag', 'info', path, '--json')
    assert 'Traceback' not in err, err
    if status == 2:
        assert out == '' and err.count('\n') == 1, err
    else:
        assert status == 0, err
        info = json.loads(out)
        if must_report:
            assert not info['complete'] and info['problems'], info
    with bounded():
        status, out, err = cli('bag', 'analyze', path, '--json')
    assert 'Traceback' not in err, err
    assert status in (0, 2), err
    if status == 2:
        assert out == '' and err.count('\n') == 1, err
    else:
        result = json.loads(out)
        for key in ('aw', 'mtvv', 'vdv', 'fs_hz'):
            assert math.isfinite(result[key]), (key, result[key])
    # the library too: every topic through the generic and the vectorised path
    try:
        with bounded(), BagReader(path) as r:
            list(r.messages(decode=decoder))
            if IMU_TOPIC in r.topics:
                r.read_imu(IMU_TOPIC)
    except BagError as e:
        assert '\n' not in str(e)


def _copy(good: dict, kind: str, tmp: Path) -> Path:
    dst = tmp / good[kind].name
    shutil.copyfile(good[kind], dst)
    return dst


def test_the_bags_read_whole(good):
    for kind, path in good.items():
        with BagReader(path) as r:
            assert r.complete and not r.verify(), (kind, r.problems)
            assert len(r.read_imu(IMU_TOPIC)) == 400
        check_contract(path)


@SETTINGS
@given(st.sampled_from(KINDS), st.floats(0.0, 1.0, exclude_max=True))
def test_any_cut(tmp_path_factory, good, kind, fraction):
    path = _copy(good, kind, tmp_path_factory.mktemp('cut'))
    data = path.read_bytes()
    path.write_bytes(data[:int(fraction * len(data))])
    check_contract(path, must_report=kind.startswith('ros1'))


@SETTINGS
@given(st.sampled_from(KINDS),
       st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=8))
def test_any_byte_flips(tmp_path_factory, good, kind, flips):
    path = _copy(good, kind, tmp_path_factory.mktemp('flip'))
    data = bytearray(path.read_bytes())
    for where, xor in flips:
        data[int(where * len(data))] ^= xor
    path.write_bytes(bytes(data))
    check_contract(path)


def _chunk_headers(data: bytes) -> list[tuple[int, int, int]]:
    """(record start, header start, header length) of the CHUNK records of a ROS 1 bag."""
    out = []
    pos = 13
    while pos + 8 <= len(data):
        (hl,) = struct.unpack_from('<I', data, pos)
        (dl,) = struct.unpack_from('<I', data, pos + 4 + hl)
        if b'op=\x05' in data[pos + 4:pos + 4 + hl]:
            out.append((pos, pos + 4, hl))
        pos += 8 + hl + dl
    return out


@SETTINGS
@given(st.sampled_from(KINDS[:3]), st.integers(0, 10**6), st.sampled_from(['size', 'compression', 'op', 'len']),
       st.binary(min_size=1, max_size=4))
def test_wrong_ros1_chunk_headers(tmp_path_factory, good, kind, which, field, value):
    path = _copy(good, kind, tmp_path_factory.mktemp('chunkhdr'))
    data = bytearray(path.read_bytes())
    chunks = _chunk_headers(bytes(data))
    _, start, hl = chunks[which % len(chunks)]
    header = bytes(data[start:start + hl])
    if field == 'len':                       # a field length that runs past the header
        data[start:start + 4] = struct.pack('<I', 0xFFFF0000 | value[0])
    else:
        at = header.find(f'{field}='.encode()) + len(field) + 1
        data[start + at:start + at + len(value)] = value
    path.write_bytes(bytes(data))
    check_contract(path)


def _damage_sqlite(db3: Path, how: str) -> None:
    db = sqlite3.connect(db3)
    imu_id = db.execute('SELECT id FROM topics WHERE name = ?', (IMU_TOPIC,)).fetchone()[0]
    statements = {
        'no topics table': ['DROP TABLE topics'],
        'no messages table': ['DROP TABLE messages'],
        'no schema, metadata, definitions': ['DROP TABLE schema', 'DROP TABLE metadata',
                                             'DROP TABLE message_definitions'],
        'no timestamp index': ['DROP INDEX timestamp_idx'],
        'text timestamps': ['UPDATE messages SET timestamp = \'soon\' WHERE id % 7 = 3'],
        'text payloads': ['UPDATE messages SET data = \'abc\' WHERE id % 5 = 1'],
        'short payloads': ['UPDATE messages SET data = substr(data, 1, 20) WHERE id % 3 = 0'],
        'payloads not zstd': [f'UPDATE messages SET data = x\'28b52ffd00\' WHERE topic_id = {imu_id} '
                              f'AND id % 4 = 0'],
        'unknown topic ids': ['UPDATE messages SET topic_id = 99 WHERE id % 6 = 0'],
        'a topic twice, two types': ['INSERT INTO topics (name, type, serialization_format, '
                                     'offered_qos_profiles, type_description_hash) VALUES '
                                     f'(\'{IMU_TOPIC}\', \'std_msgs/msg/String\', \'cdr\', \'\', \'\')'],
        'topics without types': ['UPDATE topics SET type = \'\''],
        'messages gone': ['DELETE FROM messages'],
        'qos not yaml': ['UPDATE topics SET offered_qos_profiles = \'[: {\''],
        'ids far apart': ['UPDATE messages SET id = id * 1000000007 WHERE id > 100'],
    }[how]
    for sql in statements:
        db.execute(sql)
    db.commit()
    db.close()


@pytest.mark.parametrize('how, kind', [
    (how, 'sqlite3') for how in ('no topics table', 'no messages table', 'no schema, metadata, definitions',
                                 'no timestamp index', 'text timestamps', 'text payloads', 'short payloads',
                                 'unknown topic ids', 'a topic twice, two types', 'topics without types',
                                 'messages gone', 'qos not yaml', 'ids far apart')
] + [(how, 'sqlite3_message') for how in ('text payloads', 'short payloads', 'payloads not zstd')])
def test_sqlite_tables_missing_or_wrong(tmp_path, good, kind, how):
    path = _copy(good, kind, tmp_path)
    _damage_sqlite(path, how)
    check_contract(path)


@SETTINGS
@given(st.sampled_from(['sqlite3', 'sqlite3_message']), st.integers(1, 200), st.binary(min_size=16, max_size=64))
def test_sqlite_pages_overwritten(tmp_path_factory, good, kind, page, junk):
    """A page of the database (not the header) overwritten: rows on it are lost, the rest read."""
    path = _copy(good, kind, tmp_path_factory.mktemp('page'))
    data = bytearray(path.read_bytes())
    page_size = struct.unpack('>H', data[16:18])[0] or 65536
    pages = len(data) // page_size
    at = (1 + page % max(pages - 1, 1)) * page_size
    data[at:at + len(junk)] = junk
    path.write_bytes(bytes(data))
    check_contract(path)


def test_a_damaged_page_loses_only_its_rows(tmp_path, good):
    """Corrupting one leaf page of the messages table: the rows on the other pages are read."""
    path = _copy(good, 'sqlite3', tmp_path)
    db = sqlite3.connect(path)
    total = db.execute('SELECT count(*) FROM messages').fetchone()[0]
    db.close()
    data = bytearray(path.read_bytes())
    page_size = struct.unpack('>H', data[16:18])[0]
    middle = len(data) // page_size // 2
    data[middle * page_size:middle * page_size + 8] = b'\xff' * 8     # a page header no reader accepts
    path.write_bytes(bytes(data))
    with bounded(), BagReader(path) as r:
        r.verify()
        n = sum(1 for _ in r.messages(decode=False))
        assert 0.5 * total < n < total and not r.complete, (n, total, r.problems)
        assert any('could not be read' in p or 'unreadable' in p or 'damaged' in p for p in r.problems)
