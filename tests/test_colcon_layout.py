"""`colcon build` puts every executable where `ros2 run` looks: <prefix>/lib/<pkg>/<exe>.

Builds the workspace into a temporary install space and checks it through the ament index
(ament_index_python, what ros2cli uses), then runs installed executables from there.
"""

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import pytest
from rcl_interfaces.srv import ListParameters

from ridecomfort_ros.testing import ros_graph

REPO = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).with_name('colcon')
EXECUTABLES = {
    'ride_common': [],
    'road_profile': ['road_profile_node'],
    'halfcar_model': ['halfcar_model_node'],
    'comfort_eval': ['comfort_eval_node'],
    'suspension_optimizer': ['suspension_optimizer_node'],
    'ride_bag': ['bag_recorder_node', 'bag_player_node'],
    'ridecomfort_ros': [],
    'ride_analysis': [],
    'ridecomfort': ['ridecomfort'],
}


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    if not COLCON.exists():
        pytest.fail('colcon is not installed in the venv (requirements-test.txt)')
    base = tmp_path_factory.mktemp('colcon')
    # ride_comfort_interfaces (ament_cmake) is built into the venv by tools/build_interfaces.sh
    # and tested by test_interfaces.py; colcon here builds the Python packages over it (ignored
    # in the workspace, it is an installed dependency, as a binary package would be).
    proc = subprocess.run([str(COLCON), '--log-base', str(base / 'log'), 'build', '--base-paths', str(REPO / 'src'),
                           '--packages-ignore', 'ride_comfort_interfaces',
                           '--build-base', str(base / 'build'), '--install-base', str(base / 'install')],
                          cwd=base, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    install = base / 'install'
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(str(install / pkg) for pkg in EXECUTABLES)
    env['PYTHONPATH'] = os.pathsep.join(str(p) for p in install.glob('*/lib/python3.*/site-packages'))
    yield install, env
    shutil.rmtree(base, ignore_errors=True)


def test_ament_index_finds_every_package_and_executable(install):
    root, env = install
    script = (
        'import json, os\n'
        'from ament_index_python.packages import get_package_prefix, get_packages_with_prefixes\n'
        f'wanted = {EXECUTABLES!r}\n'
        'found = get_packages_with_prefixes()\n'
        'out = {}\n'
        'for pkg, exes in wanted.items():\n'
        '    prefix = get_package_prefix(pkg)\n'
        '    out[pkg] = {"prefix": prefix, '
        '"share": os.path.isfile(os.path.join(prefix, "share", pkg, "package.xml")),\n'
        '                "exes": {e: os.access(os.path.join(prefix, "lib", pkg, e), os.X_OK) for e in exes}}\n'
        'print(json.dumps(out))\n')
    proc = subprocess.run([sys.executable, '-c', script], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for pkg, info in json.loads(proc.stdout).items():
        assert Path(info['prefix']) == root / pkg
        assert info['share'], pkg
        assert all(info['exes'].values()), (pkg, info['exes'])
    assert (root / 'ridecomfort' / 'share' / 'ridecomfort' / 'config' / 'emorv.yaml').is_file()
    assert (root / 'ridecomfort' / 'share' / 'ridecomfort' / 'launch' / 'ride.launch.py').is_file()


def test_colcon_test_finds_and_runs_each_packages_tests(install, tmp_path):
    """`colcon test` runs pytest on a package's test/ folder (one package, a few of its tests:
    the suite runs them all anyway); `colcon test-result` counts them."""
    root, env = install
    base = root.parent
    proc = subprocess.run([str(COLCON), '--log-base', str(tmp_path / 'log'), 'test', '--base-paths', str(REPO / 'src'),
                           '--packages-ignore', 'ride_comfort_interfaces', '--packages-select', 'ridecomfort_ros',
                           '--build-base', str(base / 'build'), '--install-base', str(root),
                           '--pytest-args', '-k', 'profile'],
                          cwd=base, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    result = subprocess.run([str(COLCON), 'test-result', '--test-result-base', str(base / 'build' / 'ridecomfort_ros')],
                            cwd=base, capture_output=True, text=True, timeout=60)
    counts = result.stdout.strip().splitlines()[-1]
    assert result.returncode == 0 and counts.startswith('Summary: ') and ' 0 failures' in counts, result.stdout
    assert int(counts.split()[1]) >= 3, counts


def test_installed_cli_and_node_run(install):
    root, env = install
    cli = root / 'ridecomfort' / 'lib' / 'ridecomfort' / 'ridecomfort'
    proc = subprocess.run([str(cli), 'modes', '--json'], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads(proc.stdout)['modes']) == 5
    node = root / 'halfcar_model' / 'lib' / 'halfcar_model' / 'halfcar_model_node'
    p = subprocess.Popen([str(node), '--ros-args', '--params-file',
                          str(root / 'ridecomfort' / 'share' / 'ridecomfort' / 'config' / 'emorv.yaml')],
                         env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 30
        line = ''
        while time.monotonic() < deadline and 'waiting for the road' not in line:
            line = p.stdout.readline()
        assert 'waiting for the road' in line
        # into spin (it answers a service): a SIGINT inside rclpy's executor constructor is rclpy's own race
        with ros_graph() as g:
            client = g.probe.create_client(ListParameters, '/halfcar_model/list_parameters')
            assert g.call(client, ListParameters.Request(), timeout=60, idempotent=True) is not None
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=15) == 0
        assert 'Traceback' not in p.stdout.read()
    finally:
        if p.poll() is None:
            p.kill()
