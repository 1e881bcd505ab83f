"""call_idempotent over real DDS: a request without an answer is sent again, and the answer taken
is the latest request's.

The server, in a participant of its own spun by a multi-threaded executor, numbers the requests
it takes and answers each with its number. To stand for a lost reply, the first request's answer
is held back until the second request has come (a reentrant callback group lets the second run
meanwhile); nothing waits on a fixed time.
"""

from __future__ import annotations

import contextlib
import threading

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.node import Node
from std_srvs.srv import Trigger

from ridecomfort_ros.services import call_idempotent, wait_for_future
from ridecomfort_ros.testing import ros_context, ros_graph, spun_in_thread

#: Generous bounds for a loaded machine; the calls end as soon as their answers come.
TIMEOUT_S = 60.0


class NumberingServer:
    """A Trigger service answering request k with message ``str(k)``; request 1 is answered only
    after request 2 has come when ``hold_first``."""

    def __init__(self, context: Context, name: str, hold_first: bool):
        self.node = Node(f'{name.strip("/")}_server', context=context)
        self.taken = 0
        self.first_answered = threading.Event()
        self._second_came = threading.Event()
        self._hold_first = hold_first
        self._lock = threading.Lock()
        self.node.create_service(Trigger, name, self._serve, callback_group=ReentrantCallbackGroup())

    def _serve(self, request, response):
        with self._lock:
            self.taken += 1
            number = self.taken
        if number == 2:
            self._second_came.set()
        if number == 1 and self._hold_first:
            self._second_came.wait(TIMEOUT_S)
        response.success, response.message = True, str(number)
        if number == 1:
            self.first_answered.set()
        return response


@contextlib.contextmanager
def serving(name: str, hold_first: bool):
    """Yield a NumberingServer spun in a thread of its own, on a context of its own."""
    with ros_context() as context:
        server = NumberingServer(context, name, hold_first)
        with spun_in_thread(server.node):
            yield server


def spinning_wait(graph):
    """The ``wait`` of call_idempotent for a caller that spins its own executor."""
    def wait(future, seconds):
        return graph.spin_until(future.done, seconds)
    return wait


def test_a_request_without_an_answer_is_sent_again_and_the_latest_answer_is_taken():
    with serving('/numbered_held', hold_first=True) as server, ros_graph() as g:
        client = g.probe.create_client(Trigger, '/numbered_held')
        assert g.spin_until(client.service_is_ready, TIMEOUT_S)
        answer = call_idempotent(client, Trigger.Request(), spinning_wait(g), TIMEOUT_S, resend_s=0.5)
        # the latest request's answer: every request sent had been taken, none is still to come
        assert answer is not None and answer.message == str(server.taken)
        assert server.taken >= 2
        # the first request's late answer comes after and is dropped: nothing waits for it
        assert server.first_answered.wait(TIMEOUT_S)
        assert g.spin_until(lambda: not client._pending_requests, TIMEOUT_S)


def test_a_request_answered_in_time_is_sent_once():
    with serving('/numbered_prompt', hold_first=False) as server, ros_graph() as g:
        client = g.probe.create_client(Trigger, '/numbered_prompt')
        assert g.spin_until(client.service_is_ready, TIMEOUT_S)
        answer = call_idempotent(client, Trigger.Request(), spinning_wait(g), TIMEOUT_S, resend_s=TIMEOUT_S)
        assert answer is not None and answer.message == '1' and server.taken == 1


def test_a_caller_inside_a_multi_threaded_executor_waits_on_the_future():
    """wait_for_future: the optimizer's case, the client's answers taken by another thread."""
    with serving('/numbered_threaded', hold_first=True) as server, ros_context() as context, \
            spun_in_thread(Node('threaded_caller', context=context), num_threads=2) as node:
        client = node.create_client(Trigger, '/numbered_threaded')
        assert client.wait_for_service(timeout_sec=TIMEOUT_S)
        answer = call_idempotent(client, Trigger.Request(), wait_for_future, TIMEOUT_S, resend_s=0.5)
        assert answer is not None and answer.message == str(server.taken) and server.taken >= 2
