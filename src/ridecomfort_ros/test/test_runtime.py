"""What :func:`ridecomfort_ros.runtime.run` promises a node's process, over real processes.

``run()`` owns the rclpy context and the exit status, so each case is a process of the tiny
node ``runtime_child.py``. They are started together once for the module (their start-up is
most of the cost) and each test waits for its own child's lines, never a fixed time:

* SIGINT and SIGTERM while spinning end the process with status 0 and no traceback, after the
  node was destroyed while the context still worked;
* ``done(node)`` ends the spin by itself with status 0;
* a teardown that never returns is ended by the watchdog with status 1 and the stacks on stderr;
* a user's error at start-up (the node refused while built, a wrong-typed ``--ros-args``
  override, an unknown ``RIDECOMFORT_DDS``) is one line ``runtime_child: error: ...``, status 2;
* an error of the code's (a callback raising) is not swallowed: a traceback, status 1;
* ``--ros-args`` reaches the node (a remapped name and a parameter).

Each child is alone on DDS (``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``: its participant discovers no
other): what is tested here is the process's own life, and nine participants of one graph that
start together and several of which leave within the same second are what, now and then under
load, hangs one inside Fast DDS's teardown (``rmw_destroy_node``, below rclpy's ``destroy_node``;
``tests/test_node_processes.py`` stops its graph one node at a time for the same reason). It hung
the ``done`` child for its whole 30 s watchdog once, in CI. The ``hang`` child, which the watchdog
ends abruptly, also has no shared memory (``RIDECOMFORT_DDS=loopback-udp``, as every process the
suite kills): a process that dies inside a shared-memory port's lock leaves the port locked.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading

import pytest

from ridecomfort_ros.runtime import EXIT_USAGE, one_line

CHILD = Path(__file__).with_name('runtime_child.py')
#: Generous bounds for a loaded machine (a child starts in about a second when quiet).
LINE_TIMEOUT_S = 120.0
EXIT_TIMEOUT_S = 60.0


class Child:
    """A runtime_child.py process whose stdout and stderr lines are collected as they come."""

    def __init__(self, *args: str, **env: str):
        environ = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', **env}
        self.proc = subprocess.Popen([sys.executable, str(CHILD), *args], env=environ, text=True,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.out: list[str] = []
        self.err: list[str] = []
        self._changed = threading.Condition()
        self._readers = [threading.Thread(target=self._read, args=pair, daemon=True)
                         for pair in ((self.proc.stdout, self.out), (self.proc.stderr, self.err))]
        for reader in self._readers:
            reader.start()

    def _read(self, stream, lines: list[str]) -> None:
        for line in stream:
            with self._changed:
                lines.append(line)
                self._changed.notify_all()
        with self._changed:
            lines.append('')                        # end of stream
            self._changed.notify_all()

    def line(self, prefix: str) -> str:
        """The first stdout line starting with ``prefix``, waiting for it (fails if it never comes)."""
        def found():
            return next((line for line in self.out if line.startswith(prefix)), None)
        with self._changed:
            self._changed.wait_for(lambda: found() is not None or '' in self.out, LINE_TIMEOUT_S)
            line = found()
        assert line is not None, f'no line {prefix!r}; stdout {self.out}, stderr {self.err}'
        return line.rstrip('\n')

    def status(self) -> int:
        """Wait for the exit; the status (the output is then complete)."""
        code = self.proc.wait(timeout=EXIT_TIMEOUT_S)
        for reader in self._readers:
            reader.join(timeout=EXIT_TIMEOUT_S)
        return code

    @property
    def stdout(self) -> str:
        return ''.join(self.out)

    @property
    def stderr(self) -> str:
        return ''.join(self.err)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


@pytest.fixture(scope='module')
def children():
    started = {
        'sigint': Child('spin', '--ros-args', '-r', '__node:=renamed_child', '-p', 'gain:=2.5'),
        'sigterm': Child('spin'),
        'done': Child('done'),
        'hang': Child('hang', RIDECOMFORT_DDS='loopback-udp'),
        'raise': Child('raise'),
        'refuse': Child('refuse'),
        'wrong_type': Child('spin', '--ros-args', '-p', 'gain:=40'),
        'out_of_range': Child('spin', '--ros-args', '-p', 'gain:=-1.0'),
        'unknown_dds': Child('spin', RIDECOMFORT_DDS='carrier-pigeon'),
    }
    try:
        yield started
    finally:
        for child in started.values():
            child.stop()


@pytest.mark.parametrize('case, signum', [('sigint', signal.SIGINT), ('sigterm', signal.SIGTERM)])
def test_a_shutdown_signal_ends_with_status_0_after_the_node_is_destroyed(children, case, signum):
    child = children[case]
    child.line('spinning')
    child.proc.send_signal(signum)
    assert child.status() == 0, child.stderr
    assert 'Traceback' not in child.stderr and 'Error' not in child.stderr, child.stderr
    assert child.out.index('destroying\n') < child.out.index('destroyed\n')


def test_ros_args_reach_the_node(children):
    assert children['sigint'].line('spinning') == 'spinning /renamed_child gain=2.5'
    assert children['sigterm'].line('spinning') == 'spinning /runtime_child gain=1.0'


def test_done_ends_the_spin_with_status_0(children):
    child = children['done']
    assert child.status() == 0, child.stderr
    assert child.stdout.splitlines() == ['spinning /runtime_child gain=1.0', 'destroying', 'destroyed']
    assert child.stderr == ''


def test_the_watchdog_ends_a_teardown_that_never_returns_with_status_1_and_the_stacks(children):
    child = children['hang']
    child.line('spinning')
    child.proc.send_signal(signal.SIGINT)
    child.line('destroying')
    assert child.status() == 1
    assert 'destroyed' not in child.stdout
    assert child.stderr.startswith('Timeout (0:00:01)!'), child.stderr
    assert f'File "{CHILD}", line' in child.stderr and ' in destroy_node' in child.stderr
    assert 'runtime.py' in child.stderr                         # the stack goes down to run()


def test_an_error_in_a_callback_is_not_swallowed(children):
    child = children['raise']
    assert child.status() == 1
    assert 'Traceback' in child.stderr and 'RuntimeError: the callback failed' in child.stderr
    assert 'destroyed' in child.stdout                         # torn down all the same


@pytest.mark.parametrize('case, line', [
    ('refuse', 'runtime_child: error: the road file is empty'),
    ('wrong_type', 'runtime_child: error: gain: 40 is an integer; write 40.0 (a double parameter)'),
    ('unknown_dds', 'runtime_child: error: RIDECOMFORT_DDS must be loopback, loopback-udp or network, '
                    "not 'carrier-pigeon'"),
])
def test_a_users_error_at_start_up_is_one_line_and_status_2(children, case, line):
    child = children[case]
    assert child.status() == EXIT_USAGE
    assert child.stderr == line + '\n'
    assert 'spinning' not in child.stdout


def test_a_value_rclpy_refuses_at_start_up_is_one_line_and_status_2(children):
    child = children['out_of_range']
    assert child.status() == EXIT_USAGE
    (line,) = child.stderr.splitlines()
    assert line.startswith('runtime_child: error: ') and 'gain' in line and '-1.0' in line, line


def test_one_line_is_the_first_line_or_the_exception_name():
    assert one_line(ValueError('first\nsecond')) == 'first'
    assert one_line(ValueError('  \n padded \n')) == 'padded'
    assert one_line(KeyError()) == 'KeyError'
