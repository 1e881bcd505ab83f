"""A burst of messages across processes under the loopback profile: every one reaches the reader.

The fast graph publishes a road block's samples of every stream at once: a block of 200 samples
is 1,200 messages for the recorder. Fast DDS's shared-memory transport queues each message's
descriptor in the reading participant's port, which holds 512 by default; when the reader's
receive thread is not scheduled for the length of a burst (a loaded two-core machine), the rest
is dropped there. A best-effort reader loses it for good; a reliable one gets it again at the
writer's next heartbeat, which stalled the fast graph for up to 2 s per drop
(``data/fastdds_loopback.xml`` has the figures).

Measured here with the reader's process stopped (SIGSTOP) while a plain rclpy publisher in
another process sends a burst, then continued: its best-effort subscription counts the distinct
messages of the burst it received. It is stopped only once it has heard the writer's messages
before the burst (the writer opens a reader's port with its first message to it). Under the
suite's profile all of them; under the same profile without its two shared-memory sizes (Fast
DDS's defaults) 511, which proves that the check discriminates. Both processes run in a DDS
domain of their own that has no shared-memory port files yet: Fast DDS reopens an existing port
(one that a killed process left) with the capacity it was created with.
"""

from __future__ import annotations

import glob
import os
from pathlib import Path
import re
import select
import signal
import subprocess
import sys

import pytest

from ridecomfort_ros.transport import PROFILE_ENV_VARS, SWITCH_ENV_VAR, configure_transport, loopback_profile_path

BURST = 2000               # four times Fast DDS's default port capacity, well within the profile's
LINE_TIMEOUT_S = 60.0
SHM_SIZES = ('segment_size', 'port_queue_capacity')

SUBSCRIBER = r'''
import sys
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
topic, burst = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('burst_reader')
seen, before, after = set(), [], []
def heard(msg):
    if msg.stamp.sec < 0:
        before.append(msg.stamp.sec)
    elif msg.stamp.sec >= burst:
        after.append(msg.stamp.sec)
    else:
        seen.add(msg.stamp.sec)
qos = QoSProfile(depth=2 * burst, reliability=ReliabilityPolicy.BEST_EFFORT)
subscription = node.create_subscription(Header, topic, heard, qos)
while not before:                        # data flows: the writer has this reader's port open
    rclpy.spin_once(node, timeout_sec=0.05)
print('matched', flush=True)
while not after:                         # a message sent after the burst: the burst is in
    rclpy.spin_once(node, timeout_sec=0.1)
print(len(seen), flush=True)
'''

PUBLISHER = r'''
import select, sys
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
topic, burst = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node('burst_writer')
publisher = node.create_publisher(Header, topic, QoSProfile(depth=2 * burst, reliability=ReliabilityPolicy.BEST_EFFORT))
while publisher.get_subscription_count() == 0:
    rclpy.spin_once(node, timeout_sec=0.05)
print('matched', flush=True)
msg = Header(frame_id='burst')
msg.stamp.sec = -1
while not select.select([sys.stdin], [], [], 0.02)[0]:   # until the test says go
    publisher.publish(msg)
sys.stdin.readline()
for i in range(burst):
    msg.stamp.sec = i
    publisher.publish(msg)
print('sent', flush=True)
i = burst
while not select.select([sys.stdin], [], [], 0.02)[0]:   # until the test closes stdin
    msg.stamp.sec = i
    publisher.publish(msg)
    i += 1
'''


def free_domain() -> int:
    """A DDS domain above the suite's (1-100) without shared-memory port files in /dev/shm.

    Fast DDS names a port by its number: 7400 + 250 * domain + offsets below 250.
    """
    ports = set()
    for path in glob.glob('/dev/shm/fastrtps_port*'):
        digits = Path(path).name[len('fastrtps_port'):].split('_')[0]
        if digits.isdigit():
            ports.add(int(digits))
    start = os.getpid() % 132
    for k in range(132):
        domain = 101 + (start + k) % 132
        if not any(7400 + 250 * domain <= port < 7650 + 250 * domain for port in ports):
            return domain
    pytest.fail('no DDS domain in 101-232 without port files in /dev/shm')


def environment(profile: Path | None = None) -> dict:
    """A child's environment: the suite's profile (or ``profile``), in a free domain."""
    env = {k: v for k, v in os.environ.items()
           if k not in (*PROFILE_ENV_VARS, SWITCH_ENV_VAR, 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_LOCALHOST_ONLY')}
    if profile is not None:
        for key in PROFILE_ENV_VARS:
            env[key] = str(profile)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'     # the profile's transports alone
    configure_transport(env)
    env['ROS_DOMAIN_ID'] = str(free_domain())
    return env


def read_line(child: subprocess.Popen) -> str:
    ready, _, _ = select.select([child.stdout], [], [], LINE_TIMEOUT_S)
    assert ready, f'no answer within {LINE_TIMEOUT_S} s'
    return child.stdout.readline().strip()


def burst_received(env: dict) -> int:
    """Messages of a burst of BURST that a reader stopped during the burst receives."""
    topic = f'/transport_burst_{os.getpid()}'
    reader = subprocess.Popen([sys.executable, '-c', SUBSCRIBER, topic, str(BURST)], env=env,
                              stdout=subprocess.PIPE, text=True)
    writer = subprocess.Popen([sys.executable, '-c', PUBLISHER, topic, str(BURST)], env=env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert read_line(reader) == 'matched' and read_line(writer) == 'matched'
        os.kill(reader.pid, signal.SIGSTOP)
        try:
            writer.stdin.write('go\n')
            writer.stdin.flush()
            assert read_line(writer) == 'sent'
        finally:
            os.kill(reader.pid, signal.SIGCONT)
        return int(read_line(reader))
    finally:
        writer.stdin.close()
        for child in (writer, reader):
            try:
                child.wait(timeout=30)
            except subprocess.TimeoutExpired:
                child.kill()
                child.wait()


def test_a_burst_reaches_a_reader_that_was_not_scheduled_during_it():
    assert burst_received(environment()) == BURST


def test_without_the_profiles_sizes_the_same_burst_loses_messages(tmp_path):
    text = loopback_profile_path().read_text()
    for name in SHM_SIZES:
        text, found = re.subn(rf'\s*<{name}>\d+</{name}>', '', text)
        assert found == 1, name
    defaults = tmp_path / 'fastdds_defaults_shm.xml'
    defaults.write_text(text)
    assert burst_received(environment(defaults)) < BURST
