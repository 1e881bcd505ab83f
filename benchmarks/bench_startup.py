"""Where users wait: node start-up, graph start-up and CLI latency, each beside its reference.

Side by side in one run, round-robin (the machine's load hits both alike), medians:

- **nodes**: each node as the graph starts it (its console script, the parameter files of
  ``config/``), exec until it is *ready* as seen from outside over DDS: its first output heard
  by a probe node in this process, which is only possible once its publishers, subscriptions,
  services or action server exist, its parameters are checked and its first input is handled.
  The road: the first ``road/profile`` block; the vehicle: the first seat Imu after the probe's
  road blocks; the comfort monitor and the recorder: the first ``~/progress`` after the probe's
  seat Imus; the optimiser: its answer to an ``~/optimize`` goal; the player: the first message
  of a small bag (``wait_for_subscribers: 1``). Against the node's minimal rclpy twin
  (``benchmarks/minimal_nodes.py``: the same publishers, subscriptions, services and action
  server, the plain rclpy idiom, no numerics). Also printed: the CPU time of each, the node
  module's import alone (a fresh interpreter), and the road again with its fixed handshake
  sleep set to 0 (a sitecustomize patches the constant as the module loads): how much of its
  start-up the sleep is;
- **graph**: ``ridecomfort graph --length-m 100 --json``'s ``drive.startup_s`` (processes
  starting, discovery, the handshake, until the road's first sample) against five minimal
  rclpy nodes started together until all five are heard; and the graph with the handshake's
  fixed sleeps set to 0;
- **cli**: ``ridecomfort params --json``, ``modes``, ``frf``, ``bag info``, ``--help`` against
  ``python -c "import numpy"``; ``ridecomfort optimize --json`` against ``python -c "import
  scipy.optimize"``; run as from a user's shell (the ROS wheels' bootstrap re-executes every
  fresh interpreter once, the references' too);
- **first-run**: in a fresh clone of this commit, the first ``ridecomfort graph --length-m 100``
  after the set-up against the second, without and with the set-up's ``tools/build_kernels.py``
  (the kernels built ahead of time, numba's cache, the bytecode).

Targets (issue 26): every node and the graph within 1.5x of their references, the light verbs
under 1.5x numpy's import, ``optimize`` under 1.5x scipy.optimize's.

With ``--before REV`` each row is also measured with the sources of another commit (a clone
first on PYTHONPATH, this venv), interleaved: the before and after figures of one run.

    .venv/bin/python benchmarks/bench_startup.py [--repeats 5] [--only nodes,graph,cli,first-run] [--before main]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import resource
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time

os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 100))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from rclpy.subscription import Subscription  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from ride_bag.cdr.encode import imu_messages, path_message  # noqa: E402
from ride_comfort_interfaces.action import Optimize  # noqa: E402
from ride_common.constants import GRAVITY  # noqa: E402
from ride_common.names import ROAD_PROFILE, SEAT_IMU  # noqa: E402
from ridecomfort.graph.definition import NODES  # noqa: E402
from ridecomfort.graph.processes import RideGraph, executable  # noqa: E402
from ridecomfort_ros import profiles  # noqa: E402
from ridecomfort_ros.transport import configure_transport  # noqa: E402

HERE = Path(__file__).resolve().parent
PYTHON = sys.executable
BIN = Path(sys.executable).parent
TARGET = 1.5
ROLES = ('road', 'vehicle', 'comfort', 'optimizer', 'recorder', 'player')
READY_TIMEOUT_S = 60.0
#: The fixed sleeps of the start-up handshake (module, constant), reported where they exist.
HANDSHAKE_SLEEPS = (('road_profile.road_profile_node', 'DISCOVERY_SETTLE_S'),
                    ('halfcar_model.halfcar_model_node', 'SETTLE_S'))
#: The sleep on a node's own start-up path here (the vehicle's holds only with wait_for_subscribers).
ROLE_SLEEPS = {'road': HANDSHAKE_SLEEPS[0]}
#: The probe's streams: 200 Hz of ride, published at 5x real time in blocks.
FS_HZ, SPEED = 200.0, 30 / 3.6
BLOCK, PERIOD_S = 50, 0.05


#: With ``--before REV``: the PYTHONPATH that runs that commit's sources (a clone) with this venv.
BEFORE: dict[str, str] = {}


def node_env(before: bool = False) -> dict:
    env = {**os.environ, 'PYTHONUNBUFFERED': '1', **(BEFORE if before else {})}
    env.pop('PYTHONDONTWRITEBYTECODE', None)      # as a user's shell: the warm-up writes the .pyc
    configure_transport(env)
    return env


def shell_env(before: bool = False) -> dict:
    """The environment of a user's shell: without what the ROS wheels' bootstrap set for this
    interpreter (a fresh ``ridecomfort`` from a shell re-executes itself once to set it)."""
    env = {**os.environ, **(BEFORE if before else {})}
    for name in ('_ROS_WHEELS_BOOTSTRAP_COMPLETE', 'LD_LIBRARY_PATH', 'PYTHONDONTWRITEBYTECODE'):
        env.pop(name, None)
    return env


def source_path(clone: Path) -> str:
    """PYTHONPATH entries that put a checkout's packages before this venv's editable ones."""
    return os.pathsep.join(str(p.parent.parent) for p in sorted(clone.glob('src/*/*/__init__.py'))
                           if p.parent.name == p.parent.parent.name)


def clone_at(rev: str, into: Path) -> Path:
    subprocess.run(['git', 'clone', '-q', '--no-hardlinks', str(HERE.parent), str(into)], check=True, timeout=300)
    subprocess.run(['git', '-C', str(into), 'checkout', '-q', rev], check=True, timeout=60)
    return into


def prepare_before(rev: str, tmp: Path):
    """Measure ``rev``'s sources beside this commit's (``--before``): a clone, warmed up by one
    graph and one optimisation (its bytecode and numba's cache written)."""
    clone = clone_at(rev, tmp / 'before')
    BEFORE['PYTHONPATH'] = source_path(clone)
    run_graph(tmp / 'before-warm', node_env(before=True))
    run_once([str(BIN / 'ridecomfort'), 'optimize', '--json'], shell_env(before=True))


class Probe:
    """A node in this process, spun in a thread, that stimulates the node under test and
    notes when its first answer arrives."""

    def __init__(self):
        self.context = Context()
        rclpy.init(context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = Node('startup_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:                # an entity destroyed under the executor's feet
                if not self.context.ok():
                    return

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(5)


class Stimulus:
    """What the probe does for one role: entities created before the node starts, ``hit()``
    called on the node's first answer, everything destroyed after."""

    def __init__(self, probe: Probe, role: str):
        self.node = probe.node
        self.ready_at: float | None = None
        self.event = threading.Event()
        self.entities: list = []
        self.timers: list = []
        self.client = None
        self.k = 0
        getattr(self, f'_{role}')()

    def hit(self, *_):
        if self.ready_at is None:
            self.ready_at = time.perf_counter()
            self.event.set()

    def _sub(self, cls, topic, qos):
        self.entities.append(self.node.create_subscription(cls, topic, self.hit, qos, raw=True))

    def _pub(self, cls, topic, qos):
        pub = self.node.create_publisher(cls, topic, qos)
        self.entities.append(pub)
        return pub

    def _every(self, period, fn):
        self.timers.append(self.node.create_timer(period, fn))

    def _imu_stream(self):
        pub = self._pub(Imu, '/' + SEAT_IMU, profiles.STREAM_QOS)

        def tick():
            stamps = ((1.0 + (self.k + np.arange(BLOCK)) / FS_HZ) * 1e9).astype(np.int64)
            self.k += BLOCK
            for data in imu_messages(stamps, np.tile([0.0, 0.0, GRAVITY], (BLOCK, 1))):
                pub.publish(data)
        self._every(PERIOD_S, tick)

    def _road(self):
        from nav_msgs.msg import Path as PathMsg
        self._sub(PathMsg, '/' + ROAD_PROFILE, profiles.ROAD_QOS)

    def _vehicle(self):
        from nav_msgs.msg import Path as PathMsg
        self._sub(Imu, '/' + SEAT_IMU, profiles.STREAM_QOS)
        pub = self._pub(PathMsg, '/' + ROAD_PROFILE, profiles.ROAD_QOS)
        rng = np.random.default_rng(0)

        def tick():
            k = self.k + np.arange(BLOCK)
            self.k += BLOCK
            position = np.column_stack([k * SPEED / FS_HZ, np.zeros(BLOCK), 0.01 * rng.standard_normal(BLOCK)])
            pub.publish(path_message((k / FS_HZ * 1e9).astype(np.int64), position))
        self._every(PERIOD_S, tick)

    def _comfort(self):
        self._sub(Header, '/comfort_eval/progress', profiles.PROGRESS_QOS)
        self._imu_stream()

    def _recorder(self):
        self._sub(Header, '/bag_recorder/progress', profiles.PROGRESS_QOS)
        self._imu_stream()

    def _player(self):
        self._sub(Imu, '/' + SEAT_IMU, profiles.STREAM_QOS)

    def _optimizer(self):
        self.client = ActionClient(self.node, Optimize, '/suspension_optimizer/optimize')
        self.sent = False

        def tick():
            if not self.sent and self.client.server_is_ready():
                self.sent = True
                self.client.send_goal_async(Optimize.Goal()).add_done_callback(self.hit)
        self._every(0.005, tick)

    def close(self):
        for timer in self.timers:
            self.node.destroy_timer(timer)
        if self.client is not None:
            self.client.destroy()
        for entity in self.entities:
            if isinstance(entity, Subscription):
                self.node.destroy_subscription(entity)
            else:
                self.node.destroy_publisher(entity)


def stop(proc: subprocess.Popen):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def children_cpu() -> float:
    """CPU time (user + system) of this process's ended children so far, s."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_ready(probe: Probe, role: str, argv: list[str], log: Path, env: dict) -> tuple[float, float]:
    """Exec of ``argv`` until the probe hears the node's first answer, s; and the CPU time the
    process used in all (start-up, then stopping at once), s."""
    stimulus = Stimulus(probe, role)
    try:
        with open(log, 'ab') as out:
            cpu0, t0 = children_cpu(), time.perf_counter()
            proc = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=env)
        try:
            if not stimulus.event.wait(READY_TIMEOUT_S):
                raise SystemExit(f'{role}: not ready within {READY_TIMEOUT_S:g} s ({" ".join(argv)}; log {log})')
        finally:
            stop(proc)
        return stimulus.ready_at - t0, children_cpu() - cpu0
    finally:
        stimulus.close()


def write_bag(path: Path, seconds: float = 5.0):
    """A small bag of the seat Imu at 200 Hz (the player's input)."""
    from ride_bag.writer import BagWriter
    n = int(seconds * FS_HZ)
    stamps = ((1.0 + np.arange(n) / FS_HZ) * 1e9).astype(np.int64)
    with BagWriter(path) as writer:
        writer.add_topic('/' + SEAT_IMU, 'sensor_msgs/msg/Imu')
        for t, data in zip(stamps, imu_messages(stamps, np.tile([0.0, 0.0, GRAVITY], (n, 1)))):
            writer.write('/' + SEAT_IMU, data, int(t))


def node_commands(tmp: Path, bag: Path, run) -> dict[str, list[str]]:
    """Each node's command as the graph starts it (the recorder's output is new for every ``run``)."""
    graph = RideGraph(tmp / 'params')
    commands = {role: graph.command(role) for role in ('road', 'vehicle', 'comfort', 'optimizer')}
    commands['recorder'] = graph.command('recorder', {'output': str(tmp / f'rec{run}')}, label=f'rec{run}')
    commands['player'] = [executable('ride_bag', 'bag_player_node'), '--ros-args', '-p', f'bag:={bag}',
                          '-p', 'wait_for_subscribers:=1']
    return commands


def import_time(module: str, repeats: int) -> float:
    return statistics.median(run_once([PYTHON, '-c', f'import {module}'], node_env())[0] for _ in range(repeats))


def run_once(argv, env: dict) -> tuple[float, float]:
    """(wall time, CPU time) of a command, s."""
    cpu0, t0 = children_cpu(), time.perf_counter()
    proc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env, timeout=600)
    elapsed, cpu = time.perf_counter() - t0, children_cpu() - cpu0
    if proc.returncode:
        raise SystemExit(f'{" ".join(map(str, argv))} failed ({proc.returncode}): {proc.stderr.decode()[-400:]}')
    return elapsed, cpu


def sleep_value(module: str, name: str) -> float:
    import importlib
    return getattr(importlib.import_module(module), name, 0.0) or 0.0


def handshake_sleeps() -> str:
    found = [f'{module}.{name} = {sleep_value(module, name):g} s' for module, name in HANDSHAKE_SLEEPS
             if sleep_value(module, name)]
    return ', '.join(found) or 'none'


#: A sitecustomize that sets the handshake sleeps to 0 as their modules load (how much of the
#: start-up they are: the same nodes, started the same way, without them).
NO_SLEEPS = '''
import importlib.abc, sys
PATCH = %r


class _NoSleeps(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name not in PATCH:
            return None
        for finder in sys.meta_path:
            spec = finder.find_spec(name, path, target) if finder is not self else None
            if spec is not None:
                run = spec.loader.exec_module

                def exec_module(module, run=run):
                    run(module)
                    setattr(module, PATCH[name], 0)
                spec.loader.exec_module = exec_module
                return spec
        return None


sys.meta_path.insert(0, _NoSleeps())
'''


def no_sleeps_env(tmp: Path, env: dict) -> dict:
    """``env`` with the handshake sleeps set to 0 in every Python process it starts."""
    site = tmp / 'no_sleeps'
    site.mkdir(exist_ok=True)
    (site / 'sitecustomize.py').write_text(NO_SLEEPS % dict(HANDSHAKE_SLEEPS))
    return {**env, 'PYTHONPATH': os.pathsep.join(p for p in (str(site), env.get('PYTHONPATH')) if p)}


def bench_nodes(repeats: int, tmp: Path, roles=ROLES):
    bag = tmp / 'bag'
    write_bag(bag)
    probe = Probe()
    sleeps = {role: sleep for role, sleep in ROLE_SLEEPS.items() if sleep_value(*sleep)}
    times = {role: {'ours': [], 'twin': [], 'no sleep': [], 'before': []} for role in roles}
    try:
        for run in range(repeats):
            for role in roles:
                command = {label: node_commands(tmp, bag, f'{run}{label}')[role] for label in ('a', 'b', 'c')}
                variants = [('ours', command['a'], node_env()),
                            ('twin', [PYTHON, str(HERE / 'minimal_nodes.py'), role], node_env())]
                if role in sleeps:
                    variants.append(('no sleep', command['b'], no_sleeps_env(tmp, node_env())))
                if BEFORE:
                    variants.append(('before', command['c'], node_env(before=True)))
                for which, argv, env in (variants if run % 2 == 0 else variants[::-1]):
                    times[role][which].append(time_ready(probe, role, argv, tmp / f'{role}-{which}.log', env))
    finally:
        probe.close()
    modules = {role: (NODES[role].node_class.partition(':')[0] if role in NODES else 'ride_bag.bag_player_node')
               for role in roles}
    print(f'nodes: exec -> ready over DDS (wall), and the CPU the process used (start-up, then stopped), '
          f'median of {repeats}; target {TARGET:g}x the minimal twin')
    print(f'  {"node":<28}{"ours s":>8}{"twin s":>8}{"ratio":>8}{"cpu s":>8}{"twin":>7}{"ratio":>8}{"import s":>10}')
    for role in roles:
        (ours, ours_cpu), (twin, twin_cpu) = (
            (statistics.median(t for t, _ in times[role][w]), statistics.median(c for _, c in times[role][w]))
            for w in ('ours', 'twin'))
        name = NODES[role].executable if role in NODES else 'bag_player_node'
        print(f'  {name:<28}{ours:8.2f}{twin:8.2f}{ours / twin:7.2f}x{ours_cpu:8.2f}{twin_cpu:7.2f}'
              f'{ours_cpu / twin_cpu:7.2f}x{import_time(modules[role], repeats):10.2f}'
              f'   (ours {" ".join(f"{t:.2f}" for t, _ in times[role]["ours"])})')
        if times[role]['before']:
            before, before_cpu = (statistics.median(x[i] for x in times[role]['before']) for i in (0, 1))
            print(f'  {"  before (--before)":<28}{before:8.2f}{twin:8.2f}{before / twin:7.2f}x{before_cpu:8.2f}'
                  f'{twin_cpu:7.2f}{before_cpu / twin_cpu:7.2f}x')
        if times[role]['no sleep']:
            plain = statistics.median(t for t, _ in times[role]['no sleep'])
            module, name = sleeps[role]
            print(f'  {"  with " + name + " = 0":<28}{plain:8.2f}{twin:8.2f}{plain / twin:7.2f}x'
                  f'   (the sleep is {ours - plain:.2f} s of the {ours:.2f} s)')
    print(f'  fixed sleeps in the start-up handshake: {handshake_sleeps()}')


def run_graph(out: Path, env: dict | None = None) -> tuple[float, float]:
    """``ridecomfort graph --length-m 100``: (drive.startup_s, the whole command's wall time)."""
    t0 = time.perf_counter()
    proc = subprocess.run([str(BIN / 'ridecomfort'), 'graph', '--length-m', '100', '--json', '--out', str(out)],
                          capture_output=True, text=True, env=env or node_env(), timeout=900)
    wall = time.perf_counter() - t0
    if proc.returncode:
        raise SystemExit(f'graph failed: {proc.stderr.strip()[-400:]}')
    drive = json.loads(proc.stdout)["drives"]["drive"]["drive"]
    if drive["startup_s"] is None:
        raise SystemExit(f"graph without a start-up: {drive}\n{proc.stderr.strip()[-1500:]}")
    return drive["startup_s"], wall


def bench_graph(repeats: int, tmp: Path):
    probe = Probe()
    runs = {'ours': [], 'no sleeps': [], 'before': []}
    twin_times = []
    sleeps = any(sleep_value(*sleep) for sleep in HANDSHAKE_SLEEPS)
    try:
        for run in range(repeats):
            runs['ours'].append(run_graph(tmp / f'graph{run}'))
            if sleeps:
                runs['no sleeps'].append(run_graph(tmp / f'graph-nosleep{run}', no_sleeps_env(tmp, node_env())))
            if BEFORE:
                runs['before'].append(run_graph(tmp / f'graph-before{run}', node_env(before=True)))
            twin_times.append(five_twins(probe, tmp, run))
    finally:
        probe.close()
    twin = statistics.median(twin_times)
    print(f'graph: ridecomfort graph --length-m 100, drive.startup_s, median of {repeats}; target {TARGET:g}x')
    for label, rows in (('ridecomfort graph startup_s', runs['ours']),
                        ('  with the handshake sleeps 0', runs['no sleeps']), ('  before (--before)', runs['before'])):
        if rows:
            startup, wall = (statistics.median(x[i] for x in rows) for i in (0, 1))
            print(f'  {label:<34}{startup:8.2f} s  {startup / twin:5.2f}x  (runs '
                  f'{" ".join(f"{s:.2f}" for s, _ in rows)}; whole command {wall:.2f} s)')
    print(f'  {"five minimal nodes, all heard":<34}{twin:8.2f} s')


def five_twins(probe: Probe, tmp: Path, run: int) -> float:
    heard: dict[str, float] = {}
    names = [f'twin{i}' for i in range(5)]
    done = threading.Event()
    subs = []
    for name in names:
        def on_hello(data, name=name):
            heard.setdefault(name, time.perf_counter())
            if len(heard) == len(names):
                done.set()
        subs.append(probe.node.create_subscription(Header, f'/{name}/hello', on_hello, 10, raw=True))
    procs = []
    try:
        t0 = time.perf_counter()
        with open(tmp / f'twins{run}.log', 'ab') as out:
            procs = [subprocess.Popen([PYTHON, str(HERE / 'minimal_nodes.py'), 'hello', name], stdout=out,
                                      stderr=subprocess.STDOUT, env=node_env()) for name in names]
        if not done.wait(READY_TIMEOUT_S):
            raise SystemExit(f'five minimal nodes: not all heard within {READY_TIMEOUT_S:g} s')
        return max(heard.values()) - t0
    finally:
        for proc in procs:
            stop(proc)
        for sub in subs:
            probe.node.destroy_subscription(sub)


def bench_first_run(repeats: int, tmp: Path):
    """The first graph after the set-up against the second, in a fresh clone (its sources first
    on PYTHONPATH, this venv): at the last commit before ``tools/build_kernels.py`` (the set-up
    compiled nothing: the first run wrote the bytecode and numba's cache), and at this commit
    after that set-up step (the kernels built ahead of time, numba's cache, the bytecode)."""
    clone = clone_at('HEAD', tmp / 'clone')
    git = ['git', '-C', str(clone)]
    head = subprocess.run([*git, 'rev-parse', 'HEAD'], capture_output=True, text=True, check=True).stdout.strip()
    added = subprocess.run([*git, 'rev-list', '--reverse', 'HEAD', '--', 'tools/build_kernels.py'],
                           capture_output=True, text=True, check=True).stdout.split()
    env = {**node_env(), 'PYTHONPATH': source_path(clone)}
    states = ([(f'before the build step ({added[0][:8]}^)', added[0] + '^', False)] if added else []) + \
        [('this commit, after the build step', head, True)]
    rows = {}
    for label, commit, build in states:
        subprocess.run([*git, 'checkout', '-q', commit], check=True)
        subprocess.run([*git, 'clean', '-xdfq'], check=True)              # bytecode, caches, extensions
        if build:
            subprocess.run([PYTHON, str(clone / 'tools' / 'build_kernels.py')], env=env, check=True, timeout=1800,
                           stdout=subprocess.DEVNULL)
        rows[label] = [run_graph(tmp / f'first-{len(rows)}-{i}', env) for i in range(2)]
    print('first run after set-up: ridecomfort graph --length-m 100 in a fresh clone, run 1 and run 2')
    for label, runs in rows.items():
        print(f'  {label:<40}' + '   '.join(f'run {i + 1}: start-up {s:5.2f} s, command {w:5.2f} s'
                                            for i, (s, w) in enumerate(runs)))


def bench_cli(repeats: int, tmp: Path):
    bag = tmp / 'cli-bag'
    write_bag(bag, 1.0)
    rc = str(BIN / 'ridecomfort')
    light = {
        'ridecomfort params --json': [rc, 'params', '--json'],
        'ridecomfort modes': [rc, 'modes'],
        'ridecomfort frf': [rc, 'frf', '--speed-kmh', '30', '--freqs', '1,2,5'],
        'ridecomfort bag info': [rc, 'bag', 'info', str(bag)],
        'ridecomfort --help': [rc, '--help'],
    }
    heavy = {'ridecomfort optimize --json': [rc, 'optimize', '--json']}
    numpy_ref, scipy_ref = [PYTHON, '-c', 'import numpy'], [PYTHON, '-c', 'import scipy.optimize']
    commands = {'numpy': (numpy_ref, False), 'scipy.optimize': (scipy_ref, False),
                **{name: (argv, False) for name, argv in {**light, **heavy}.items()}}
    if BEFORE:
        commands.update({f'{name} (before)': (argv, True) for name, argv in {**light, **heavy}.items()})
    for argv, before in commands.values():
        run_once(argv, shell_env(before))            # warm the file cache (and numba's, .pyc)
    times = {name: [] for name in commands}
    for _ in range(repeats):
        for name, (argv, before) in commands.items():
            times[name].append(run_once(argv, shell_env(before)))
    med = {name: statistics.median(t for t, _ in runs) for name, runs in times.items()}
    cpu = {name: statistics.median(c for _, c in runs) for name, runs in times.items()}
    print(f'cli: wall and CPU time of the command from a shell, median of {repeats}; target under {TARGET:g}x '
          f'the reference (wall)')
    for reference, names in (('numpy', light), ('scipy.optimize', heavy)):
        label = f'python -c "import {reference}"'
        print(f'  {label:<34}{med[reference]:7.3f} s{cpu[reference]:7.3f} s cpu')
        for name in [n for base in names for n in (base, f'{base} (before)') if n in med]:
            print(f'  {name:<34}{med[name]:7.3f} s{cpu[name]:7.3f} s cpu  {med[name] / med[reference]:5.2f}x '
                  f'({cpu[name] / cpu[reference]:.2f}x cpu) {reference}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=5)
    parser.add_argument('--only', default='nodes,graph,cli,first-run',
                        help='comma-separated: nodes, graph, cli, first-run')
    parser.add_argument('--before', metavar='REV', help='also measure the sources of git revision REV (e.g. main), '
                        'side by side: the before figures of a change')
    parser.add_argument('--roles', default=','.join(ROLES), help=f'the nodes of the nodes row (default: all, '
                        f'{",".join(ROLES)})')
    args = parser.parse_args()
    roles = tuple(r.strip() for r in args.roles.split(','))
    if not set(roles) <= set(ROLES):
        parser.error(f'--roles: one of {", ".join(ROLES)}, got {args.roles}')
    configure_transport()
    load = os.getloadavg()
    print(f'load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores; '
          f'ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}')
    sections = {'nodes': lambda repeats, tmp: bench_nodes(repeats, tmp, roles), 'graph': bench_graph,
                'cli': bench_cli, 'first-run': bench_first_run}
    with tempfile.TemporaryDirectory() as tmp:
        if args.before:
            prepare_before(args.before, Path(tmp))
        for name in args.only.split(','):
            sections[name.strip()](args.repeats, Path(tmp))
    load = os.getloadavg()
    print(f'load average at the end {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}')


if __name__ == '__main__':
    main()
