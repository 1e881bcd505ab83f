"""The floor rclpy puts under the graph: CPU per message published and taken, and what it
leaves of the issue's ≥100× real-time target for the 2 km drive.

The graph sends one message per sample on the seat IMU and the axles (what a real IMU driver
does, and what the issue asks to keep), so its speed is bounded by what one message costs in
rclpy, however little the physics costs. Measured here in one process, one context, the
suite's IMU QoS (reliable, volatile, keep last 2000), pre-serialised CDR (``publish(bytes)``)
and a raw subscription, which is the cheapest the graph's nodes can be (Fast DDS delivers
within a process without the shared-memory transport: a lower bound for the graph's
processes):

- ``publish``: ``Publisher.publish(bytes)`` of a 330-byte sensor_msgs/Imu, per message;
- ``take (batch)``: ``take_message`` of a waiting message (``ridecomfort_ros.queued``), per
  message: the nodes' way to drain a burst;
- ``take (callback)``: one SingleThreadedExecutor ``spin_once`` per message (a callback that
  takes one message): what a plain rclpy subscriber pays;
- ``take (events)``: the same on rclpy's EventsExecutor (``rclpy.experimental``, in Jazzy's
  rclpy). Cheaper per callback, but it cannot call a callback that takes the message info
  (SystemError: the recorder and the graph runner's clock need the info) and has no guard
  conditions (the player's); the suite's nodes drain their queues in batches instead
  (``take_queued``), which costs about as little.

The floor of the 2 km drive at 200 Hz (48,000 samples) with two cores fully busy is
``(published * publish + taken * take) / 2``: seat and axles published once and taken once by
the comfort node (without a recorder), and taken once more by the recorder (with it). The
ratio printed is 240 s of ride over that floor: the best real-time factor rclpy allows, before
any physics, evaluation, recording or discovery.

    .venv/bin/python benchmarks/bench_rclpy_floor.py [--messages 4000] [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

from ridecomfort_ros.transport import configure_transport  # noqa: E402

RIDE_S, FS_HZ = 240.0, 200.0          # the 2 km drive at 30 km/h
PER_SAMPLE = 2                        # seat IMU + axles, one message each per sample
CORES = 2


def measure(messages: int, repeats: int, events: bool = False) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu

    from ridecomfort_ros.queued import take_queued
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = Node('bench_rclpy_floor', context=ctx)
        qos = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(Imu, 'floor/imu', qos)
        taken = []
        sub = node.create_subscription(Imu, 'floor/imu', lambda data: taken.append(data), qos, raw=True)
        if events:
            from rclpy.experimental import EventsExecutor
            ex = EventsExecutor(context=ctx)
        else:
            ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        data = serialize_message(Imu())
        batch = min(messages, 1900)          # below the depth: nothing is dropped
        publish, take_batch, take_callback = [], [], []
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(batch):
                pub.publish(data)
            publish.append((time.perf_counter() - t0) / batch)
            got, t0 = 0, time.perf_counter()
            deadline = time.monotonic() + 60
            while got < batch and time.monotonic() < deadline:
                got += sum(1 for _ in take_queued(sub, batch - got))
            take_batch.append((time.perf_counter() - t0) / batch)
            for _ in range(batch):
                pub.publish(data)
            taken.clear()
            t0 = time.perf_counter()
            deadline = time.monotonic() + 60
            while len(taken) < batch and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.05)
            take_callback.append((time.perf_counter() - t0) / batch)
        node.destroy_node()
        ex.shutdown()
    finally:
        rclpy.shutdown(context=ctx)
    return {name: statistics.median(v) for name, v in
            (('publish', publish), ('take_batch', take_batch), ('take_callback', take_callback))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--messages', type=int, default=4000)
    ap.add_argument('--repeats', type=int, default=7)
    args = ap.parse_args()
    configure_transport()
    cost = measure(args.messages, args.repeats)
    events = measure(args.messages, args.repeats, events=True)
    cost['take_events'] = events['take_callback']
    print('rclpy per message (median, µs): '
          + ', '.join(f'{k.replace("_", " ")} {v * 1e6:.1f}' for k, v in cost.items()))
    n = RIDE_S * FS_HZ * PER_SAMPLE
    for label, takes in (('without the recorder', 1), ('with the recorder', 2)):
        for how in ('take_batch', 'take_callback', 'take_events'):
            floor = n * (cost['publish'] + takes * cost[how]) / CORES
            print(f'2 km drive {label}, {how.replace("_", " ")}: floor {floor:.2f} s of CPU '
                  f'per core -> at most {RIDE_S / floor:.0f}x real time (target 100x)')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
