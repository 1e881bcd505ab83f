"""Every node starts with no arguments (and with the config files), and exits cleanly on SIGINT
and SIGTERM: status 0, no traceback."""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from rcl_interfaces.srv import ListParameters

from ridecomfort_ros.testing import ros_graph

BIN = Path(sys.executable).parent
CONFIG = Path(__file__).resolve().parents[1] / 'config'
NAMES = ('road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer')
NODES = {
    'road_profile_node': ['road_profile.yaml'],
    'halfcar_model_node': ['emorv.yaml', 'halfcar_model.yaml'],
    'comfort_eval_node': ['comfort_eval.yaml'],
    'suspension_optimizer_node': ['emorv.yaml', 'suspension_optimizer.yaml'],
}


def start(exe, args=()):
    return subprocess.Popen([str(BIN / exe), *args], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def run_and_stop(procs, sig):
    """Let the nodes come up together, then signal them one at a time, consumers first, so each
    is stopped while the road still streams into it; collect (status, output) each.

    One at a time because a whole graph leaving at once, under load, now and then hangs a
    process inside Fast DDS's participant teardown (``rmw_destroy_node``), a middleware race
    outside the nodes' code; ``ridecomfort_ros.runtime`` bounds it with a watchdog."""
    try:
        # up and spinning: every node in the graph answers a service call (its executor spins:
        # a signal inside rclpy's executor constructor would be a race of rclpy's own)
        with ros_graph() as g:
            assert g.spin_until(lambda: set(NAMES) <= set(g.probe.get_node_names()), 60), g.probe.get_node_names()
            for name in NAMES:
                client = g.probe.create_client(ListParameters, f'/{name}/list_parameters')
                assert g.call(client, ListParameters.Request(), timeout=60, idempotent=True) is not None
        for p in procs:
            assert p.poll() is None, p.stdout.read()
        results = {}
        for i in reversed(range(len(procs))):
            procs[i].send_signal(sig)
            results[i] = (procs[i].wait(timeout=20), procs[i].stdout.read())
        return [results[i] for i in range(len(procs))]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_nodes_exit_cleanly(sig):
    for (code, out), exe in zip(run_and_stop([start(exe) for exe in NODES], sig), NODES):
        assert code == 0, (exe, out)
        assert 'Traceback' not in out, (exe, out)


def test_nodes_take_the_config_files():
    procs = [start(exe, ['--ros-args'] + [a for f in files for a in ('--params-file', str(CONFIG / f))])
             for exe, files in NODES.items()]
    for (code, out), exe in zip(run_and_stop(procs, signal.SIGINT), NODES):
        assert code == 0 and 'Traceback' not in out, (exe, out)


def test_missing_road_file_is_one_clear_line(tmp_path):
    p = start('road_profile_node', ['--ros-args', '-p', 'source:=file', '-p', f'file:={tmp_path / "nope.txt"}'])
    code = p.wait(timeout=30)
    out = p.stdout.read()
    assert code == 2 and 'Traceback' not in out             # a start-up error of the user's: status 2
    assert 'road_profile_node: error:' in out and 'nope.txt' in out


WEDGED_TEARDOWN = '''
import time
import rclpy.node
from ridecomfort_ros import runtime

class Wedged(rclpy.node.Node):
    def __init__(self):
        super().__init__('wedged_teardown')
        self.create_timer(0.05, lambda: print('spinning', flush=True))

    def destroy_node(self):
        time.sleep(120)                  # a teardown that never returns

runtime.run(Wedged, 'wedged', teardown_timeout_s=1.0)
'''


def test_a_wedged_teardown_is_ended_by_the_watchdog():
    # alone on DDS and without shared memory: the watchdog ends it abruptly, and a process that
    # dies inside a shared-memory port's lock leaves that port locked for whoever uses it next
    env = {**os.environ, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF', 'RIDECOMFORT_DDS': 'loopback-udp'}
    p = subprocess.Popen([sys.executable, '-c', WEDGED_TEARDOWN], stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True, env=env)
    try:
        assert p.stdout.readline().strip() == 'spinning'
        p.send_signal(signal.SIGTERM)
        code = p.wait(timeout=60)          # the teardown sleeps 120 s: only the watchdog ends it sooner
        out = p.stdout.read()
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    assert code == 1, (code, out)
    assert 'Timeout' in out and 'destroy_node' in out, out


def _processes_naming(text: str) -> list[int]:
    """PIDs of live processes whose command line holds ``text``."""
    found = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                cmdline = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
                state = next((line for line in (entry / 'status').read_text().splitlines()
                              if line.startswith('State:')), '')
            except OSError:
                continue
            if text in cmdline and 'zombie' not in state:
                found.append(int(entry.name))
    return found


def test_graph_runner_stopped_by_sigterm_stops_its_nodes(tmp_path):
    """``kill`` (SIGTERM) of ``ridecomfort graph`` on an endless road acts as Ctrl-C: the drive
    ends with its summary (status 0) and the runner stops its node processes on the way out
    (they name their parameter files under its --out directory); none is left running."""
    out = tmp_path / 'graph'
    p = subprocess.Popen([str(BIN / 'ridecomfort'), 'graph', '--road', 'iso:C', '--length-m', '0', '--out',
                          str(out)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        vehicle_log = out / 'logs' / 'vehicle.log'
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and p.poll() is None:
            if vehicle_log.is_file() and 'new ride' in vehicle_log.read_text(errors='replace'):
                break
            time.sleep(0.1)                                   # polling a file, not a timing
        assert p.poll() is None and 'new ride' in vehicle_log.read_text(errors='replace')
        assert len(_processes_naming(str(out))) >= 4          # vehicle, comfort, optimizer, road
        p.send_signal(signal.SIGTERM)
        assert p.wait(90) == 0
        printed = p.stdout.read()
        assert 'stopped' in printed
        # an endless road has no last sample: no wall time (not "0.00 s wall")
        assert 'wall time not measured' in printed and '0.00 s wall' not in printed, printed
        deadline = time.monotonic() + 30
        while _processes_naming(str(out)) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _processes_naming(str(out))
    finally:
        if p.poll() is None:
            p.kill()
        for pid in _processes_naming(str(out)):
            os.kill(pid, signal.SIGKILL)
        p.wait()
