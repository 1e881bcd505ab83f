"""The packages depend on each other one way, declare what they import, and keep ROS out of the
numerical core.

* the layering: ride_common (constants and conversions) at the bottom, under every package;
  road_profile <- halfcar_model; comfort_eval; suspension_optimizer over them;
  ride_bag (format) and ridecomfort_ros (node runtime, contract) beside them; the application
  ridecomfort on top. No package imports the application.
* every import of a package's modules is declared in its package.xml (exec_depend), so a real
  ROS 2 install resolves it with rosdep (pip-only modules are named here with the reason);
* every module that is not a node (or the node runtime's ROS side, or the graph runner's session)
  imports without loading rclpy;
* the bag format core (ride_bag but its ``*_node.py``) uses no ROS at all, not even lazily: no
  rclpy, rosidl or message package, no suite package but ride_common (as ``mcap`` beside
  ``mcap_ros2``); the numerical libraries take only ride_bag's public names (``from ride_bag
  import BagReader``), and their nodes also its codecs (``ride_bag.cdr``).
"""

from __future__ import annotations

import ast
from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

SRC = Path(__file__).resolve().parents[1] / 'src'
SUITE = ('ride_common', 'road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer', 'ride_bag',
         'ridecomfort_ros', 'ride_analysis', 'ridecomfort')
#: The suite packages each package may depend on (the layering).
LAYERS = {
    'ride_common': set(),                                               # the bottom: every package may use it
    'ridecomfort_ros': {'ride_common'},
    'ride_bag': {'ride_common', 'ridecomfort_ros'},
    'road_profile': {'ride_common', 'ride_bag', 'ridecomfort_ros'},     # ride_bag.cdr: the node's codecs
    'halfcar_model': {'ride_common', 'road_profile', 'ride_bag', 'ridecomfort_ros'},   # ride_bag.cdr: the node's codecs
    'comfort_eval': {'ride_common', 'ride_bag', 'ridecomfort_ros'},
    'suspension_optimizer': {'ride_common', 'halfcar_model', 'road_profile', 'comfort_eval', 'ridecomfort_ros'},
    'ride_analysis': {'ride_common', 'road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer',
                      'ride_bag'},
    'ridecomfort': set(SUITE) - {'ridecomfort'},
}
#: Python modules -> the package.xml key that provides them.
ROSDEP = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
          'matplotlib': 'python3-matplotlib', 'zstandard': 'python3-zstandard', 'lz4': 'python3-lz4'}
#: Modules installed from pip (pinned in requirements.txt) that have no rosdep key; the
#: package.xml says so in a comment.
PIP_ONLY = {'mcap', 'rosbags', 'numba', 'dask', 'distributed', 'pyarrow', 'foxglove', 'launch', 'launch_ros'}
STDLIB = set(sys.stdlib_module_names)
#: Modules that load rclpy when imported, by design: the nodes, the runtime's ROS side, and the
#: graph runner's session and drives (its probe node), the live view's ROS source (the view
#: imports it only when it serves a graph, so importing the view must not load rclpy).
ROS_MODULES = ('_node', 'ridecomfort_ros.runtime', 'ridecomfort_ros.testing', 'ridecomfort_ros.progress',
               'ridecomfort_ros.services',
               'ridecomfort_ros.raw_subscriptions', 'ridecomfort_ros.parameters', 'ridecomfort.graph.session',
               'ridecomfort.graph.drives', 'ridecomfort.view.ros_source')


def modules(package: str):
    root = SRC / package / package
    for path in sorted(root.rglob('*.py')):
        rel = path.relative_to(root.parent).with_suffix('')
        name = '.'.join(rel.parts)
        yield name.removesuffix('.__init__'), path


def imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding='utf-8'))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {alias.name.split('.')[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module.split('.')[0])
    return found


def declared(package: str) -> set[str]:
    root = ET.parse(SRC / package / 'package.xml').getroot()
    return {e.text.strip() for tag in ('depend', 'exec_depend') for e in root.iter(tag)}


def ros_package_of(module: str) -> str:
    return ROSDEP.get(module, module)


@pytest.mark.parametrize('package', SUITE)
def test_imports_follow_the_layering_and_are_declared(package):
    deps = declared(package)
    suite_deps = deps & set(SUITE)
    assert suite_deps <= LAYERS[package], f'{package} declares {suite_deps - LAYERS[package]} against the layering'
    missing = {}
    for name, path in modules(package):
        for module in imports(path) - STDLIB - {package, '__future__'} - PIP_ONLY:
            if ros_package_of(module) not in deps:
                missing.setdefault(ros_package_of(module), []).append(name)
    assert not missing, f'{package}/package.xml lacks exec_depend for {missing}'


def test_no_package_imports_the_application():
    for package in SUITE:
        if package == 'ridecomfort':
            continue
        for name, path in modules(package):
            assert 'ridecomfort' not in imports(path), f'{name} imports the application'


def test_the_numerical_core_and_the_cli_do_not_load_rclpy():
    names = [name for package in SUITE for name, _ in modules(package)
             if not any(marker in name for marker in ROS_MODULES)]
    code = ('import importlib, sys\n'
            f'for name in {names!r}:\n'
            '    importlib.import_module(name)\n'
            "    if 'rclpy' in sys.modules:\n"
            "        print(name); break\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == '', f'importing {out.stdout.strip()} loads rclpy'


def full_imports(path: Path) -> set[str]:
    """Every module ``path`` imports, dotted, wherever the import is (functions included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.add(node.module)
    return found


def is_ros(module: str) -> bool:
    top = module.split('.')[0]
    return (top in ('rclpy', 'launch', 'launch_ros', 'builtin_interfaces', 'rcl_interfaces', 'rosgraph_msgs',
                    'ament_index_python')
            or top.startswith('rosidl') or top.endswith(('_msgs', '_srvs', '_interfaces')))


def test_the_bag_format_core_uses_no_ros():
    def wrong(module: str) -> bool:
        top = module.split('.')[0]
        return is_ros(module) or (top in SUITE and top not in ('ride_bag', 'ride_common'))

    offending = {name: sorted(m for m in full_imports(path) if wrong(m))
                 for name, path in modules('ride_bag') if not name.endswith('_node')}
    assert not {k: v for k, v in offending.items() if v}, 'ride_bag format modules import ROS'


LIBRARIES = ('road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer')


def test_libraries_take_only_ride_bags_public_names_and_codecs():
    for package in LIBRARIES:
        for name, path in modules(package):
            allowed = ('ride_bag', 'ride_bag.cdr') if name.endswith('_node') else ('ride_bag',)
            inner = sorted(m for m in full_imports(path) if m.split('.')[0] == 'ride_bag'
                           and not any(m == a or (a != 'ride_bag' and m.startswith(a + '.')) for a in allowed))
            assert not inner, f'{name} imports ride_bag internals {inner}'
