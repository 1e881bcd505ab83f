"""Plain-pytest helpers for node tests over real DDS (no launch_testing).

Each test gets a private rclpy Context (no signal handlers, always shut down) and an executor
that spins the nodes under test together with the test's own probe node. Discovery stays on
this machine: every test folder's conftest.py calls :func:`configure_test_environment` before
anything initialises rclpy.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path
import sys
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.node import Node

from .services import RESEND_S, call_idempotent

BIN = Path(sys.executable).parent


def configure_test_environment(environ=os.environ) -> None:
    """Keep DDS on this machine only, in a domain of this test run's own (unless one is set).

    The loopback transport, the deprecated ROS_LOCALHOST_ONLY removed (it would override the discovery range),
    and ROS_DOMAIN_ID from the process id, 1-100 (every Fast DDS port of such a domain is valid on Linux), so
    parallel runs do not see each other.

    Under ``pytest -n N`` (pytest-xdist) each worker takes the next domain after the run's
    (worker ``gwK``: the run's domain + K, within 1-100; the run's is the one set, else the
    one of the pytest process that started the workers), so the workers' graphs do not mix
    either; the processes a test starts inherit their worker's domain.
    """
    from .transport import configure_transport
    environ.pop('ROS_LOCALHOST_ONLY', None)
    configure_transport(environ)
    worker = environ.get('PYTEST_XDIST_WORKER', '')
    run_pid = os.getppid() if worker.startswith('gw') else os.getpid()
    environ.setdefault('ROS_DOMAIN_ID', str(1 + run_pid % 100))
    if worker.startswith('gw') and environ.get('RIDECOMFORT_TEST_WORKER') != worker:
        environ['RIDECOMFORT_TEST_WORKER'] = worker      # once per worker, however many conftests
        run_domain = int(environ['ROS_DOMAIN_ID'])
        environ['ROS_DOMAIN_ID'] = str(1 + (run_domain - 1 + int(worker[2:])) % 100)


class Graph:
    """Nodes spun together in one executor of a private context."""

    def __init__(self, context: Context):
        self.context = context
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes: list[Node] = []
        self.probe = self.add(Node('test_probe', context=context))

    def add(self, node: Node) -> Node:
        """Add ``node`` to the graph's executor; return it."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, predicate, timeout: float = 10.0, step: float = 0.01) -> bool:
        """Spin until ``predicate()`` is true or ``timeout`` (s) passes; returns the predicate."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=step)
        return bool(predicate())

    def spin_for(self, seconds: float):
        """Spin the graph for ``seconds``."""
        self.spin_until(lambda: False, timeout=seconds)

    def call(self, client, request, timeout: float = 30.0, idempotent: bool = False):
        """Call a service from the probe and spin until the answer arrives.

        ``idempotent``: the request may be carried out twice (a query, parameters set to
        values), so it is sent again if its reply was lost (:mod:`ridecomfort_ros.services`).
        """
        assert self.spin_until(client.service_is_ready, timeout), f'service {client.srv_name} not available'
        answer = call_idempotent(client, request, lambda future, seconds: self.spin_until(future.done, seconds),
                                 timeout, resend_s=RESEND_S if idempotent else math.inf)
        assert answer is not None, f'no answer from {client.srv_name}'
        return answer

    def close(self):
        """Remove and destroy every node, then shut the executor down."""
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.shutdown()


@contextlib.contextmanager
def spun_in_thread(node: Node, num_threads: int = 4):
    """Spin ``node`` on a multi-threaded executor of its context, in a thread of its own.

    As a node whose main() runs a MultiThreadedExecutor is served; on exit the executor is shut
    down and the node destroyed.
    """
    executor = MultiThreadedExecutor(num_threads=num_threads, context=node.context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        executor.shutdown()
        thread.join(timeout=30)
        node.destroy_node()


@contextlib.contextmanager
def ros_context():
    """Yield an initialised rclpy Context of its own (its own participant); always shut down.

    rclpy installs no signal handlers for a context other than its default one.
    """
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@contextlib.contextmanager
def ros_graph():
    """Yield a :class:`Graph` on a context of its own; shut down afterwards."""
    with ros_context() as context:
        graph = Graph(context)
        try:
            yield graph
        finally:
            graph.close()
