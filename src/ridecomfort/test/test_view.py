"""ridecomfort.view: a bag and a live graph served to a Foxglove WebSocket client.

The client here speaks the Foxglove WebSocket protocol itself (``websockets``): serverInfo,
advertise, subscribe (one subscribe op per channel, as ``@foxglove/ws-protocol`` does, or
several in one), binary message data (opcode 1: subscription id, log time, payload), time
(opcode 2), playback state (opcode 5). Every message is counted: what the bag holds (read
independently with rosbags) or what the test published must arrive, byte for byte, in order,
none twice, for a client there from the start and for one joining while the stream runs.
"""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
import queue
import signal
import struct
import subprocess
import sys
import threading
import time

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from ride_bag import BagWriter, qos
from ride_bag.definitions import message_definition
from ridecomfort import view
from ridecomfort_ros.messages import write_message

SDK, LEGACY = 'foxglove.sdk.v1', 'foxglove.websocket.v1'   # the two names of the protocol
TIMEOUT = 60.0                    # generous: a loaded 2-core machine
T0 = 1_700_000_000_000_000_000
IMU_N, IMU_DT = 120, 5_000_000    # 0.6 s of seat IMU at 200 Hz
LONG_IMU_N = 800                  # 4 s of it, for joining mid-bag
AXLES_EVERY = 4                   # /vehicle/axles at 50 Hz
IMU, AXLES, STATIC = '/vehicle/seat/imu', '/vehicle/axles', '/vehicle/static_tire_load'
STATUS = {0: 'Playing', 1: 'Paused', 2: 'Buffering', 3: 'Ended'}
TYPES = {IMU: 'sensor_msgs/msg/Imu', AXLES: 'sensor_msgs/msg/JointState',
         STATIC: 'sensor_msgs/msg/JointState'}


# -- a Foxglove WebSocket client ----------------------------------------------------------------

class FoxgloveClient:
    """Synchronous client: ``pump`` reads frames and files them by kind."""

    def __init__(self, url: str, subprotocol: str = SDK):
        # max_queue=None: frames are read off the socket as they come, never held back by
        # this client (so the SDK's backlog never drops for the test's sake)
        self.ws = connect(url, subprotocols=[subprotocol], open_timeout=TIMEOUT, max_size=None,
                          max_queue=None, legacy=True)
        self.server_info: dict | None = None
        self.channels: dict[str, dict] = {}          # topic -> advertised channel
        self.messages: dict[int, list[tuple[int, bytes]]] = {}   # subscription id -> frames
        self.times: list[int] = []
        self.states: list[tuple[str, int, float, bool]] = []    # playback state broadcasts
        self.answers: dict[str, tuple[str, int, float, bool]] = {}   # ... by request id
        self.other: list = []
        self._next_id = 1

    def close(self):
        self.ws.close()

    def pump(self, timeout: float) -> bool:
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return False
        if isinstance(frame, str):
            msg = json.loads(frame)
            if msg['op'] == 'serverInfo':
                self.server_info = msg
            elif msg['op'] == 'advertise':
                for ch in msg['channels']:
                    self.channels[ch['topic']] = ch
            else:
                self.other.append(msg)
        elif frame[0] == 1:
            sub_id, stamp = struct.unpack_from('<IQ', frame, 1)
            self.messages.setdefault(sub_id, []).append((stamp, bytes(frame[13:])))
        elif frame[0] == 2:
            self.times.append(struct.unpack_from('<Q', frame, 1)[0])
        elif frame[0] == 5:          # playback state: status, time, speed, did_seek, request id
            status, stamp, speed, did_seek, n = struct.unpack_from('<BQfBI', frame, 1)
            self.states.append((STATUS[status], stamp, speed, bool(did_seek)))
            if n:
                self.answers[bytes(frame[19:19 + n]).decode()] = self.states[-1]
        else:
            self.other.append(bytes(frame))
        return True

    def pump_for(self, seconds: float) -> None:
        """Read what comes for ``seconds`` (a client pausing between its requests)."""
        deadline = time.monotonic() + seconds
        while (left := deadline - time.monotonic()) > 0:
            self.pump(left)

    def pump_until(self, predicate, timeout: float = TIMEOUT) -> bool:
        deadline = time.monotonic() + timeout
        while not predicate():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.pump(min(left, 0.5))
        return True

    def control(self, command: str, speed: float, seek: int | None, request_id: str) -> tuple:
        """A playback control request (binary opcode 3: command, speed, had seek, seek time,
        request id); returns the playback state that answers it."""
        payload = struct.pack('<BBfBQI', 3, {'Play': 0, 'Pause': 1}[command], speed,
                              seek is not None, seek or 0, len(request_id))
        self.ws.send(payload + request_id.encode())
        assert self.pump_until(lambda: request_id in self.answers)
        return self.answers[request_id]

    def subscribe(self, *topics: str) -> list[int]:
        ids, subs = [], []
        for topic in topics:
            ids.append(self._next_id)
            subs.append({'id': self._next_id, 'channelId': self.channels[topic]['id']})
            self.messages[self._next_id] = []
            self._next_id += 1
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': subs}))
        return ids


@contextlib.contextmanager
def client_of(server, subprotocol: str = SDK):
    c = FoxgloveClient(server.url, subprotocol)
    try:
        yield c
    finally:
        c.close()


def wait_until(predicate, timeout: float = TIMEOUT, step: float = 0.01) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        threading.Event().wait(step)
    return bool(predicate())


def listening_addresses(port: int) -> set[str]:
    """Local addresses of the TCP sockets listening on ``port`` (from /proc/net/tcp, tcp6)."""
    out = set()
    for name in ('tcp', 'tcp6'):
        path = Path('/proc/net') / name
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state = fields[1], fields[3]
            addr, p = local.rsplit(':', 1)
            if state == '0A' and int(p, 16) == port:          # 0A = LISTEN
                raw = bytes.fromhex(addr)
                if len(raw) == 4:
                    out.add('.'.join(str(b) for b in raw[::-1]))
                else:
                    words = [raw[i:i + 4][::-1] for i in range(0, 16, 4)]
                    out.add(b''.join(words).hex())
    return out


# -- the bag ------------------------------------------------------------------------------------

def write_bag(path, n_imu: int):
    """A drive: seat IMU at 200 Hz, axles at 50 Hz, the static tire loads once (latched)."""
    from sensor_msgs.msg import Imu, JointState
    with BagWriter(path) as w:
        w.add_topic(IMU, TYPES[IMU], offered_qos=[qos.default_offer()])
        w.add_topic(AXLES, TYPES[AXLES], offered_qos=[qos.default_offer()])
        w.add_topic(STATIC, TYPES[STATIC],
                    offered_qos=[qos.default_offer('reliable', 'transient_local')])
        write_message(w, STATIC, JointState(name=['front_tire', 'rear_tire'],
                                           effort=[2000.0, 2500.0]), T0)
        for i in range(n_imu):
            t = T0 + 1_000_000 + i * IMU_DT
            m = Imu()
            m.header.frame_id = 'seat'
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t, 10**9)
            m.linear_acceleration.z = 9.81 + 0.01 * i
            write_message(w, IMU, m, t)
            if i % AXLES_EVERY == 0:
                write_message(w, AXLES, JointState(name=['front_suspension', 'rear_suspension'],
                                                  position=[1e-3 * i, -1e-3 * i]), t + 1)
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp('view') / 'drive', IMU_N)


@pytest.fixture(scope='module')
def long_bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp('view') / 'long_drive', LONG_IMU_N)


def recorded(path, topic) -> list[tuple[int, bytes]]:
    """(log time, CDR bytes) of every message of ``topic``, read by rosbags."""
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        connections = [c for c in r.connections if c.topic == topic]
        return [(t, bytes(raw)) for _, t, raw in r.messages(connections=connections)]


def recorded_counts(path) -> dict[str, int]:
    from rosbags.rosbag2 import Reader
    with Reader(path) as r:
        return {c.topic: c.msgcount for c in r.connections}


def test_bag_channels_and_every_message_in_order(bag):
    """One channel subscribed of three: playback starts ``settle`` after that subscription;
    after the end, the last client gone, the next one gets the bag from its start again."""
    expected = recorded(bag, IMU)
    assert len(expected) == IMU_N
    server = view.serve_bag(bag, port=0, rate=2.0, settle=0.3)
    try:
        assert server.host == '127.0.0.1'
        with client_of(server) as c:
            assert c.ws.subprotocol == SDK
            assert c.pump_until(lambda: c.server_info is not None and len(c.channels) == 3)
            info = c.server_info
            assert {'time', 'playbackControl'} <= set(info['capabilities'])
            end = max(expected[-1][0], recorded(bag, AXLES)[-1][0])
            assert info['dataStartTime'] == {'sec': T0 // 10**9, 'nsec': T0 % 10**9}
            assert info['dataEndTime'] == {'sec': end // 10**9, 'nsec': end % 10**9}
            for topic, type_name in TYPES.items():
                ch = c.channels[topic]
                assert ch['encoding'] == 'cdr'
                assert ch['schemaEncoding'] == 'ros2msg'
                assert ch['schemaName'] == type_name
                assert ch['schema'] == message_definition(type_name)[1]
            sub, = c.subscribe(IMU)
            assert c.pump_until(lambda: len(c.messages[sub]) >= IMU_N)
            assert wait_until(lambda: server.status.name == 'Ended')
            # the server sent exactly the bag's messages, and the client has every one of them
            assert server.sent[IMU] == IMU_N
            assert server.sent[AXLES] == -(-IMU_N // AXLES_EVERY)
            assert c.messages[sub] == expected
            assert c.pump_until(lambda: c.states and c.states[-1][0] == 'Ended')
            status, stamp, speed, did_seek = c.states[0]           # after the settle
            assert (status, speed, did_seek) == ('Playing', 2.0, False) and T0 <= stamp <= end
            assert c.states[-1] == ('Ended', end, 2.0, False)
            assert c.times, 'no server time broadcast'
            assert c.times == sorted(c.times)
            assert T0 <= c.times[0] and c.times[-1] <= end
        assert wait_until(lambda: server.clients == 0 and server.status.name == 'Paused')
        assert server.bag_time() == T0 and server.passes == 1
        with client_of(server) as c:
            assert c.pump_until(lambda: len(c.channels) == 3)
            sub, = c.subscribe(IMU)
            assert c.pump_until(lambda: len(c.messages[sub]) >= IMU_N)
            assert wait_until(lambda: server.status.name == 'Ended')
            assert c.messages[sub] == expected and server.passes == 2
    finally:
        server.stop()
    server.stop()                                  # idempotent


def test_bag_client_subscribing_one_by_one_gets_every_message_from_the_first(bag):
    """The ws-protocol client's way: a subscribe op per channel, with pauses between; playback
    waits (``settle`` longer than the test) and starts once every channel is subscribed."""
    counts = recorded_counts(bag)
    expected = {t: recorded(bag, t) for t in TYPES}
    assert {t: len(m) for t, m in expected.items()} == {t: counts[t] for t in TYPES}
    server = view.serve_bag(bag, port=0, rate=2.0, settle=TIMEOUT)
    try:
        with client_of(server) as c:
            assert c.pump_until(lambda: len(c.channels) == 3)
            subs = {}
            for topic in (STATIC, AXLES, IMU):
                assert server.status.name == 'Paused' and server.bag_time() == T0
                subs[topic], = c.subscribe(topic)
                assert wait_until(lambda: server.subscriber_count(topic) == 1)
                c.pump_for(0.2)
            assert c.pump_until(lambda: all(len(c.messages[subs[t]]) >= counts[t]
                                            for t in TYPES))
            assert wait_until(lambda: server.status.name == 'Ended')
            assert c.pump_until(lambda: c.states and c.states[-1][0] == 'Ended')
            for topic in TYPES:
                assert c.messages[subs[topic]] == expected[topic], topic
                assert server.sent[topic] == counts[topic]
            assert c.states[0][0] == 'Playing'
    finally:
        server.stop()


def test_a_ros1_bag_is_served_as_ros2(tmp_path):
    """A ROS 1 bag (written by rosbags, ROS 1 serialisation): channels under the ROS 2 type
    names with their ROS 2 definitions, and every message as CDR that rclpy decodes to the
    values written."""
    import numpy as np
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore
    from sensor_msgs.msg import Imu
    store = get_typestore(Stores.ROS1_NOETIC)
    T = store.types
    path = tmp_path / 'drive.bag'
    with Writer(path) as w:
        conn = w.add_connection(IMU, TYPES[IMU], typestore=store)
        for i in range(IMU_N):
            sec, nsec = divmod(T0 + i * IMU_DT, 10**9)
            v = T['geometry_msgs/msg/Vector3']
            m = T['sensor_msgs/msg/Imu'](
                header=T['std_msgs/msg/Header'](seq=i, stamp=T['builtin_interfaces/msg/Time'](sec=sec, nanosec=nsec),
                                                frame_id='seat'),
                orientation=T['geometry_msgs/msg/Quaternion'](0.0, 0.0, 0.0, 1.0),
                orientation_covariance=np.zeros(9), angular_velocity=v(0.0, 0.0, 0.0),
                angular_velocity_covariance=np.zeros(9), linear_acceleration=v(0.0, 0.0, 9.81 + 0.01 * i),
                linear_acceleration_covariance=np.zeros(9))
            w.write(conn, T0 + i * IMU_DT, store.serialize_ros1(m, TYPES[IMU]))
    server = view.serve_bag(path, port=0, rate=4.0)
    try:
        with client_of(server) as c:
            assert c.pump_until(lambda: c.server_info is not None and IMU in c.channels)
            ch = c.channels[IMU]
            assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName']) == ('cdr', 'ros2msg', TYPES[IMU])
            assert ch['schema'] == message_definition(TYPES[IMU])[1]
            sub, = c.subscribe(IMU)
            assert c.pump_until(lambda: len(c.messages[sub]) >= IMU_N)
        got = [deserialize_message(data, Imu) for _, data in c.messages[sub]]
        assert [stamp for stamp, _ in c.messages[sub]] == [T0 + i * IMU_DT for i in range(IMU_N)]
        assert [m.linear_acceleration.z for m in got] == [9.81 + 0.01 * i for i in range(IMU_N)]
        assert {m.header.frame_id for m in got} == {'seat'}
    finally:
        server.stop()


def test_viewer_joining_mid_bag_gets_every_message_from_its_join_on(long_bag):
    """A second client (offering only the older subprotocol name) joins while the bag plays:
    from its join on it gets every message, in order, none twice, and the latched message
    once; the first client's stream is not touched by the join."""
    expected = {t: recorded(long_bag, t) for t in TYPES}
    server = view.serve_bag(long_bag, port=0, rate=2.0, settle=TIMEOUT)
    try:
        with client_of(server) as a, client_of(server, LEGACY) as b:
            assert b.ws.subprotocol == LEGACY
            assert a.pump_until(lambda: len(a.channels) == 3)
            assert b.pump_until(lambda: len(b.channels) == 3)
            subs_a = {t: a.subscribe(t)[0] for t in TYPES}
            assert a.pump_until(lambda: len(a.messages[subs_a[IMU]]) >= LONG_IMU_N // 4)
            assert server.status.name == 'Playing'
            before = dict(server.sent)
            subs_b = dict(zip((IMU, AXLES, STATIC), b.subscribe(IMU, AXLES, STATIC)))
            assert wait_until(lambda: all(server.subscriber_count(t) == 2 for t in TYPES))
            after = dict(server.sent)
            assert wait_until(lambda: server.status.name == 'Ended')
            for c, subs in ((a, subs_a), (b, subs_b)):
                assert c.pump_until(lambda: all(
                    c.messages[subs[t]][-1:] == expected[t][-1:] for t in (IMU, AXLES)))
            assert a.pump_until(lambda: a.states and a.states[-1][0] == 'Ended')
            for topic in TYPES:
                assert a.messages[subs_a[topic]] == expected[topic], topic
            for topic in (IMU, AXLES):
                got = b.messages[subs_b[topic]]
                k = len(expected[topic]) - len(got)
                assert before[topic] <= k <= after[topic], topic
                assert 0 < k < len(expected[topic]), topic                   # mid-bag
                assert got == expected[topic][k:], topic
            assert b.messages[subs_b[STATIC]] == expected[STATIC]   # latched: sent at the join
            assert server.info()['legacy_clients'] == 1
            # its protocol has no playback control: neither offered nor a state sent to it
            assert 'playbackControl' not in b.server_info['capabilities']
            assert b.states == [] and b.other == [] and a.states[-1][0] == 'Ended'
    finally:
        server.stop()


def test_subprotocols_both_names_accepted_others_refused(bag):
    server = view.serve_bag(bag, port=0, start_paused=True, topics=[IMU])
    try:
        for offered, chosen in (([SDK], SDK), ([LEGACY], LEGACY), ([LEGACY, SDK], SDK),
                                (['x.v1', LEGACY], LEGACY)):
            with connect(server.url, subprotocols=offered, open_timeout=TIMEOUT) as ws:
                assert ws.subprotocol == chosen, offered
                assert json.loads(ws.recv(timeout=TIMEOUT))['op'] == 'serverInfo'
        for offered in (None, ['foxglove.websocket.v2']):
            with pytest.raises(InvalidStatus) as refused:
                connect(server.url, subprotocols=offered, open_timeout=TIMEOUT)
            assert refused.value.response.status_code == 400, offered
        assert wait_until(lambda: server.clients == 0)
    finally:
        server.stop()


def test_handshake_shim_renames_the_subprotocol_only():
    request = (b'GET / HTTP/1.1\r\nHost: x\r\nsec-websocket-protocol: a, foxglove.websocket.v1'
               b'\r\nSec-WebSocket-Key: k\r\nSec-WebSocket-Protocol: b\r\n\r\n')
    rewritten, legacy = view.upgrade_request_for_sdk(request)
    assert legacy and rewritten == (b'GET / HTTP/1.1\r\nHost: x\r\nSec-WebSocket-Key: k\r\n'
                                    b'Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n')
    for unchanged in (request.replace(b'a, ', b'foxglove.sdk.v1, '),
                      b'GET / HTTP/1.1\r\nHost: x\r\n\r\n'):
        assert view.upgrade_request_for_sdk(unchanged) == (unchanged, False)
    answer = (b'HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Accept: z\r\n'
              b'sec-websocket-protocol: foxglove.sdk.v1\r\n\r\n')
    assert view.upgrade_answer_for_client(answer) == (
        b'HTTP/1.1 101 Switching Protocols\r\nSec-WebSocket-Accept: z\r\n'
        b'Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n')
    refused = b'HTTP/1.1 400 Bad Request\r\ncontent-length: 3\r\n\r\n'
    assert view.upgrade_answer_for_client(refused) == refused


def test_bag_seek_resends_latched_and_plays_from_there(bag):
    axles = recorded(bag, AXLES)
    static = recorded(bag, STATIC)
    assert len(static) == 1 and static[0][0] == T0
    mid = axles[len(axles) // 2][0]
    server = view.serve_bag(bag, port=0, rate=4.0, start_paused=True)
    try:
        with client_of(server) as c:
            assert c.pump_until(lambda: len(c.channels) == 3)
            sub_static, sub_axles = c.subscribe(STATIC, AXLES)
            assert wait_until(lambda: server.subscriber_count(STATIC) == 1
                              and server.subscriber_count(AXLES) == 1)
            assert server.status.name == 'Paused' and server.bag_time() == T0
            server.seek(mid)
            assert server.bag_time() == mid
            # the latched message before the new position comes again, and only it
            assert c.pump_until(lambda: len(c.messages[sub_static]) == 1)
            assert c.messages[sub_static] == static
            server.play()
            want = [m for m in axles if m[0] >= mid]
            assert c.pump_until(lambda: len(c.messages[sub_axles]) >= len(want))
            assert wait_until(lambda: server.status.name == 'Ended')
            assert server.sent[AXLES] == len(want)
            assert c.messages[sub_axles] == want
            assert c.messages[sub_static] == static
    finally:
        server.stop()


def test_bag_loop_starts_again(bag):
    expected = recorded(bag, IMU)
    server = view.serve_bag(bag, port=0, rate=8.0, loop=True, topics=[IMU])
    try:
        assert server.topics == [IMU]
        with client_of(server) as c:
            assert c.pump_until(lambda: IMU in c.channels)
            sub, = c.subscribe(IMU)
            assert c.pump_until(lambda: len(c.messages[sub]) >= IMU_N + 3)
            assert c.messages[sub][:IMU_N + 3] == expected + expected[:3]
            assert server.passes >= 1
    finally:
        server.stop()


def test_playback_control_requests(bag):
    """Foxglove's play / pause / seek / speed requests; the state answering one goes to every
    client, with the request's id."""
    server = view.serve_bag(bag, port=0, start_paused=True)
    try:
        with client_of(server) as c, client_of(server) as other:
            assert c.pump_until(lambda: c.server_info is not None)
            assert other.pump_until(lambda: other.server_info is not None)
            target = T0 + 300_000_000
            assert c.control('Pause', 0.5, target, 'r1') == ('Paused', target, 0.5, True)
            assert server.bag_time() == target and server.rate == 0.5
            assert other.pump_until(lambda: 'r1' in other.answers)
            assert other.answers['r1'] == c.answers['r1']
            # clamped to the bag; a speed of 0 keeps the rate
            assert c.control('Pause', 0.0, T0 - 10**9, 'r2') == ('Paused', T0, 0.5, True)
            status, _, speed, did_seek = c.control('Play', 50.0, None, 'r3')
            assert (status, speed, did_seek) == ('Playing', 50.0, False)
            assert wait_until(lambda: server.status.name == 'Ended')
            status, _, _, did_seek = c.control('Play', 50.0, None, 'r4')   # from the start
            assert status == 'Playing' and did_seek
            assert wait_until(lambda: server.passes == 2)
    finally:
        server.stop()


def test_serves_loopback_only_and_stops(bag):
    server = view.serve_bag(bag, port=0)
    port = server.port
    try:
        assert listening_addresses(port) == {'127.0.0.1'}
        assert server.url == f'ws://127.0.0.1:{port}'
    finally:
        server.stop()
    assert wait_until(lambda: not listening_addresses(port))
    with pytest.raises(OSError):
        FoxgloveClient(f'ws://127.0.0.1:{port}')


def test_bag_errors(bag, tmp_path):
    with pytest.raises(ValueError, match='not in the bag'):
        view.serve_bag(bag, port=0, topics=['/nope'])
    with pytest.raises(ValueError):
        view.serve_bag(tmp_path, port=0)
    with pytest.raises(ValueError, match='rate'):
        view.serve_bag(bag, port=0, rate=0)
    server = view.serve_bag(bag, port=0)
    try:
        with pytest.raises(OSError, match='cannot serve'):
            view.serve_bag(bag, port=server.port)
    finally:
        server.stop()


# -- the live graph -----------------------------------------------------------------------------

@contextlib.contextmanager
def ros_node(name):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    context = Context()
    rclpy.init(context=context)
    node = Node(name, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        context.try_shutdown()


def spin_until(executor, predicate, timeout: float = TIMEOUT) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return bool(predicate())


def test_graph_forwards_every_published_message():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Imu, JointState

    from ridecomfort_ros.messages import serialize
    n = 50
    with ros_node('view_test_publisher') as (node, executor):
        imu_pub = node.create_publisher(
            Imu, IMU, QoSProfile(depth=n, history=HistoryPolicy.KEEP_ALL,
                                 reliability=ReliabilityPolicy.RELIABLE))
        static_pub = node.create_publisher(
            JointState, STATIC, QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                           durability=DurabilityPolicy.TRANSIENT_LOCAL))
        static = serialize(JointState(name=['front_tire', 'rear_tire'], effort=[1.0, 2.0]))
        static_pub.publish(static)
        server = view.serve_graph(port=0, discovery_period=0.2)
        try:
            assert server.host == '127.0.0.1'
            assert listening_addresses(server.port) == {'127.0.0.1'}
            assert wait_until(lambda: IMU in server.topics and STATIC in server.topics)
            assert spin_until(executor, lambda: imu_pub.get_subscription_count() >= 1)
            # the latched message reached the server before any client: it is kept for them
            assert wait_until(lambda: server.received[STATIC] == 1)
            with client_of(server) as c:
                assert c.pump_until(lambda: IMU in c.channels and STATIC in c.channels)
                assert 'time' in c.server_info['capabilities']
                ch = c.channels[IMU]
                assert (ch['encoding'], ch['schemaEncoding'], ch['schemaName']) == \
                    ('cdr', 'ros2msg', TYPES[IMU])
                assert ch['schema'] == message_definition(TYPES[IMU])[1]
                sub, sub_static = c.subscribe(IMU, STATIC)
                assert wait_until(lambda: server.subscriber_count(IMU) == 1)
                assert c.pump_until(lambda: len(c.messages[sub_static]) == 1)
                assert c.messages[sub_static][0][1] == static
                sent = []
                for i in range(n):
                    m = Imu()
                    m.header.frame_id = 'seat'
                    m.linear_acceleration.z = 9.81 + i
                    data = serialize(m)
                    imu_pub.publish(data)
                    sent.append(data)
                assert c.pump_until(lambda: len(c.messages[sub]) >= n)
                assert wait_until(lambda: server.received[IMU] == n)
                got = c.messages[sub]
                assert [p for _, p in got] == sent
                assert [deserialize_message(p, Imu).linear_acceleration.z for _, p in got] == \
                    [9.81 + i for i in range(n)]
                stamps = [t for t, _ in got]
                assert stamps == sorted(stamps) and stamps[0] > 0
                assert len(c.messages[sub_static]) == 1
                assert c.pump_until(lambda: len(c.times) >= 2)
                # a second client (the older subprotocol name) joins while the seat streams:
                # from its join on it gets every message, none twice; the first one all
                with client_of(server, LEGACY) as late:
                    assert late.pump_until(lambda: IMU in late.channels)
                    stop = threading.Event()
                    streamed = []

                    def stream():
                        while not stop.is_set():
                            m = Imu()
                            m.header.frame_id = 'seat'
                            m.linear_acceleration.z = float(len(streamed))
                            streamed.append(serialize(m))
                            imu_pub.publish(streamed[-1])
                            stop.wait(0.005)
                    publisher = threading.Thread(target=stream)
                    publisher.start()
                    try:
                        assert wait_until(lambda: server.received[IMU] >= n + 100)
                        before = server.received[IMU] - n
                        late_sub, late_static = late.subscribe(IMU, STATIC)
                        assert wait_until(lambda: server.subscriber_count(IMU) == 2)
                        after = server.received[IMU] - n
                        assert late.pump_until(lambda: len(late.messages[late_sub]) >= 100)
                    finally:
                        stop.set()
                        publisher.join()
                    total = len(streamed)
                    assert wait_until(lambda: server.received[IMU] == n + total)
                    assert c.pump_until(lambda: len(c.messages[sub]) >= n + total)
                    assert [p for _, p in c.messages[sub]] == sent + streamed
                    assert late.pump_until(
                        lambda: [p for _, p in late.messages[late_sub][-1:]] == streamed[-1:])
                    got = [p for _, p in late.messages[late_sub]]
                    k = total - len(got)
                    assert before <= k <= after and got == streamed[k:]
                    assert [p for _, p in late.messages[late_static]] == [static]
                    assert len(c.messages[sub_static]) == 1       # not sent again to the first
                # a topic that appears later is discovered and advertised to the connected client
                from diagnostic_msgs.msg import DiagnosticArray
                node.create_publisher(DiagnosticArray, '/diagnostics', 10)
                assert c.pump_until(lambda: '/diagnostics' in c.channels)
                assert c.channels['/diagnostics']['schemaName'] == \
                    'diagnostic_msgs/msg/DiagnosticArray'
        finally:
            server.stop()
        server.stop()


# -- the command line, as a process -------------------------------------------------------------

def _start_view(*args):
    proc = subprocess.Popen([sys.executable, '-m', 'ridecomfort.cli', 'view', *args, '--port', '0', '--json'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=os.environ.copy())
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=lambda: [lines.put(x) for x in proc.stderr], daemon=True).start()
    deadline = time.monotonic() + TIMEOUT
    seen = []
    while time.monotonic() < deadline:
        try:
            line = lines.get(timeout=0.5)
        except queue.Empty:
            if proc.poll() is not None:
                break
            continue
        seen.append(line)
        if 'serving ws://' in line:
            return proc, line.split('serving ')[1].split()[0]
    proc.kill()
    proc.wait()
    raise AssertionError('ridecomfort view did not start:\n' + ''.join(seen))


@pytest.mark.parametrize('mode, sig', [('bag', signal.SIGTERM), ('graph', signal.SIGINT)])
def test_process_stops_cleanly_on_signals(bag, mode, sig):
    args = [str(bag), '--loop'] if mode == 'bag' else ['--prefixes', '/view_test_nothing']
    proc, url = _start_view(*args)
    try:
        c = FoxgloveClient(url)
        try:
            assert c.pump_until(lambda: c.server_info is not None)
        finally:
            c.close()
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0
    summary = json.loads(out)
    assert summary['mode'] == mode and summary['error'] is None


def test_cli_flags():
    import argparse

    from ridecomfort.commands import view as view_command
    parser = argparse.ArgumentParser(prog='ridecomfort')
    view_command.register(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['view', 'bags/drive1', '--rate', '2', '--loop', '--topics',
                              '/vehicle/seat/imu, /tf', '--port', '0'])
    assert args.func is view_command.cmd_view
    assert (args.bag, args.rate, args.loop, args.topics, args.port, args.host) == \
        ('bags/drive1', 2.0, True, ['/vehicle/seat/imu', '/tf'], 0, '127.0.0.1')
    assert args.settle == view.DEFAULT_SETTLE_S
    args = parser.parse_args(['view', '--prefixes', '/vehicle,/comfort', '--settle', '0'])
    assert args.bag is None and args.prefixes == ['/vehicle', '/comfort'] and args.settle == 0
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    text = ' '.join(subparsers.choices['view'].format_help().split())
    assert f'subprotocols accepted: {SDK}' in text and LEGACY in text


# -- the layout ---------------------------------------------------------------------------------

def _leaves(node):
    if isinstance(node, str):
        return [node]
    return _leaves(node['first']) + _leaves(node['second'])


def test_layout_is_an_importable_foxglove_layout():
    import dataclasses

    import foxglove.layouts as fl
    layout = json.loads(view.layout_path().read_text())
    # the app's exported-layout form, what "Import from file..." takes
    assert {'configById', 'layout', 'globalVariables', 'userNodes', 'playbackConfig'} <= \
        set(layout)
    panels = layout['configById']
    leaves = _leaves(layout['layout'])
    assert sorted(leaves) == sorted(panels) and len(set(leaves)) == len(leaves)

    def keys(cls):
        return {v for v in cls()._to_dict()} if all(
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            for f in dataclasses.fields(cls)) else None

    plot_keys = keys(fl.PlotConfig) | {'foxglovePanelTitle'}
    series_keys = keys(fl.PlotSeries)
    plotted = set()
    for pid, cfg in panels.items():
        if pid.startswith('Plot!'):
            assert set(cfg) <= plot_keys, set(cfg) - plot_keys
            for s in cfg['paths']:
                assert set(s) <= series_keys, set(s) - series_keys
                plotted.add(s['value'])
    assert plotted == {
        '/comfort/seat.aw', '/comfort/seat.running_rms', '/comfort/seat.mtvv',
        '/comfort/safety.front.rdl_rms', '/comfort/safety.rear.rdl_rms',
        '/comfort/safety.front.deflection_rms', '/comfort/safety.rear.deflection_rms',
        '/vehicle/seat/imu.linear_acceleration.z'}

    three_d = [cfg for pid, cfg in panels.items() if pid.startswith('3D!')]
    assert len(three_d) == 1
    cfg = three_d[0]
    assert set(cfg) <= keys(fl.ThreeDeeConfig) | {'foxglovePanelTitle'}
    assert cfg['fixedFrame'] == 'road' and cfg['followTf'] == 'base_link'
    assert cfg['followMode'] in ('follow-pose', 'follow-position', 'follow-heading')
    assert set(cfg['cameraState']) <= keys(fl.ThreeDeeCameraState)
    assert set(cfg['scene']) <= keys(fl.BaseRendererSceneSettings)
    assert set(cfg['scene']['transforms']) <= keys(fl.BaseRendererTransforms)
    frames = {'base_link', 'seat', 'front_axle', 'rear_axle'}
    assert {f'frame:{f}' for f in frames} <= set(cfg['transforms'])
    for settings in cfg['transforms'].values():
        assert set(settings) <= keys(fl.BaseRendererLayerSettingsTransform)
    for layer in cfg['layers'].values():
        assert set(layer) <= keys(fl.BaseRendererGridLayerSettings) | {'layerId'}
