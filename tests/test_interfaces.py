"""The interface packages built into the venv (tools/build_interfaces.sh) work over real DDS.

ride_comfort_interfaces (src/, an ament_cmake rosidl package) and, where the venv has no
tf2_msgs wheel, the vendored tf2_msgs (tools/vendor/): every message goes through a publisher
and a subscription of one private rclpy context with a distinctive value in every field, the
Optimize action runs through an rclpy.action server/client pair, and the definitions and RIHS01
type hashes that bags store are checked against an independent implementation (rosbags) and
against the hash a real Jazzy install announces for tf2_msgs/msg/TFMessage.
"""

from __future__ import annotations

import ctypes
import json
import math
from pathlib import Path
import sys

import pytest

try:
    from tf2_msgs.msg import TFMessage

    from ride_comfort_interfaces.action import Optimize
    from ride_comfort_interfaces.msg import AxleSafety, ComfortMetrics, Design, RideSafety
except ImportError as exc:          # a clear failure, not a skip: the suite needs them
    pytest.fail(f'interface packages not built into {sys.prefix} ({exc}): '
                'run tools/build_interfaces.sh', pytrace=False)

from rclpy.action import ActionClient, ActionServer
from rclpy.node import Node
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosidl_parser.definition import AbstractNestedType, AbstractString, Array, BasicType, NamespacedType

from ride_bag.definitions import SEPARATOR, message_definition, type_hash
from ridecomfort_ros.testing import ros_graph

# The hash a real ROS 2 Jazzy graph announces for /tf and /tf_static (type_description of
# tf2_msgs 0.36 over geometry_msgs 5.3), e.g. in the topic endpoints of `ros2 topic info -v`.
REAL_TF_MESSAGE_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'

MESSAGES = [ComfortMetrics, AxleSafety, RideSafety, Design, TFMessage]
QOS = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE,
                 durability=QoSDurabilityPolicy.VOLATILE)


# --- distinctive values for every field ------------------------------------------------------

_INTEGER_RANGES = {**{f'uint{b}': (0, 2**b - 1) for b in (8, 16, 32, 64)},
                   **{f'int{b}': (-2**(b - 1), 2**(b - 1) - 1) for b in (8, 16, 32, 64)}}


def _message_class(t: NamespacedType):
    module = __import__('.'.join(t.namespaces), fromlist=[t.name])
    return getattr(module, t.name)


def _value(t, seed: int):
    """A value of rosidl type ``t`` that no other field of the message shares and that no
    narrower wire type would carry (integers near their type's top, floats with fractions)."""
    if isinstance(t, BasicType):
        if t.typename in _INTEGER_RANGES:
            lo, hi = _INTEGER_RANGES[t.typename]
            return hi - seed if t.typename.startswith('u') else lo + seed
        if t.typename in ('double', 'float'):
            return seed + 0.375 if t.typename == 'float' else seed * 1.0e3 + 1.0 / 3.0
        if t.typename == 'boolean':
            return True
        if t.typename == 'octet':
            return bytes([seed % 256])
        raise AssertionError(f'no test value for {t.typename}')
    if isinstance(t, AbstractString):
        return f'value {seed}: \u00e4 {"x" * seed}'
    if isinstance(t, NamespacedType):
        return filled(_message_class(t), seed)
    if isinstance(t, AbstractNestedType) and not isinstance(t, Array):
        return [_value(t.value_type, seed + k) for k in range(3)]
    raise AssertionError(f'no test value for {t}')


def filled(cls, seed: int = 1):
    """An instance of ``cls`` whose every field (recursively) is set to a distinctive value."""
    msg = cls()
    for k, (name, t) in enumerate(zip(msg.get_fields_and_field_types(), cls.SLOT_TYPES)):
        setattr(msg, name, _value(t, seed + 7 * k + 1))
    return msg


def fields_equal(a, b, path='') -> list[str]:
    """Names of the fields (dotted, recursive) where ``a`` and ``b`` differ."""
    out = []
    for name in a.get_fields_and_field_types():
        x, y = getattr(a, name), getattr(b, name)
        if hasattr(x, 'get_fields_and_field_types'):
            out += fields_equal(x, y, f'{path}{name}.')
        elif isinstance(x, list) and x and hasattr(x[0], 'get_fields_and_field_types'):
            if len(x) != len(y):
                out.append(f'{path}{name}')
            for i, (u, v) in enumerate(zip(x, y)):
                out += fields_equal(u, v, f'{path}{name}[{i}].')
        elif x != y:
            out.append(f'{path}{name}')
    return out


def test_every_field_gets_a_value_unlike_the_default():
    for cls in MESSAGES:
        changed = {name.split('.')[0].split('[')[0] for name in fields_equal(filled(cls), cls())}
        unchanged = set(cls.get_fields_and_field_types()) - changed
        assert not unchanged, (cls.__name__, unchanged)


# --- the messages ---------------------------------------------------------------------------

def test_comfort_codes_are_the_annex_c_reactions_in_order():
    codes = {name: getattr(ComfortMetrics, name) for name in dir(ComfortMetrics)
             if name.startswith('COMFORT_')}
    assert codes == {'COMFORT_NOT_UNCOMFORTABLE': 0, 'COMFORT_A_LITTLE_UNCOMFORTABLE': 1,
                     'COMFORT_FAIRLY_UNCOMFORTABLE': 2, 'COMFORT_UNCOMFORTABLE': 3,
                     'COMFORT_VERY_UNCOMFORTABLE': 4, 'COMFORT_EXTREMELY_UNCOMFORTABLE': 5,
                     'COMFORT_UNKNOWN': 255}
    # the names follow the reactions of comfort_eval's Annex C table, mildest first
    from comfort_eval.comfort import COMFORT_BANDS
    names = [f'COMFORT_{band.reaction.upper().replace(" ", "_")}' for band in COMFORT_BANDS]
    assert [codes[n] for n in names] == list(range(6))


def test_field_types_are_as_documented():
    fields = ComfortMetrics.get_fields_and_field_types()
    assert fields['header'] == 'std_msgs/Header'
    assert fields['samples'] == fields['duplicates'] == fields['rejected'] == 'uint64'
    assert fields['rate_changes'] == 'uint32' and fields['comfort_code'] == 'uint8'
    assert fields['comfort_label'] == fields['imu_topic'] == 'string'
    assert all(fields[f] == 'double'
               for f in ('aw', 'aw_x', 'aw_y', 'aw_z', 'vdv', 'mtvv', 'gap_time_s'))
    axle = AxleSafety.get_fields_and_field_types()
    assert (axle['lift_off_events'], axle['within_travel'], axle['samples']) == \
        ('uint32', 'boolean', 'uint64')
    assert sum(t == 'double' for t in axle.values()) == 12
    ride = RideSafety.get_fields_and_field_types()
    assert ride == {'header': 'std_msgs/Header', 'front': 'ride_comfort_interfaces/AxleSafety',
                    'rear': 'ride_comfort_interfaces/AxleSafety', 'allowable_travel_m': 'double',
                    'model': 'string'}
    design = Design.get_fields_and_field_types()
    assert design['feasible'] == 'boolean' and sum(t == 'double' for t in design.values()) == 10
    assert TFMessage.get_fields_and_field_types() == \
        {'transforms': 'sequence<geometry_msgs/TransformStamped>'}


def _type_name(cls) -> str:
    return f'{cls.__module__.split(".")[0]}/msg/{cls.__name__}'


def test_every_message_round_trips_over_dds():
    sent = {cls: [filled(cls, seed) for seed in (1, 2, 3)] for cls in MESSAGES}
    nan = ComfortMetrics(aw_x=math.nan, aw_y=math.nan, comfort_code=ComfortMetrics.COMFORT_UNKNOWN)
    sent[ComfortMetrics].append(nan)
    received = {cls: [] for cls in MESSAGES}
    with ros_graph() as g:
        pubs = {}
        for cls in MESSAGES:
            topic = f'/test_interfaces/{cls.__name__.lower()}'
            g.probe.create_subscription(cls, topic, received[cls].append, QOS)
            pubs[cls] = g.probe.create_publisher(cls, topic, QOS)
        assert g.spin_until(
            lambda: all(p.get_subscription_count() == 1 for p in pubs.values()), 30)
        for cls, msgs in sent.items():
            for msg in msgs:
                pubs[cls].publish(msg)
        assert g.spin_until(lambda: all(len(received[c]) == len(sent[c]) for c in MESSAGES), 30), \
            {c.__name__: len(r) for c, r in received.items()}
        hashes = {cls: str(g.probe.get_publishers_info_by_topic(
            f'/test_interfaces/{cls.__name__.lower()}')[0].topic_type_hash) for cls in MESSAGES}
    for cls in MESSAGES:
        assert len(received[cls]) == len(sent[cls])
        for a, b in zip(sent[cls], received[cls]):
            if a is nan:
                continue
            assert not fields_equal(a, b), (cls.__name__, fields_equal(a, b))
            assert a == b
    for cls in MESSAGES:      # the hash the endpoints announce in discovery is the installed one
        assert hashes[cls] == type_hash(_type_name(cls)), cls
    assert hashes[TFMessage] == REAL_TF_MESSAGE_HASH
    last = received[ComfortMetrics][-1]
    assert math.isnan(last.aw_x) and math.isnan(last.aw_y) and last.comfort_code == 255
    tf = received[TFMessage][0]
    assert len(tf.transforms) == 3
    assert tf.transforms[0].header.frame_id == sent[TFMessage][0].transforms[0].header.frame_id


def test_optimize_action_sends_feedback_and_result():
    feedback_sent = [(0.0, 'sweep'), (0.5, 'refine'), (1.0, 'done')]
    goals, feedback_received = [], []
    result_sent = Optimize.Result(success=True, message='ok', reference=filled(Design, 1),
                                  quarter_car=filled(Design, 2), optimum=filled(Design, 3),
                                  result_json=json.dumps({'optimum': {'objective': 0.5}}))

    with ros_graph() as g:
        server_node = g.add(Node('test_optimizer', context=g.context))

        async def execute(goal_handle):
            goals.append(goal_handle.request)
            for fraction, message in feedback_sent:
                goal_handle.publish_feedback(Optimize.Feedback(fraction=fraction, message=message))
            goal_handle.succeed()
            return result_sent

        server = ActionServer(server_node, Optimize, '/test_interfaces/optimize', execute)
        client = ActionClient(g.probe, Optimize, '/test_interfaces/optimize')
        feedback_topic = '/test_interfaces/optimize/_action/feedback'
        assert g.spin_until(lambda: client.server_is_ready()
                            and server_node.count_subscribers(feedback_topic) == 1, 30)
        goal = Optimize.Goal(speed_kmh=42.5, road_class='D', road_gd_n0=2.56e-4, road_w=2.1,
                             alpha=0.6, grid=9, sensitivity=True, speed_sweep=True)
        sent = client.send_goal_async(
            goal, feedback_callback=lambda m: feedback_received.append(m.feedback))
        assert g.spin_until(sent.done, 30)
        handle = sent.result()
        assert handle.accepted
        result = handle.get_result_async()
        assert g.spin_until(
            lambda: result.done() and len(feedback_received) == len(feedback_sent), 30)
        server.destroy()
        client.destroy()

    assert len(goals) == 1 and not fields_equal(goals[0], goal)
    assert [(f.fraction, f.message) for f in feedback_received] == feedback_sent
    answer = result.result().result
    assert not fields_equal(answer, result_sent)
    assert json.loads(answer.result_json) == {'optimum': {'objective': 0.5}}


def test_optimize_goal_defaults_mean_the_node_parameters():
    goal = Optimize.Goal()
    assert (goal.speed_kmh, goal.road_class, goal.road_gd_n0, goal.road_w, goal.alpha, goal.grid,
            goal.sensitivity, goal.speed_sweep) == (0.0, '', 0.0, 0.0, 0.0, 0, False, False)


# --- definitions and type hashes as bags store them ----------------------------------------

def _installed(type_name: str, ext: str) -> Path:
    pkg, ns, name = type_name.split('/')
    return Path(sys.prefix) / 'share' / pkg / ns / f'{name}.{ext}'


def _rosidl_hash(type_name: str) -> str:
    description = json.loads(_installed(type_name, 'json').read_text())
    return next(h['hash_string'] for h in description['type_hashes']
                if h['type_name'] == type_name)


@pytest.mark.parametrize('type_name', ['ride_comfort_interfaces/msg/ComfortMetrics',
                                       'ride_comfort_interfaces/msg/AxleSafety',
                                       'ride_comfort_interfaces/msg/RideSafety',
                                       'ride_comfort_interfaces/msg/Design',
                                       'tf2_msgs/msg/TFMessage'])
def test_definition_and_type_hash_as_rosbag2_stores_them(type_name):
    encoding, text = message_definition(type_name)
    assert encoding == 'ros2msg'
    assert text.startswith(_installed(type_name, 'msg').read_text())
    digest = type_hash(type_name)
    assert digest.startswith('RIHS01_') and digest == _rosidl_hash(type_name)
    # an independent RIHS01 implementation, fed the definition text as a bag reader gets it
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(get_types_from_msg(text, type_name))
    assert store.hash_rihs01(type_name) == digest


def _sections(type_name: str) -> list[str]:
    return [s.split('\n', 1)[0] for s in message_definition(type_name)[1].split(SEPARATOR)[1:]]


def test_definitions_carry_every_dependency_once():
    assert _sections('ride_comfort_interfaces/msg/RideSafety') == [
        'MSG: ride_comfort_interfaces/AxleSafety', 'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time']
    assert _sections('ride_comfort_interfaces/msg/ComfortMetrics') == [
        'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']


def test_tf_message_hash_is_the_real_jazzy_one():
    assert type_hash('tf2_msgs/msg/TFMessage') == REAL_TF_MESSAGE_HASH
    jazzy = get_typestore(Stores.ROS2_JAZZY)      # rosbags' copy of the Jazzy definitions
    assert jazzy.hash_rihs01('tf2_msgs/msg/TFMessage') == REAL_TF_MESSAGE_HASH
    # the definition text is upstream's, byte for byte
    assert message_definition('tf2_msgs/msg/TFMessage')[1].startswith(
        'geometry_msgs/TransformStamped[] transforms\n'
        '\n' + SEPARATOR + 'MSG: geometry_msgs/TransformStamped\n')


def test_action_type_hash_is_installed():
    name = 'ride_comfort_interfaces/action/Optimize'
    digest = type_hash(name)
    assert digest.startswith('RIHS01_') and digest == _rosidl_hash(name)
    assert _installed(name, 'action').is_file()


def test_introspection_typesupport_is_found_by_library_name():
    """The C introspection typesupport (what dynamic readers use) loads by name alone, as
    rosidl_typesupport_c finds it: through the venv's lib directory on the loader path."""

    class MessageTypeSupport(ctypes.Structure):
        _fields_ = [('typesupport_identifier', ctypes.c_char_p), ('data', ctypes.c_void_p)]

    class MessageMembers(ctypes.Structure):      # the leading, stable part of the struct
        _fields_ = [('message_namespace', ctypes.c_char_p), ('message_name', ctypes.c_char_p),
                    ('member_count', ctypes.c_uint32)]

    for cls in (ComfortMetrics, RideSafety, TFMessage):
        pkg = cls.__module__.split('.')[0]
        lib = ctypes.CDLL(f'lib{pkg}__rosidl_typesupport_introspection_c.so')
        get = getattr(lib, 'rosidl_typesupport_introspection_c__get_message_type_support_handle__'
                           f'{pkg}__msg__{cls.__name__}')
        get.restype = ctypes.POINTER(MessageTypeSupport)
        support = get().contents
        assert support.typesupport_identifier == b'rosidl_typesupport_introspection_c'
        members = ctypes.cast(support.data, ctypes.POINTER(MessageMembers)).contents
        assert members.message_namespace == f'{pkg}__msg'.encode()
        assert members.message_name == cls.__name__.encode()
        assert members.member_count == len(cls.get_fields_and_field_types())


def test_ament_index_finds_the_packages(monkeypatch):
    """With the venv as the ament prefix (a pip-installed ROS has no AMENT_PREFIX_PATH; tools
    that need the index set it to sys.prefix) the packages are where ros2cli looks."""
    from ament_index_python.packages import get_package_share_directory
    from ament_index_python.resources import get_resource

    monkeypatch.setenv('AMENT_PREFIX_PATH', sys.prefix)
    for pkg in ('ride_comfort_interfaces', 'tf2_msgs'):
        assert Path(get_package_share_directory(pkg)) == Path(sys.prefix) / 'share' / pkg
    content, prefix = get_resource('rosidl_interfaces', 'ride_comfort_interfaces')
    assert Path(prefix) == Path(sys.prefix)
    assert {'msg/ComfortMetrics.msg', 'msg/RideSafety.idl', 'action/Optimize.action'} <= \
        set(content.split())
