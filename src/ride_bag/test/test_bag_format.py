"""ride_bag format code: message definitions, type hashes, QoS YAML, metadata.yaml, exact CDR.

Also holds the helpers the other ``test_bag_*`` modules share (sample suite messages,
field-by-field comparison against rosbags, a private ROS context, process cleanup).
References: rosbags 0.11.9 (its typestore's RIHS01 hashing and CDR serialiser) and the
rosidl type descriptions installed with the message packages.
"""

from __future__ import annotations

import array
import contextlib
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from ride_bag import definitions, qos
from ride_bag import metadata as md
from ridecomfort_ros import messages, profiles
from ridecomfort_ros.messages import write_message

VENV_BIN = Path(sys.executable).parent


# -- shared helpers ---------------------------------------------------------------------------

def rosbags_store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def sample_messages(n_imu: int = 50, t0_ns: int = 1_700_000_000_000_000_000):
    """The suite's topics with a few messages each: {topic: (type, [(log_ns, msg), ...])}."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path as PathMsg
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import String
    rng = np.random.default_rng(7)
    out = {}

    def stamp(msg, t):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)

    imu = []
    for i in range(n_imu):
        t = t0_ns + i * 5_000_000
        m = Imu()
        stamp(m, t)
        m.header.frame_id = 'seat_imu_link'
        m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w = rng.normal(size=4)
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = rng.normal(size=3)
        a = rng.normal(size=3) + (0, 0, 9.81)
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a
        m.orientation_covariance = rng.normal(size=9).tolist()
        m.linear_acceleration_covariance = rng.normal(size=9).tolist()
        imu.append((t + 100_000, m))
    out['/vehicle/seat/imu'] = ('sensor_msgs/msg/Imu', imu)
    state = []
    for i in range(10):
        t = t0_ns + i * 25_000_000
        m = JointState()
        stamp(m, t)
        m.name = ['z_body', 'pitch', 'z_seat', 'z_front', 'z_rear']
        m.position = rng.normal(size=5).tolist()
        m.velocity = rng.normal(size=5).tolist()
        state.append((t + 200_000, m))
    out['/vehicle/state'] = ('sensor_msgs/msg/JointState', state)
    axles = []
    for i in range(5):   # positions only: serialize_message's buffer is 8 bytes too long
        m = JointState()
        m.name = ['front', 'rear']
        m.position = [float(i), -float(i)]
        axles.append((t0_ns + i * 50_000_000 + 300_000, m))
    out['/vehicle/axles'] = ('sensor_msgs/msg/JointState', axles)
    load = JointState()
    load.name, load.effort = ['front', 'rear'], [4200.5, 3900.25]
    out['/vehicle/static_tire_load'] = ('sensor_msgs/msg/JointState', [(t0_ns + 1, load)])
    road = PathMsg()
    road.header.frame_id = 'map'
    for k in range(50):
        p = PoseStamped()
        p.header.frame_id = 'map'
        p.pose.position.x, p.pose.position.z = 0.05 * k, 0.001 * math.sin(k)
        p.pose.orientation.w = 1.0
        road.poses.append(p)
    out['/road/profile'] = ('nav_msgs/msg/Path', [(t0_ns + 2, road)])
    clocks = []
    for i in range(5):
        c = Clock()
        c.clock.sec, c.clock.nanosec = 10 + i, 500
        clocks.append((t0_ns + i * 10_000_000 + 3, c))
    out['/clock'] = ('rosgraph_msgs/msg/Clock', clocks)
    diag = DiagnosticArray()
    diag.status = [DiagnosticStatus(level=b'\x01', name='iso2631', message='ok',
                                    values=[KeyValue(key='a_w_z', value='0.412')])]
    out['/comfort/metrics'] = ('diagnostic_msgs/msg/DiagnosticArray', [(t0_ns + 4, diag)])
    out['/suspension_optimizer/progress'] = ('std_msgs/msg/String', [
        (t0_ns + 5 + i, String(data=f'iteration {i} ü')) for i in range(3)])
    out['/suspension_optimizer/result'] = ('std_msgs/msg/String', [
        (t0_ns + 9, String(data='{"k_front": 21000}'))])
    return out


def write_samples(writer, samples, offers=None):
    """Add the topics and write every message in log-time order (publish time 50 us earlier)."""
    for topic, (type_name, items) in samples.items():
        writer.add_topic(topic, type_name, offered_qos=(offers or {}).get(topic, [qos.default_offer()]))
    flat = sorted(((log, topic, msg) for topic, (_, items) in samples.items()
                   for log, msg in items), key=lambda x: x[0])
    for log, topic, msg in flat:
        write_message(writer, topic, msg, log, log - 50_000)
    return flat


def assert_same(ours, theirs, path='msg'):
    """Field-by-field equality of an rclpy message and a rosbags-decoded message."""
    if hasattr(type(ours), 'get_fields_and_field_types'):
        for name in type(ours).get_fields_and_field_types():
            assert hasattr(theirs, name), f'{path}.{name} missing in rosbags message'
            assert_same(getattr(ours, name), getattr(theirs, name), f'{path}.{name}')
        return
    if isinstance(ours, (list, tuple, array.array, np.ndarray)):
        theirs_seq = list(theirs) if not isinstance(theirs, (bytes, np.ndarray)) else theirs
        if isinstance(ours, (array.array, np.ndarray)) or isinstance(theirs, np.ndarray):
            np.testing.assert_array_equal(np.asarray(ours), np.asarray(theirs_seq), err_msg=path)
            return
        assert len(ours) == len(theirs_seq), path
        for i, (a, b) in enumerate(zip(ours, theirs_seq)):
            assert_same(a, b, f'{path}[{i}]')
        return
    if isinstance(ours, bytes):   # byte/char fields: rclpy bytes, rosbags int
        ours = ours[0] if len(ours) == 1 else ours
    assert ours == theirs, f'{path}: {ours!r} != {theirs!r}'



def spin_until(executor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.02)
    return predicate()


@contextlib.contextmanager
def process(args, **kwargs):
    """Start a process with this environment; kill it (and reap it) whatever happens."""
    env = kwargs.pop('env', None) or os.environ.copy()
    p = subprocess.Popen([str(a) for a in args], env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, **kwargs)
    try:
        yield p
    finally:
        if p.poll() is None:
            p.kill()
        with contextlib.suppress(Exception):
            p.communicate(timeout=10)


def stop(p, sig=signal.SIGINT, timeout=15.0) -> tuple[int, str]:
    """Send ``sig`` to process ``p`` and return (exit code, output)."""
    if p.poll() is None:
        p.send_signal(sig)
    out, _ = p.communicate(timeout=timeout)
    return p.returncode, out


# -- definitions ------------------------------------------------------------------------------

SUITE_TYPES = ['sensor_msgs/msg/Imu', 'sensor_msgs/msg/JointState', 'nav_msgs/msg/Path',
               'rosgraph_msgs/msg/Clock', 'diagnostic_msgs/msg/DiagnosticArray',
               'std_msgs/msg/String', 'geometry_msgs/msg/PoseStamped',
               'std_msgs/msg/Float64MultiArray', 'geometry_msgs/msg/WrenchStamped']


def _msg_headers(text):
    return [line for line in text.split('\n') if line.startswith(('MSG: ', 'IDL: '))]


def test_imu_definition_is_rosbag2_concatenation():
    enc, text = definitions.message_definition('sensor_msgs/msg/Imu')
    assert enc == 'ros2msg'
    root = (Path(sys.prefix) / 'share/sensor_msgs/msg/Imu.msg').read_text()
    assert text.startswith(root)                  # root verbatim, no header line before it
    assert _msg_headers(text) == ['MSG: geometry_msgs/Quaternion', 'MSG: geometry_msgs/Vector3',
                                  'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert '\n\n' + '=' * 80 + '\nMSG: geometry_msgs/Quaternion\n' in text
    _, pose = definitions.message_definition('geometry_msgs/msg/PoseStamped')
    assert _msg_headers(pose) == ['MSG: geometry_msgs/Pose', 'MSG: geometry_msgs/Point',
                                  'MSG: geometry_msgs/Quaternion', 'MSG: std_msgs/Header',
                                  'MSG: builtin_interfaces/Time']
    assert definitions.message_definition('sensor_msgs/Imu') == (enc, text)


@pytest.mark.parametrize('type_name', SUITE_TYPES)
def test_definition_hash_matches_rosidl(type_name):
    """rosbags parses our text and computes the same RIHS01 hash rosidl installed."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    enc, text = definitions.message_definition(type_name)
    assert enc == 'ros2msg'
    store = get_typestore(Stores.EMPTY)
    parts = text.split('\n' + '=' * 80 + '\n')
    types = dict(get_types_from_msg(parts[0], type_name))
    for part in parts[1:]:
        head, _, body = part.partition('\n')
        pkg, name = head.removeprefix('MSG: ').split('/')
        types.update(get_types_from_msg(body, f'{pkg}/msg/{name}'))
    store.register(types)
    expected = definitions.type_hash(type_name)
    assert expected.startswith('RIHS01_') and len(expected) == 7 + 64
    assert store.hash_rihs01(type_name) == expected


def test_idl_fallback_and_unknown_type(tmp_path, monkeypatch):
    share = tmp_path / 'share'
    (share / 'demo_pkg/msg').mkdir(parents=True)
    (share / 'demo_pkg/msg/Outer.idl').write_text(
        '#include "demo_pkg/msg/Inner.idl"\nmodule demo_pkg { module msg {\n'
        '  struct Outer { demo_pkg::msg::Inner inner; }; }; };\n')
    (share / 'demo_pkg/msg/Inner.idl').write_text(
        'module demo_pkg { module msg { struct Inner { double x; }; }; };\n')
    (share / 'demo_pkg/msg/Outer.msg').write_text('Inner inner\n')   # Inner.msg is missing
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path))
    enc, text = definitions.message_definition('demo_pkg/msg/Outer')
    assert enc == 'ros2idl'
    assert text.startswith('=' * 80 + '\nIDL: demo_pkg/msg/Outer\n#include')
    assert _msg_headers(text) == ['IDL: demo_pkg/msg/Outer', 'IDL: demo_pkg/msg/Inner']
    assert definitions.message_definition('nosuch_pkg/msg/Nothing') == ('', '')
    assert definitions.type_hash('nosuch_pkg/msg/Nothing') == ''
    # the AMENT_PREFIX_PATH entry comes first, sys.prefix last
    assert definitions.share_directories()[0] == share
    assert definitions.share_directories()[-1] == Path(sys.prefix) / 'share'


# -- QoS --------------------------------------------------------------------------------------

def test_offers_yaml_round_trip_and_v8_integers():
    offers = [qos.default_offer(), qos.default_offer('best_effort', 'transient_local')]
    text = qos.dump_offers(offers)
    assert not text.endswith('\n') and text.startswith('- history: unknown\n  depth: 0\n')
    assert qos.parse_offers(text) == offers
    assert qos.parse_offers(yaml.safe_load(text)) == offers
    assert qos.dump_offers([]) == '[]' and qos.parse_offers('[]') == [] and qos.parse_offers('') == []
    v8 = ('- history: 3\n  depth: 0\n  reliability: 2\n  durability: 1\n'
          '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
          '  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n'
          '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
          '  avoid_ros_namespace_conventions: false')
    (o,) = qos.parse_offers(v8)
    assert (o['history'], o['reliability'], o['durability'], o['liveliness']) == \
        ('unknown', 'best_effort', 'transient_local', 'automatic')
    assert o['deadline'] == qos.INFINITE            # Foxy-era "infinite" normalised
    # rosbags parses our channel string to the same profiles as our list form
    from rosbags.rosbag2.metadata import parse_qos
    from rosbags.rosbag2.storage_mcap import get_qos
    theirs = get_qos(_channel_metadata_bytes(text))
    assert theirs == parse_qos(qos.offers_to_yaml_list(offers))


def _channel_metadata_bytes(qos_text):
    import struct
    k, v = b'offered_qos_profiles', qos_text.encode()
    return struct.pack('<I', len(k)) + k + struct.pack('<I', len(v)) + v


def test_qos_from_rclpy_and_adaptation_rules():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    o = profiles.offer_from_profile(latched)
    assert (o['history'], o['depth'], o['reliability'], o['durability']) == \
        ('keep_last', 1, 'reliable', 'transient_local')
    sensor = profiles.offer_from_profile(qos_profile_sensor_data)
    req = profiles.profile_from_offer(qos.adapted_request([o, o], 1000))
    assert req.reliability == ReliabilityPolicy.RELIABLE
    assert req.durability == DurabilityPolicy.TRANSIENT_LOCAL and req.depth == 1000
    mixed = profiles.profile_from_offer(qos.adapted_request([o, sensor], 1000))
    assert mixed.reliability == ReliabilityPolicy.BEST_EFFORT
    assert mixed.durability == DurabilityPolicy.VOLATILE
    play = profiles.profile_from_offer(qos.adapted_offer([o], 10))
    assert play.reliability == ReliabilityPolicy.RELIABLE
    assert play.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profiles.profile_from_offer(qos.adapted_offer([sensor], 10)).reliability == \
        ReliabilityPolicy.BEST_EFFORT


# -- exact CDR ----------------------------------------------------------------------------------

def test_serialized_size_is_exact():
    """serialize() cuts rclpy's buffer to the CDR length rosbags computes for the message."""
    from rclpy.serialization import deserialize_message, serialize_message
    store = rosbags_store()
    for topic, (type_name, items) in sample_messages(n_imu=3).items():
        for _, msg in items:
            data = messages.serialize(msg)
            theirs = store.deserialize_cdr(data, type_name)
            assert len(store.serialize_cdr(theirs, type_name)) == len(data), topic
            assert deserialize_message(data, type(msg)) == msg
            assert len(serialize_message(msg)) >= len(data)
    from sensor_msgs.msg import JointState
    js = JointState(name=['a'], position=[1.0])
    assert len(serialize_message(js)) > messages.serialized_size(js)   # the rmw estimate pitfall


# -- metadata.yaml ------------------------------------------------------------------------------

def test_metadata_parse_versions():
    v4 = ("""rosbag2_bagfile_information:
  version: 4
  storage_identifier: sqlite3
  relative_file_paths: [old/old_0.db3]
  duration: {nanoseconds: 5}
  starting_time: {nanoseconds_since_epoch: 10}
  message_count: 2
  topics_with_message_count:
    - topic_metadata:
        name: /a
        type: std_msgs/msg/String
        serialization_format: cdr
        offered_qos_profiles: """
          '"- history: 3\\n  depth: 0\\n  reliability: 1\\n  durability: 2\\n'
          '  deadline:\\n    sec: 0\\n    nsec: 0\\n  lifespan:\\n    sec: 0\\n    nsec: 0\\n'
          '  liveliness: 1\\n  liveliness_lease_duration:\\n    sec: 0\\n    nsec: 0\\n'
          '  avoid_ros_namespace_conventions: false"\n'
          """      message_count: 2
  compression_format: ""
  compression_mode: ""
""")
    m = md.BagMetadata.from_yaml(v4)
    assert m.version == 4 and m.message_count == 2 and m.relative_file_paths == ['old/old_0.db3']
    assert m.topics[0].offered_qos_profiles[0]['reliability'] == 'reliable'
    assert m.topics[0].type_description_hash == '' and m.files == [] and m.custom_data is None
    v1 = md.BagMetadata.from_yaml('rosbag2_bagfile_information: {version: 1, '
                                  'storage_identifier: sqlite3, topics_with_message_count: []}')
    assert v1.version == 1 and v1.topics == [] and v1.starting_time_ns == md.INT64_MAX
    with pytest.raises(ValueError):
        md.BagMetadata.from_yaml('rosbag2_bagfile_information: [1, 2]')
    # our v9 text parses back to the same metadata and rosbags accepts its shape
    meta = md.BagMetadata(topics=[md.TopicMetadata('/x', 'std_msgs/msg/String',
                                                   offered_qos_profiles=[qos.default_offer()],
                                                   type_description_hash='RIHS01_00',
                                                   message_count=3)],
                          message_count=3, relative_file_paths=['b_0.mcap'],
                          files=[md.FileInformation('b_0.mcap', 5, 1, 3)], ros_distro='jazzy',
                          starting_time_ns=5, duration_ns=1)
    back = md.BagMetadata.from_yaml(meta.yaml_text())
    assert back == meta
    doc = yaml.safe_load(meta.yaml_text())['rosbag2_bagfile_information']
    assert list(doc) == ['version', 'storage_identifier', 'duration', 'starting_time',
                         'message_count', 'topics_with_message_count', 'compression_format',
                         'compression_mode', 'relative_file_paths', 'files', 'custom_data',
                         'ros_distro']
    assert isinstance(doc['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'],
                      list)
