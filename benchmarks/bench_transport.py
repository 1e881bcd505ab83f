"""Cross-process sensor_msgs/Imu throughput under the suite's transports, side by side.

Does the shared-memory transport help the graph reach >= 100x real time at 200 Hz (about
40 k messages/s across processes)? One publisher process and one subscriber process per trial,
the suite's IMU QoS (reliable, volatile, keep last 2000). The publisher sends ``--messages``
pre-serialised Imu messages (``Publisher.publish(bytes)``, each with its index in
``header.stamp.sec``) as fast as it can (rate 0), or paced to a rate in bursts of 50 (as the
vehicle node publishes one road block of 50 samples at once); the subscriber takes them
raw (``raw=True``), draining the queue in each callback as the suite's nodes do
(``take_queued``: rclpy's executor alone caps a callback-per-message subscriber at a few
thousand per second), and counts distinct indices. Per trial: the publisher's send rate, the
received rate (first to last message at the subscriber), loss, and the UDP datagrams the
kernel delivered per message (/proc/net/snmp, namespace-wide: ~0 when the data went by shared
memory). Transports, run round-robin so the machine's load hits all alike:

- ``loopback``: this suite's default profile (SHM + UDPv4 on 127.0.0.1, configure_transport()),
- ``loopback-udp``: the same profile without the SHM transport (what SHM adds),
- ``defaults``: Fast DDS as a plain Jazzy node has it (RIDECOMFORT_DDS=network with discovery
  range LOCALHOST, i.e. rmw's SHM + UDPv4 on every interface; no multicast leaves the host).

    .venv/bin/python benchmarks/bench_transport.py [--trials 5] [--messages 100000]
                                                   [--rates 0,20000,40000]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

from ridecomfort_ros.transport import PROFILE_ENV_VARS, SWITCH_ENV_VAR, configure_transport, loopback_profile_path  # noqa: E402

IMU_DEPTH = 2000
BURST = 50                # messages per burst when paced: the road block (block_size 50)
TOPIC = '/bench_transport/imu'
START_TIMEOUT_S = 60.0
IDLE_END_S = 3.0          # the subscriber stops this long after the last message
TEARDOWN_S = 20.0         # a child whose DDS teardown takes longer dumps its stack and ends
FASTDDS_NS = 'http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles'

CHILD = r'''
import json, struct, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu
role, topic = sys.argv[1], sys.argv[2]
count, depth, burst = (int(a) for a in sys.argv[3:6])
rate, idle_end, start_timeout, TEARDOWN_S = (float(a) for a in sys.argv[6:10])
rclpy.init()
node = rclpy.create_node('bench_transport_' + role)
qos = QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)
if role == 'pub':
    template = bytearray(serialize_message(Imu()))     # CDR header, then header.stamp.sec
    messages = []
    for i in range(count):
        struct.pack_into('<i', template, 4, i)
        messages.append(bytes(template))
    pub = node.create_publisher(Imu, topic, qos)
    deadline = time.monotonic() + start_timeout          # matched in DDS, both ways
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    print('ready', flush=True)
    sys.stdin.readline()                                 # 'go': the subscriber has matched
    t0 = time.perf_counter()
    if rate > 0:                                         # bursts, as the vehicle node sends
        for start in range(0, count, burst):
            pause = t0 + start / rate - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            for m in messages[start:start + burst]:
                pub.publish(m)
    else:
        for m in messages:
            pub.publish(m)
    t1 = time.perf_counter()
    print(json.dumps({'send_s': t1 - t0}), flush=True)
    sys.stdin.readline()                                 # 'end': the subscriber is done
else:
    try:                                  # the suite's drain-the-queue take
        from ridecomfort_ros.queued import take_queued
    except ImportError:
        from ride_bag.queued import take_queued
    seen, times = set(), []
    def take(raw):
        for data in [raw] + [m for m, _ in take_queued(sub)]:
            seen.add(struct.unpack_from('<i', data, 4)[0])
            times.append(time.perf_counter())
    sub = node.create_subscription(Imu, topic, take, qos, raw=True)
    deadline = time.monotonic() + start_timeout
    while sub.get_publisher_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    print('matched', flush=True)
    sys.stdin.readline()                                 # 'go'
    from rclpy.executors import SingleThreadedExecutor
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    deadline = time.monotonic() + start_timeout
    while not times and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    last = time.monotonic()
    while len(seen) < count:
        n = len(times)
        executor.spin_once(timeout_sec=0.2)
        if len(times) > n:
            last = time.monotonic()
        elif time.monotonic() - last > idle_end:
            break
    print(json.dumps({'received': len(times), 'distinct': len(seen),
                      'span_s': times[-1] - times[0] if times else 0.0}), flush=True)
import faulthandler                                      # a wedged teardown shows its stack
faulthandler.dump_traceback_later(TEARDOWN_S, exit=True)
node.destroy_node()
rclpy.shutdown()
'''


def udp_in_datagrams() -> int:
    """The kernel's count of UDP datagrams delivered (this network namespace)."""
    lines = [line.split() for line in Path('/proc/net/snmp').read_text().splitlines()
             if line.startswith('Udp:')]
    return int(lines[1][lines[0].index('InDatagrams')])


def udp_only_profile(directory: Path) -> Path:
    """The loopback profile with its SHM transport removed."""
    ET.register_namespace('', FASTDDS_NS)
    tree = ET.parse(loopback_profile_path())
    ns = f'{{{FASTDDS_NS}}}'
    descriptors = tree.getroot().find(f'.//{ns}transport_descriptors')
    for d in list(descriptors):
        if d.findtext(f'{ns}type') == 'SHM':
            descriptors.remove(d)
            shm_id = d.findtext(f'{ns}transport_id')
    user = tree.getroot().find(f'.//{ns}userTransports')
    for t in list(user):
        if t.text == shm_id:
            user.remove(t)
    path = directory / 'fastdds_loopback_udp.xml'
    tree.write(path, xml_declaration=True, encoding='UTF-8')
    return path


def environments(directory: Path) -> dict[str, dict]:
    base = {k: v for k, v in os.environ.items()
            if k not in (*PROFILE_ENV_VARS, SWITCH_ENV_VAR, 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                         'ROS_LOCALHOST_ONLY')}
    loopback = dict(base)
    configure_transport(loopback)
    udp = dict(loopback)
    for key in PROFILE_ENV_VARS:
        udp[key] = str(udp_only_profile(directory))
    defaults = {**base, SWITCH_ENV_VAR: 'network', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    configure_transport(defaults)
    return {'loopback': loopback, 'loopback-udp': udp, 'defaults': defaults}


def start(role: str, env: dict, messages: int, rate: float, stderr) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, '-c', CHILD, role, TOPIC,
         *map(str, (messages, IMU_DEPTH, BURST, rate, IDLE_END_S, START_TIMEOUT_S,
                    TEARDOWN_S))],
        env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr, text=True)


def expect(process: subprocess.Popen, line: str) -> None:
    got = process.stdout.readline().strip()
    if got != line:
        raise RuntimeError(f'expected {line!r} from the child, got {got!r}')


def trial(env: dict, messages: int, rate: float, log: Path) -> dict:
    """One publisher and one subscriber process; their stderr goes to ``log``."""
    with open(log, 'a') as stderr:
        sub = start('sub', env, messages, rate, stderr)
        pub = start('pub', env, messages, rate, stderr)
        try:
            expect(pub, 'ready')
            expect(sub, 'matched')
            udp0 = udp_in_datagrams()
            for p in (sub, pub):
                p.stdin.write('go\n')
                p.stdin.flush()
            sent = json.loads(pub.stdout.readline())
            got = json.loads(sub.stdout.readline())
            udp1 = udp_in_datagrams()
            pub.stdin.write('end\n')
            pub.stdin.flush()
            codes = [p.wait(timeout=TEARDOWN_S + 30) for p in (pub, sub)]
        finally:
            for p in (pub, sub):
                if p.poll() is None:
                    p.kill()
                    p.wait()
    return {'send_rate': messages / sent['send_s'],
            'receive_rate': (got['received'] - 1) / got['span_s'] if got['span_s'] > 0 else 0.0,
            'loss': 1.0 - got['distinct'] / messages,
            'duplicates': got['received'] - got['distinct'],
            'udp_per_message': (udp1 - udp0) / max(got['received'], 1),
            'failed_exits': sum(code != 0 for code in codes)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--trials', type=int, default=5)
    parser.add_argument('--messages', type=int, default=100_000)
    parser.add_argument('--rates', default='0,20000,40000',
                        help='messages/s the publisher paces to, comma-separated (0: flat out)')
    args = parser.parse_args()
    rates = [float(r) for r in args.rates.split(',')]
    with tempfile.TemporaryDirectory() as tmp:
        envs = environments(Path(tmp))
        results = {(rate, name): [] for rate in rates for name in envs}
        for _ in range(args.trials):
            for rate in rates:
                for name, env in envs.items():
                    results[rate, name].append(
                        trial(env, args.messages, rate, Path(tmp) / f'{name}.log'))
        for name in envs:
            log = Path(tmp) / f'{name}.log'
            if log.stat().st_size:
                print(f'stderr of the {name} children (last 2000 characters):\n'
                      f'{log.read_text()[-2000:]}')
    for rate in rates:
        report(rate, {name: results[rate, name] for name in envs}, args)


def report(rate: float, results: dict[str, list], args) -> None:
    pace = f'paced at {rate:.0f}/s' if rate > 0 else 'as fast as possible'
    print(f'sensor_msgs/Imu across processes, {args.messages} messages {pace}, '
          f'{args.trials} trials, medians (runs in brackets)')
    anchor = statistics.median(r['receive_rate'] for r in results['defaults'])
    for name, runs in results.items():
        med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        print(f'  {name:<13} sent {med["send_rate"]:8.0f}/s  received {med["receive_rate"]:8.0f}/s'
              f' ({med["receive_rate"] / anchor:4.2f}x defaults)  loss {100 * med["loss"]:6.2f} %'
              f'  dup {med["duplicates"]:.0f}  UDP datagrams/message {med["udp_per_message"]:5.2f}'
              f'  wedged exits {sum(r["failed_exits"] for r in runs)}'
              f'  [received/s: {", ".join(f"{r["receive_rate"]:.0f}" for r in runs)};'
              f' loss %: {", ".join(f"{100 * r["loss"]:.2f}" for r in runs)}]')


if __name__ == '__main__':
    main()
