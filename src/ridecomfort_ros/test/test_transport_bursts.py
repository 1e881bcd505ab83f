"""The loopback profile's shared-memory ports hold a fast graph's burst: Fast DDS makes them so.

The fast graph publishes a road block's samples of every stream at once: a block of 200 samples
is 1,200 messages for the recorder. Fast DDS's shared-memory transport queues each message's
descriptor in the reading participant's port, which holds 512 by default; when the reader's
receive thread is not scheduled for the length of a burst (a loaded two-core machine), the rest
is dropped there. A best-effort reader loses it for good; a reliable one gets it again at the
writer's next heartbeat, which stalled the fast graph for up to 2 s per drop
(``data/fastdds_loopback.xml`` has the figures). Seen here with a reader process stopped
(SIGSTOP) during a burst of 2,000 messages: 511 received under Fast DDS's sizes, all 2,000 under
the profile's. That is not a test: a reader stopped for longer than Fast DDS's port health
check (1 s, easily reached on a loaded machine) has its port replaced, and loses nearly all.

What is tested is what Fast DDS made of the profile: the port file of a participant (a plain
rclpy node in a process of its own) in /dev/shm. Its size is a header plus a fixed size per
descriptor; both are measured from ports made with capacities of 512 (Fast DDS's default) and
1,024 (the same profile with only the capacity changed), and the port made under the suite's
profile must be exactly the size of one with the profile's capacity. Each process runs in a
DDS domain of its own that has no port files yet: Fast DDS reopens an existing port (one that
a killed process left) with the capacity it was created with.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path
import re
import select
import subprocess
import sys

import pytest

from ridecomfort_ros.transport import PROFILE_ENV_VARS, SWITCH_ENV_VAR, configure_transport, loopback_profile_path

LINE_TIMEOUT_S = 60.0
PORT_PREFIX = '/dev/shm/fastrtps_port'

NODE = r'''
import sys
import rclpy
rclpy.init()
node = rclpy.create_node('port_probe')
print('up', flush=True)
sys.stdin.readline()                      # until the test has read the port file
'''


def port_numbers() -> dict[int, Path]:
    """Fast DDS's shared-memory port files in /dev/shm, by port number."""
    found = {}
    for path in glob.glob(PORT_PREFIX + '*'):
        digits = path[len(PORT_PREFIX):]
        if digits.isdigit():
            found[int(digits)] = Path(path)
    return found


def domain_ports(domain: int) -> range:
    """The ports of a DDS domain (Fast DDS: 7400 + 250 * domain + offsets below 250)."""
    return range(7400 + 250 * domain, 7650 + 250 * domain)


def free_domain() -> int:
    """A DDS domain above the suite's (1-100) without shared-memory port files in /dev/shm."""
    ports = set(port_numbers())
    start = os.getpid() % 132
    for k in range(132):
        domain = 101 + (start + k) % 132
        if not ports.intersection(domain_ports(domain)):
            return domain
    pytest.fail('no DDS domain in 101-232 without port files in /dev/shm')


def port_file_size(profile: Path | None = None) -> int:
    """Size of the one port file that a node's participant makes under the suite's profile (or ``profile``)."""
    env = {k: v for k, v in os.environ.items()
           if k not in (*PROFILE_ENV_VARS, SWITCH_ENV_VAR, 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY')}
    if profile is not None:
        for key in PROFILE_ENV_VARS:
            env[key] = str(profile)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'     # the profile's transports alone
    configure_transport(env)
    domain = free_domain()
    env['ROS_DOMAIN_ID'] = str(domain)
    node = subprocess.Popen([sys.executable, '-c', NODE], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True)
    try:
        ready, _, _ = select.select([node.stdout], [], [], LINE_TIMEOUT_S)
        assert ready and node.stdout.readline().strip() == 'up', 'the node did not start'
        ports = {n: p for n, p in port_numbers().items() if n in domain_ports(domain)}
        assert len(ports) == 1, ports
        return next(iter(ports.values())).stat().st_size
    finally:
        node.stdin.close()
        try:
            node.wait(timeout=30)
        except subprocess.TimeoutExpired:
            node.kill()
            node.wait()


def profile_with_capacity(tmp_path: Path, capacity: int | None) -> Path:
    """The suite's profile with another port capacity (None: Fast DDS's default)."""
    text = loopback_profile_path().read_text()
    element = '' if capacity is None else f'\n        <port_queue_capacity>{capacity}</port_queue_capacity>'
    text, found = re.subn(r'\s*<port_queue_capacity>\d+</port_queue_capacity>', element, text)
    assert found == 1
    path = tmp_path / f'fastdds_capacity_{capacity}.xml'
    path.write_text(text)
    return path


def test_the_suites_profile_makes_ports_for_its_capacity(tmp_path):
    capacity = int(re.search(r'<port_queue_capacity>(\d+)</port_queue_capacity>',
                             loopback_profile_path().read_text()).group(1))
    default, double = port_file_size(profile_with_capacity(tmp_path, None)), \
        port_file_size(profile_with_capacity(tmp_path, 1024))
    per_descriptor = (double - default) / 512
    assert per_descriptor > 0                                         # the capacity is what changed
    assert port_file_size() == default + (capacity - 512) * per_descriptor
