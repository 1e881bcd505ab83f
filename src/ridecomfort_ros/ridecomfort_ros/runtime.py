"""The Jazzy entry-point idiom, written once for every node of the suite.

``rclpy.init``, build the node, spin, end quietly on SIGINT and SIGTERM, always destroy the node
and ``try_shutdown``. The signals are the suite's own, not rclpy's: rclpy's handlers shut the
context down the moment a signal lands, and after that a node can no longer publish, so a
consumer could not tell the road it is leaving (``ridecomfort_ros.progress``: the road would
wait for its heartbeat to time out). Here a handler notes the signal and wakes the executor
(through a wake-up pipe that a small thread watches), the spin loop ends, the node is destroyed
while the context still works (it says goodbye, a recorder closes its bag), and only then is
the context shut down. That also avoids what the plain idiom gets wrong under load, both seen in
this suite's tests:

- a Ctrl-C that lands while rclpy converts a taken message raises inside its C++ code and
  surfaces as ``RuntimeError: Unable to convert call argument ...`` instead of
  KeyboardInterrupt;
- SIGTERM shuts the context down while a callback or the executor's wait set still uses it:
  ``RCLError: ... context is not valid``.
The executor waits at most ``SPIN_WAKE_S`` at a time and checks for a signal in between
(callbacks still run the moment they are ready: the timeout only bounds an idle wait).

Tearing down can itself hang, rarely: Fast DDS's participant destruction (inside
``destroy_node``) now and then never returns when a whole graph leaves at once under load. A
watchdog thread of the interpreter's own (``faulthandler``, which needs no GIL) ends such a
process after ``teardown_timeout_s`` (default ``TEARDOWN_TIMEOUT_S``) with status 1 and the
Python stacks on stderr, instead of leaving it hanging.

Errors of the user's making at start-up (``errors``: a bad parameter value, type or file) print
one line ``<name>: error: ...`` and exit with status 2 (:data:`EXIT_USAGE`), as the CLI does.
"""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import threading
from typing import Callable

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from ride_common.blas import limit_blas_threads

from .transport import configure_transport

SPIN_WAKE_S = 0.5
TEARDOWN_TIMEOUT_S = 10.0
#: Exit status of a node refused at start-up (a bad parameter or file), as the CLI's.
EXIT_USAGE = 2
#: What counts as the user's error at start-up: rclpy's parameter refusals (wrong type, out of
#: range, read-only ...) and the suite's own one-line ValueError/OSError messages.
USER_ERRORS: tuple[type[BaseException], ...] = (ParameterException, ValueError, OSError)


def note_signals() -> list:
    """Remember SIGINT and SIGTERM instead of acting on them at whatever line they land on.

    A KeyboardInterrupt can land anywhere, even in the first line of the ``finally`` that tears
    the node down, and then escape with a traceback and status -2 (seen under load). Noted
    here, the spin loop sees it between two ``spin_once`` calls and ends as for any other
    shutdown (:func:`wake_on_signals` makes an executor waiting in its wait set notice at once).
    """
    seen = []

    def handler(signum, frame):
        seen.append(signum)
    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)
    return seen


def wake_on_signals(executor) -> Callable[[], None]:
    """Wake ``executor`` the moment a signal with a Python handler arrives; return the stop function.

    The interpreter writes the signal's number to a wake-up pipe; a daemon thread reading it triggers
    the executor's guard condition.
    """
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    previous = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)

    def watch():
        try:
            while os.read(read_fd, 1):
                executor.wake()
        except OSError:
            pass
        finally:
            os.close(read_fd)
    threading.Thread(target=watch, name='signal-wake', daemon=True).start()

    def stop():
        signal.set_wakeup_fd(previous)
        os.close(write_fd)                 # the thread's read returns empty: it ends
    return stop


def one_line(exc: BaseException) -> str:
    """Return the first line of an exception's message (rclpy's can be long)."""
    text = str(exc).strip() or exc.__class__.__name__
    return text.splitlines()[0]


def run(make_node: Callable, name: str, args=None, make_executor: Callable | None = None,
        errors: tuple[type[BaseException], ...] = USER_ERRORS,
        done: Callable | None = None, teardown_timeout_s: float = TEARDOWN_TIMEOUT_S,
        blas_threads: int | None = None) -> None:
    """Run the node ``make_node()`` builds until a shutdown signal or ``done(node)`` is true (``name`` labels errors).

    ``make_executor()`` (e.g. a MultiThreadedExecutor; default single-threaded) spins it. Further SIGINT/SIGTERM
    are ignored while it tears down, so a second Ctrl-C cannot cut a bag's closing short.
    ``blas_threads``: run OpenBLAS on that many threads (the nodes that stream at the sample rate
    give 1; :mod:`ride_common.blas`), unless the user's OPENBLAS_NUM_THREADS says otherwise.
    """
    if blas_threads is not None:
        limit_blas_threads(blas_threads)
    try:
        configure_transport()
    except ValueError as exc:                          # e.g. an unknown RIDECOMFORT_DDS
        print(f'{name}: error: {exc}', file=sys.stderr)
        sys.exit(EXIT_USAGE)
    interrupted = note_signals()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node, code, stop_waking = None, 0, None
    try:
        # the executor first: a node whose constructor is refused still leaves a valid executor
        # to shut down (rclpy otherwise prints an AttributeError from its __del__)
        executor = SingleThreadedExecutor() if make_executor is None else make_executor()
        stop_waking = wake_on_signals(executor)
        node = make_node()
        executor.add_node(node)
        while rclpy.ok() and not interrupted and not (done is not None and done(node)):
            executor.spin_once(timeout_sec=SPIN_WAKE_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if interrupted or not rclpy.ok():
            pass                                   # the shutdown signal's own aftermath
        elif isinstance(exc, errors):
            print(f'{name}: error: {one_line(exc)}', file=sys.stderr)
            code = EXIT_USAGE
        else:
            raise
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if stop_waking is not None:
            stop_waking()
        faulthandler.dump_traceback_later(teardown_timeout_s, exit=True)
        if node is not None:
            node.destroy_node()                    # the context still works: goodbyes go out
        rclpy.try_shutdown()
        faulthandler.cancel_dump_traceback_later()
    if code:
        sys.exit(code)
