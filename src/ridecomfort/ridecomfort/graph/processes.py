"""The whole ROS graph as processes, without ``ros2 launch``.

``ridecomfort graph`` (and the README's main job) start the suite's nodes as separate
processes with the parameter files of ``config/`` (the vehicle file for the vehicle and the
optimiser), in a namespace if given: the graph of :mod:`ridecomfort.graph.definition`, which
``launch/ride.launch.py`` starts on a real ROS 2 install. Each node's output goes to a log file;
stopping sends SIGINT and waits, then kills what is left.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import yaml

from ridecomfort_ros.transport import configure_transport

from ..config import config_dir
from .definition import NODES, VEHICLE_FILE, namespace_of


def executable(package: str, name: str) -> str:
    """Return the path of a node's executable; OSError when it is nowhere.

    It is looked for beside this Python (a venv's console scripts), on PATH, and where ``ros2
    run`` looks (``<prefix>/lib/<package>/`` of an ament prefix).
    """
    beside = Path(sys.executable).with_name(name)
    if beside.is_file():
        return str(beside)
    found = shutil.which(name)
    if found:
        return found
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'lib' / package / name
        if prefix and candidate.is_file():
            return str(candidate)
    raise OSError(f'cannot find the executable {name} of package {package} (is the workspace installed?)')


class GraphError(ValueError):
    """The graph could not do what was asked: a node refused its parameters or died, a drive did not finish.

    One line, reported as the CLI reports input errors.
    """


@dataclasses.dataclass
class NodeProcess:
    """A started node process: its label, command line, log file and process."""

    name: str
    argv: list[str]
    log: Path
    process: subprocess.Popen

    def running(self) -> bool:
        """Return whether the process has not exited yet."""
        return self.process.poll() is None


class RideGraph:
    """Start and stop the suite's nodes as processes; a context manager that stops them all."""

    def __init__(self, log_dir, config: Path | None = None, vehicle_files=None, namespace: str = ''):
        self.config = Path(config) if config else config_dir()
        self.vehicle_files = list(vehicle_files or [])      # replace config/emorv.yaml
        self.namespace = namespace_of(namespace)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.nodes: dict[str, NodeProcess] = {}

    def command(self, node: str, parameters: dict | None = None, label: str | None = None) -> list[str]:
        """Return the node's command line: its executable and :meth:`ros_args`.

        The parameter files from config/ come first, then ``parameters`` in a parameter file of
        their own keyed ``/**/<node>`` (later files win; ``-p`` would lose against the node's
        entries in config/), and the namespace.
        """
        spec = NODES[node]
        return [executable(spec.package, spec.executable)] + self.ros_args(node, parameters, label)

    def ros_args(self, node: str, parameters: dict | None = None, label: str | None = None) -> list[str]:
        """Return the ``--ros-args ...`` of :meth:`command` (also a Node's ``cli_args`` in one process)."""
        spec = NODES[node]
        argv = ['--ros-args']
        if self.namespace:
            argv += ['-r', f'__ns:={self.namespace}']
        for f in spec.files:
            paths = self.vehicle_files if (f == VEHICLE_FILE and self.vehicle_files) else [self.config / f]
            for path in paths:
                argv += ['--params-file', str(path)]
        if parameters:
            overrides = self.log_dir / f'{label or node}.params.yaml'
            overrides.write_text(yaml.safe_dump({f'/**/{spec.name}': {'ros__parameters': dict(parameters)}}),
                                 encoding='utf-8')
            argv += ['--params-file', str(overrides)]
        return argv

    def start(self, node: str, parameters: dict | None = None, label: str | None = None) -> NodeProcess:
        """Start the ``node`` role as a process named ``label``, its output into ``<label>.log``."""
        label = label or node
        if label in self.nodes and self.nodes[label].running():
            raise GraphError(f'{label} is already running')
        argv = self.command(node, parameters, label)
        log = self.log_dir / f'{label}.log'
        env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
        configure_transport(env)
        with open(log, 'ab') as out:
            process = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env)
        self.nodes[label] = NodeProcess(label, argv, log, process)
        return self.nodes[label]

    def stop(self, label: str, timeout: float = 10.0) -> int | None:
        """SIGINT, wait up to ``timeout`` s, then SIGKILL; returns the exit status."""
        proc = self.nodes[label].process
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        return proc.returncode

    def check(self):
        """Raise if a node has died, with the end of its log."""
        for node in self.nodes.values():
            if not node.running() and node.process.returncode not in (0, -signal.SIGINT):
                lines = node.log.read_text(errors='replace').strip().splitlines()
                said = [line for line in lines if ': error: ' in line][-1:] or lines[-3:]
                raise GraphError(f'{node.name} exited with status {node.process.returncode}: ' + ' | '.join(said))

    def close(self):
        """Stop every node process (SIGINT, then SIGKILL after the timeout)."""
        for label in list(self.nodes):
            self.stop(label)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@contextlib.contextmanager
def terminate_as_interrupt():
    """Make SIGTERM raise KeyboardInterrupt in the main thread while inside, as SIGINT does.

    So a runner stopped by ``kill`` or a service manager stops its node processes on the way out
    instead of leaving them running.
    """
    def interrupt(signum, frame):
        raise KeyboardInterrupt(f'signal {signum}')
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def wait_for(predicate, timeout: float, graph: RideGraph | None = None, spin=None, step: float = 0.05) -> bool:
    """Wait up to ``timeout`` s until ``predicate()``; return whether it held.

    ``spin(step)`` is called meanwhile (e.g. an executor's spin_once), and the graph's processes
    are checked for crashes.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if graph is not None:
            graph.check()
        if spin is not None:
            spin(step)
        else:
            time.sleep(step)
    return bool(predicate())
