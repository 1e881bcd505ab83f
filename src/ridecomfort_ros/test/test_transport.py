"""The transport choice (pure) and, over real DDS, the addresses a running node binds.

The process tests start a plain rclpy publisher (``python -c``, nothing of the suite imported)
with the environment ``configure_transport`` builds, receive its messages here (so discovery
and delivery across processes are proven), then read the UDP sockets the publisher holds from
/proc: every one must be bound to 127.0.0.1 under the loopback profile, and without it (the
network switch, discovery range LOCALHOST) the same reading must show 0.0.0.0, which proves
that the check discriminates.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import socket
import struct
import subprocess
import sys
import time
import xml.etree.ElementTree as ET

import pytest

from ridecomfort_ros.transport import (
    PROFILE_ENV_VARS,
    SWITCH_ENV_VAR,
    configure_transport,
    loopback_profile_path,
)

LOOPBACK = '127.0.0.1'
MESSAGES = 40
RECEIVE_TIMEOUT_S = 60.0
EXIT_TIMEOUT_S = 30.0
FASTDDS_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'


def clean_environ(**overrides) -> dict:
    """This process's environment without any transport choice, plus ``overrides``."""
    env = {k: v for k, v in os.environ.items()
           if k not in (*PROFILE_ENV_VARS, SWITCH_ENV_VAR, 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                        'ROS_LOCALHOST_ONLY', 'RMW_IMPLEMENTATION')}
    env.update(overrides)
    return env


# ---------------------------------------------------------------- the choice (no DDS)

def test_default_is_the_loopback_profile_without_rmw_localhost():
    env = {}
    chosen = configure_transport(env)
    assert chosen == str(loopback_profile_path())
    assert Path(chosen).is_file()
    assert env['FASTRTPS_DEFAULT_PROFILES_FILE'] == env['FASTDDS_DEFAULT_PROFILES_FILE'] == chosen
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'


@pytest.mark.parametrize('given', ['LOCALHOST', 'SUBNET', 'SYSTEM_DEFAULT'])
def test_loopback_replaces_ranges_under_which_rmw_adds_transports(given):
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': given, 'ROS_LOCALHOST_ONLY': '1'}
    configure_transport(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert 'ROS_LOCALHOST_ONLY' not in env


def test_loopback_keeps_discovery_off():
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}
    configure_transport(env)
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'OFF'


def test_a_users_profile_is_respected():
    env = {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/robot/dds.xml'}
    assert configure_transport(env) == '/etc/robot/dds.xml'
    assert env == {'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/robot/dds.xml',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env = {'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/robot/dds.xml',
           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    assert configure_transport(env) == '/etc/robot/dds.xml'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SUBNET'
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in env


def test_network_switch_leaves_fast_dds_defaults():
    env = {SWITCH_ENV_VAR: 'network'}
    assert configure_transport(env) is None
    assert env == {SWITCH_ENV_VAR: 'network', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}
    env = {SWITCH_ENV_VAR: ' Network ', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
           'ROS_STATIC_PEERS': '10.0.0.2'}
    assert configure_transport(env) is None
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert env['ROS_STATIC_PEERS'] == '10.0.0.2'


def test_configuring_twice_changes_nothing_and_a_network_child_drops_the_inherited_profile():
    parent = {}
    configure_transport(parent)
    child = dict(parent)
    assert configure_transport(child) == parent['FASTRTPS_DEFAULT_PROFILES_FILE']
    assert child == parent
    child[SWITCH_ENV_VAR] = 'network'
    assert configure_transport(child) is None
    assert not any(k in child for k in PROFILE_ENV_VARS)


def test_another_rmw_gets_localhost_discovery_only():
    env = {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'}
    assert configure_transport(env) is None
    assert env == {'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
                   'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


def test_an_unknown_switch_value_is_an_error():
    with pytest.raises(ValueError, match='RIDECOMFORT_DDS must be loopback, loopback-udp or network'):
        configure_transport({SWITCH_ENV_VAR: 'lan'})


def test_the_profile_says_loopback_shm_and_no_builtin_transports():
    """Read back as Fast DDS's schema (fastRTPS_profiles.xsd, 2.14) names the elements."""
    root = ET.parse(loopback_profile_path()).getroot()
    ns = FASTDDS_NS
    descriptors = {d.findtext(f'{ns}transport_id'): d
                   for d in root.iter(f'{ns}transport_descriptor')}
    assert sorted(d.findtext(f'{ns}type') for d in descriptors.values()) == ['SHM', 'UDPv4']
    udp = next(d for d in descriptors.values() if d.findtext(f'{ns}type') == 'UDPv4')
    assert [i.get('name') for i in udp.iter(f'{ns}interface')] == [LOOPBACK]
    participants = root.findall(f'.//{ns}participant')
    assert len(participants) == 1 and participants[0].get('is_default_profile') == 'true'
    rtps = participants[0].find(f'{ns}rtps')
    assert rtps.findtext(f'{ns}useBuiltinTransports') == 'false'
    assert sorted(t.text for t in rtps.find(f'{ns}userTransports')) == sorted(descriptors)
    builtin = rtps.find(f'{ns}builtin')
    for name in ('metatrafficUnicastLocatorList', 'initialPeersList'):
        assert [a.text for a in builtin.find(f'{ns}{name}').iter(f'{ns}address')] == [LOOPBACK]
    assert builtin.find(f'{ns}metatrafficMulticastLocatorList') is None


def test_loopback_udp_is_the_same_profile_without_shared_memory():
    """RIDECOMFORT_DDS=loopback-udp (a process that may be killed): UDPv4 on 127.0.0.1 only, no
    SHM descriptor, no built-in transports, the same unicast discovery; a child inheriting it
    keeps it."""
    env = {'RIDECOMFORT_DDS': 'loopback-udp'}
    chosen = configure_transport(env)
    assert Path(chosen).name == 'fastdds_loopback_udp.xml' and Path(chosen).is_file()
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'SYSTEM_DEFAULT'
    assert configure_transport(dict(env)) == chosen
    ns = FASTDDS_NS
    root = ET.parse(chosen).getroot()
    descriptors = list(root.iter(f'{ns}transport_descriptor'))
    assert [d.findtext(f'{ns}type') for d in descriptors] == ['UDPv4']
    assert [i.get('name') for i in descriptors[0].iter(f'{ns}interface')] == [LOOPBACK]
    rtps = root.find(f'.//{ns}participant/{ns}rtps')
    assert rtps.findtext(f'{ns}useBuiltinTransports') == 'false'
    assert [t.text for t in rtps.find(f'{ns}userTransports')] == [descriptors[0].findtext(f'{ns}transport_id')]
    for name in ('metatrafficUnicastLocatorList', 'initialPeersList'):
        assert [a.text for a in rtps.find(f'{ns}builtin/{ns}{name}').iter(f'{ns}address')] == [LOOPBACK]


# ---------------------------------------------------------------- sockets of a running node

def _address(hex_address: str, family: int) -> tuple[str, int]:
    """/proc/net/udp{,6} ``ADDR:PORT``: the address in host-order 32-bit words, port in hex."""
    address, port = hex_address.split(':')
    raw = bytes.fromhex(address)
    raw = b''.join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return socket.inet_ntop(family, raw), int(port, 16)


def udp_binds(pid: int) -> list[tuple[str, str, int]]:
    """(table, address, port) of every UDP socket process ``pid`` holds: its socket inodes
    from /proc/<pid>/fd, their local addresses from its network namespace's tables."""
    inodes = set()
    for fd in os.listdir(f'/proc/{pid}/fd'):
        try:
            target = os.readlink(f'/proc/{pid}/fd/{fd}')
        except OSError:    # closed meanwhile
            continue
        if target.startswith('socket:['):
            inodes.add(int(target[len('socket:['):-1]))
    binds = []
    for table, family in (('udp', socket.AF_INET), ('udp6', socket.AF_INET6)):
        try:
            lines = Path(f'/proc/{pid}/net/{table}').read_text().splitlines()[1:]
        except FileNotFoundError:    # no IPv6 in this kernel
            continue
        for line in lines:
            fields = line.split()
            if int(fields[9]) in inodes:
                binds.append((table, *_address(fields[1], family)))
    return sorted(binds)


def non_loopback_ipv4_addresses() -> list[str]:
    """IPv4 addresses of this machine's interfaces other than the loopback."""
    found = []
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        for _, name in socket.if_nameindex():
            try:    # SIOCGIFADDR
                request = struct.pack('256s', name.encode()[:15])
                reply = fcntl.ioctl(probe.fileno(), 0x8915, request)
            except OSError:    # interface without an IPv4 address
                continue
            address = socket.inet_ntoa(reply[20:24])
            if not address.startswith('127.'):
                found.append(address)
    return found


PUBLISHER = r'''
import select, sys
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32
topic, count = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('transport_probe')
qos = QoSProfile(depth=count, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
publisher = node.create_publisher(Int32, topic, qos)
for i in range(count):
    publisher.publish(Int32(data=i))
print('published', flush=True)
select.select([sys.stdin], [], [], 300)    # until the test closes stdin
node.destroy_node()
rclpy.shutdown()
'''


def run_publisher(env: dict, tag: str) -> tuple[list[int], list, list]:
    """Start the plain publisher with ``env``, receive its MESSAGES (transient local, so none
    is missed however discovery is timed), read its and this process's UDP sockets while both
    participants live, stop it. Returns (received data, its binds, this process's binds)."""
    rclpy = pytest.importorskip('rclpy')
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Int32

    topic = f'/transport_test/{tag}_{os.getpid()}'
    context = rclpy.context.Context()
    rclpy.init(context=context)
    child = None
    try:
        node = rclpy.create_node(f'transport_test_{tag}', context=context)
        received = []
        qos = QoSProfile(depth=MESSAGES, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        node.create_subscription(Int32, topic, lambda m: received.append(m.data), qos)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        child = subprocess.Popen([sys.executable, '-c', PUBLISHER, topic, str(MESSAGES)],
                                 env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + RECEIVE_TIMEOUT_S
        while len(received) < MESSAGES and time.monotonic() < deadline \
                and child.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        assert child.poll() is None, f'publisher ended early: {child.communicate()}'
        binds, own_binds = udp_binds(child.pid), udp_binds(os.getpid())
        # messages after the last counted one would show up here: none may exist
        executor.spin_once(timeout_sec=0.2)
        out, err = child.communicate(input='', timeout=EXIT_TIMEOUT_S)    # closes stdin
        assert child.returncode == 0, err
        assert out.strip() == 'published'
        executor.remove_node(node)
        node.destroy_node()
        return received, binds, own_binds
    finally:
        if child is not None and child.poll() is None:
            child.kill()
            child.communicate()
        rclpy.try_shutdown(context=context)


linux_only = pytest.mark.skipif(not Path('/proc/self/net/udp').exists(),
                                reason='needs Linux /proc socket tables')


@pytest.fixture(scope='module')
def loopback_node():
    env = clean_environ()
    assert configure_transport(env) == str(loopback_profile_path())
    return run_publisher(env, 'loopback')


@pytest.fixture(scope='module')
def plain_node():
    """A plain node as before this profile: Fast DDS defaults, discovery range LOCALHOST."""
    env = clean_environ(**{SWITCH_ENV_VAR: 'network',
                           'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'})
    assert configure_transport(env) is None
    return run_publisher(env, 'plain')


@linux_only
def test_loopback_node_delivers_every_message_across_processes(loopback_node):
    received, _, _ = loopback_node
    assert received == list(range(MESSAGES))


@linux_only
def test_loopback_node_binds_udp_to_127_0_0_1_only(loopback_node):
    _, binds, _ = loopback_node
    assert binds, 'the publisher holds no UDP socket: was a participant created?'
    assert {address for _, address, _ in binds} == {LOOPBACK}, binds
    assert all(table == 'udp' for table, _, _ in binds), binds


@linux_only
def test_this_process_binds_udp_to_127_0_0_1_only(loopback_node):
    """The test process itself runs under the conftest's configure_transport()."""
    if os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE') != str(loopback_profile_path()):
        pytest.skip('this run chose another transport')
    _, _, binds = loopback_node
    assert binds and {address for _, address, _ in binds} == {LOOPBACK}, binds


@linux_only
def test_plain_node_delivers_to_a_loopback_node(plain_node):
    received, _, _ = plain_node
    assert received == list(range(MESSAGES))


@linux_only
def test_plain_node_listens_on_the_any_address(plain_node):
    """Without an allow-list Fast DDS binds its receiving sockets to 0.0.0.0 (so this check
    would see a profile that did not apply)."""
    _, binds, _ = plain_node
    assert '0.0.0.0' in {address for _, address, _ in binds}, binds


@linux_only
def test_plain_node_binds_the_network_address(plain_node):
    addresses = non_loopback_ipv4_addresses()
    if not addresses:
        pytest.skip('this machine has no non-loopback IPv4 interface')
    _, binds, _ = plain_node
    assert set(addresses) & {address for _, address, _ in binds}, (addresses, binds)


@pytest.mark.parametrize('run_domain, worker, expected', [
    ('41', None, '41'), ('41', 'gw0', '41'), ('41', 'gw1', '42'), ('100', 'gw1', '1'),
    ('0', 'gw0', '100')])
def test_each_pytest_worker_has_a_domain_of_its_own(run_domain, worker, expected):
    """Under ``pytest -n`` the workers take consecutive domains (within 1-100) after the run's,
    once, however many conftests call it; without xdist the run's domain stays."""
    from ridecomfort_ros.testing import configure_test_environment
    environ = clean_environ(ROS_DOMAIN_ID=run_domain)
    environ.pop('PYTEST_XDIST_WORKER', None)
    environ.pop('RIDECOMFORT_TEST_WORKER', None)
    if worker:
        environ['PYTEST_XDIST_WORKER'] = worker
    configure_test_environment(environ)
    configure_test_environment(environ)          # every test folder's conftest calls it
    assert environ['ROS_DOMAIN_ID'] == expected


def test_workers_without_a_set_domain_count_from_the_pytest_process_that_started_them():
    from ridecomfort_ros.testing import configure_test_environment
    domains = []
    for worker in ('gw0', 'gw1'):
        environ = clean_environ(PYTEST_XDIST_WORKER=worker)
        for name in ('ROS_DOMAIN_ID', 'RIDECOMFORT_TEST_WORKER'):
            environ.pop(name, None)
        configure_test_environment(environ)
        domains.append(int(environ['ROS_DOMAIN_ID']))
    assert domains[0] == 1 + os.getppid() % 100
    assert domains[1] == 1 + domains[0] % 100
