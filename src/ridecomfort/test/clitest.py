"""Running ``ridecomfort`` as a user would: a process of its own running ``python -m
ridecomfort.cli`` (what the console script runs), so a test sees the exit status, stdout and
stderr exactly, tracebacks included.

Each command is a fresh process forked from a zygote: a ``python`` of this venv that has
imported the CLI, its verbs and the numerical libraries once (what every command would import
again), and forks a child per command. The child takes the command's environment, working
directory, arguments and its own stdin (``/dev/null``), stdout and stderr, runs the module as
``__main__`` as ``python -m`` does and exits as that interpreter exits (status of
``SystemExit``, 1 and the traceback for an uncaught exception, ``-N`` for signal N): its
non-daemon threads joined, its ``atexit`` handlers run, stdout and stderr flushed, then
``os._exit`` with that status. Only the teardown of the interpreter's modules and objects is
left out: in a forked child, freeing what it shares with the zygote writes to (and so copies)
nearly every page, which cost a short command ten times its own CPU time. The suite runs a
few hundred commands; a short one spent most of its CPU time importing, a long one (a ride,
an optimisation, a report) much less.
"""

from __future__ import annotations

import atexit
import json
import locale
import os
import subprocess
import sys
import tempfile
import threading

COMMAND = (sys.executable, '-m', 'ridecomfort.cli')

#: What the commands import, loaded once by the zygote (a name that no longer exists is skipped:
#: it only costs each child that import again).
PRELOAD = ('numpy', 'scipy.linalg', 'scipy.signal', 'scipy.optimize', 'scipy.integrate', 'scipy.stats',
           'halfcar_model.ride', 'halfcar_model.simulate', 'halfcar_model.vehicle', 'comfort_eval.assess',
           'comfort_eval.bag_analysis', 'road_profile.synthesis', 'road_profile.measured',
           'suspension_optimizer.optimize', 'ride_bag', 'ride_bag.reader')

ZYGOTE = r'''
import json, os, select, signal, sys
from importlib import import_module

# what ridecomfort.cli imports, not the module itself: the child runs it as __main__ (as
# ``python -m`` does, which leaves ``ridecomfort.cli`` out of sys.modules)
import ridecomfort.arguments
from ridecomfort.commands import VERBS
for name in [*(f'ridecomfort.commands.{verb}' for verb in VERBS), *json.loads(sys.argv[1])]:
    try:
        import_module(name)
    except ImportError:
        pass


def serve():
    """One command at a time: fork, wait (up to its timeout), answer its exit status; in the
    child, return the request."""
    for line in sys.stdin:
        request = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            return request
        done = os.pidfd_open(pid)
        finished = bool(select.select([done], [], [], request['timeout'])[0])
        if not finished:
            os.kill(pid, signal.SIGKILL)
        _, status = os.waitpid(pid, 0)
        os.close(done)
        print(json.dumps({'status': os.waitstatus_to_exitcode(status), 'timed_out': not finished}), flush=True)
    raise SystemExit(0)


request = serve()
for fd, path, flags in ((0, os.devnull, os.O_RDONLY), (1, request['stdout'], os.O_WRONLY | os.O_TRUNC),
                        (2, request['stderr'], os.O_WRONLY | os.O_TRUNC)):
    opened = os.open(path, flags)
    os.dup2(opened, fd)
    os.close(opened)
os.chdir(request['cwd'])
os.environ.clear()
os.environ.update(request['env'])
sys.argv = [sys.argv[0], *request['argv']]
del serve, request
assert 'ridecomfort.cli' not in sys.modules
import atexit, runpy, threading
try:
    runpy.run_module('ridecomfort.cli', run_name='__main__', alter_sys=True)
    status = 0
except SystemExit as exc:
    if exc.code is not None and not isinstance(exc.code, int):
        raise                                  # a message: the interpreter prints it, status 1
    status = exc.code or 0
except KeyboardInterrupt:
    raise                                      # the interpreter ends itself by SIGINT
except BaseException:
    sys.excepthook(*sys.exc_info())
    status = 1
# what the interpreter does on exit before its teardown, in its order
threading._shutdown()
atexit._run_exitfuncs()
for stream in (sys.stdout, sys.stderr):
    stream.flush()
os._exit(status)
'''


class _Zygote:
    """The forking server of this test process (started on first use, ended at exit)."""

    def __init__(self):
        self.proc: subprocess.Popen | None = None
        self.lock = threading.Lock()
        atexit.register(self.close)

    def _start(self, env):
        self.proc = subprocess.Popen([sys.executable, '-c', ZYGOTE, json.dumps(PRELOAD)], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env)

    def run(self, argv, env, timeout):
        with self.lock, tempfile.TemporaryDirectory(prefix='clitest-') as tmp:
            paths = {name: os.path.join(tmp, name) for name in ('stdout', 'stderr')}
            for path in paths.values():
                open(path, 'wb').close()
            if self.proc is None or self.proc.poll() is not None:
                self._start(env)
            request = {'argv': argv, 'env': env, 'cwd': os.getcwd(), 'timeout': timeout, **paths}
            self.proc.stdin.write(json.dumps(request) + '\n')
            self.proc.stdin.flush()
            line = self.proc.stdout.readline()
            if not line:
                raise RuntimeError(f'the clitest zygote ended (status {self.proc.wait()})')
            answer = json.loads(line)
            out, err = (_text(paths[name]) for name in ('stdout', 'stderr'))
        if answer['timed_out']:
            raise subprocess.TimeoutExpired([*COMMAND, *argv], timeout, out, err)
        return subprocess.CompletedProcess([*COMMAND, *argv], answer['status'], out, err)

    def close(self):
        if self.proc is not None and self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def _text(path) -> str:
    """A captured stream as ``subprocess.run(text=True)`` reads it (locale encoding, universal
    newlines)."""
    with open(path, 'rb') as f:
        data = f.read()
    return data.decode(locale.getpreferredencoding(False)).replace('\r\n', '\n').replace('\r', '\n')


_ZYGOTE = _Zygote()


def run(*args, timeout: float = 300, check: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != 'RIDECOMFORT_DEBUG'}
    proc = _ZYGOTE.run([str(a) for a in args], env, timeout)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def run_json(*args, timeout: float = 300):
    """The ``--json`` result of a command that must succeed."""
    return json.loads(run(*args, '--json', timeout=timeout, check=True).stdout)


def assert_one_line_error(proc, *fragments):
    """Exit status 2, no traceback, exactly one ``error:`` line (the last), naming ``fragments``."""
    assert proc.returncode == 2, proc.stderr
    assert 'Traceback' not in proc.stderr, proc.stderr
    lines = proc.stderr.strip().splitlines()
    error = [line for line in lines if 'error:' in line]
    assert len(error) == 1, proc.stderr
    assert lines[-1] == error[0]              # a usage block or a deprecation notice, if any, comes first
    for fragment in fragments:
        assert fragment in error[0], (fragment, error[0])
