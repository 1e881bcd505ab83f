"""Service calls that survive a lost reply.

rmw_fastrtps (Jazzy) drops a service's reply when the server has not matched the client's reply
reader within 100 ms of taking the request ("client will not receive response";
ros2/rmw_fastrtps#390 and #467). ``Client.service_is_ready()`` sees only the client's own side of
the matching, so a request sent as soon as it is true, by a client made just before (a graph's
runner, an optimizer applying its optimum), can wait for an answer that never comes (the likely
cause of the one 60 s wait for a node that was up that ``bench_startup`` met here).

A request that may be carried out twice with the same effect (a summary, a reset before a drive,
parameters set to given values) is sent again when no answer came within ``resend_s``, and the
answer taken is the one to the latest request sent. A service serves the requests of one client
in order (a mutually exclusive callback group, as rclpy's parameter services and the suite's
Trigger services are), so when that answer comes every request sent before it has been carried
out too: nothing the caller sent can still act after it goes on. The replies to the earlier
requests are dropped when they come. Requests that must not run twice (``optimize``) are sent
once.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from rclpy.task import Future

#: Seconds without an answer before an idempotent request is sent again: many times the
#: discovery time of a reply reader on a loaded machine, so a request normally goes once.
RESEND_S = 2.0


def call_idempotent(client, request, wait: Callable[[Future, float], bool], timeout_s: float,
                    resend_s: float = RESEND_S):
    """Return the answer to ``request`` from ``client``'s service, or None after ``timeout_s``.

    ``client``: an rclpy ``Client`` whose service is ready; ``request``: a request that may be
    carried out more than once with the same effect. ``wait(future, seconds)`` waits up to
    ``seconds`` (s) for ``future`` and returns whether it is done: it spins the caller's executor
    or waits on an event set from it. The request is sent again every ``resend_s`` (s) without an
    answer; only the latest one's answer is taken (see the module docstring for why that is safe).
    """
    deadline = time.monotonic() + timeout_s
    while True:
        future = client.call_async(request)
        resend_at = min(deadline, time.monotonic() + resend_s)
        if wait(future, max(0.0, resend_at - time.monotonic())):
            return future.result()
        client.remove_pending_request(future)      # its late answer, if any, is dropped
        if time.monotonic() >= deadline:
            return None


def wait_for_future(future: Future, seconds: float) -> bool:
    """Wait up to ``seconds`` (s) for ``future``, which another thread's executor completes; whether it is done.

    The ``wait`` of :func:`call_idempotent` for a caller inside a callback of a
    multi-threaded executor (the client in a callback group of its own).
    """
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    return done.wait(seconds) or future.done()
