"""Running ``ridecomfort`` as a user would: a subprocess of this interpreter (``python -m
ridecomfort.cli``, which is what the console script runs), so a test sees the exit status,
stdout and stderr exactly, tracebacks included."""

from __future__ import annotations

import json
import os
import subprocess
import sys

COMMAND = (sys.executable, '-m', 'ridecomfort.cli')


def run(*args, timeout: float = 300, check: bool = False) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != 'RIDECOMFORT_DEBUG'}
    proc = subprocess.run([*COMMAND, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=env)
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
