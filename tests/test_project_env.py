"""The README's commands work from any shell: the Makefile runs every command in the project's
own environment (``tools/project_env.sh``), whatever the caller's holds.

The hostile shell here is the issue's: another ROS-wheel venv's bootstrap has run in it
(``_ROS_WHEELS_BOOTSTRAP_COMPLETE=1`` and an ``LD_LIBRARY_PATH`` of that venv's libraries, so
this venv's bootstrap does nothing), plus a sourced ROS install and an activated venv
(``PYTHONPATH`` with an rclpy that refuses to load, ``AMENT_PREFIX_PATH``, ``VIRTUAL_ENV``,
their ``PATH``), another middleware and Fast DDS profile. ``make check-env`` sends a message of
the suite's interface package over DDS from that shell; the same check run without the
Makefile fails there, which shows the shell is hostile.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Makefile targets that run something (``clean`` only removes files).
TARGETS = ('setup', 'demo', 'test', 'bench', 'soak', 'build', 'check-env')


def hostile_environment(tmp: Path, everything: bool = True) -> dict:
    """The issue's shell (another ROS-wheel venv's bootstrap), and with ``everything`` a
    sourced ROS install, an activated venv, another middleware and Fast DDS profile too."""
    other = tmp / 'other' / '.venv'
    libs = [other / 'lib', other / 'lib/python3.12/site-packages/ros_rcl.libs']
    for d in libs + [other / 'bin', tmp / 'shadow' / 'rclpy']:
        d.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, '_ROS_WHEELS_BOOTSTRAP_COMPLETE': '1', 'LD_LIBRARY_PATH': os.pathsep.join(map(str, libs))}
    if not everything:
        return env
    (tmp / 'shadow' / 'rclpy' / '__init__.py').write_text('raise ImportError("the rclpy of another install")\n')
    (other / 'bin' / 'python').write_text('#!/bin/sh\necho "the python of another venv" >&2\nexit 97\n')
    (other / 'bin' / 'python').chmod(0o755)
    env.update({
        'PYTHONPATH': str(tmp / 'shadow'),
        'VIRTUAL_ENV': str(other),
        'PATH': f'{other / "bin"}{os.pathsep}{env.get("PATH", "")}',
        'AMENT_PREFIX_PATH': str(tmp / 'other' / 'install'),
        'CMAKE_PREFIX_PATH': str(tmp / 'other' / 'install'),
        'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp',
        'FASTRTPS_DEFAULT_PROFILES_FILE': str(tmp / 'missing_profile.xml'),
        'ROS_LOCALHOST_ONLY': '1',
        'RIDECOMFORT_DEBUG': '1',                  # the user's own setting: kept
    })
    return env


def test_every_target_runs_in_the_project_environment():
    dry = subprocess.run(['make', '-n', '-B', '--no-print-directory', *TARGETS], cwd=ROOT, capture_output=True,
                         text=True, timeout=60, check=True).stdout
    commands = [line for line in dry.splitlines() if line.strip() and not line.startswith((' ', '\t', '-D'))]
    assert commands, dry
    for line in commands:
        assert 'tools/project_env.sh' in line, line


def test_ci_runs_the_makefile_in_the_project_environment():
    ci = (ROOT / '.ci' / 'run').read_text()
    assert 'tools/project_env.sh make test' in ci


@pytest.mark.parametrize('everything', [False, True], ids=['another ros-wheel venv', 'and a ros install'])
def test_make_works_from_a_shell_of_another_ros_wheel_venv(tmp_path, everything):
    env = hostile_environment(tmp_path, everything)
    domain = env['ROS_DOMAIN_ID']
    plain = subprocess.run([sys.executable, str(ROOT / 'tools' / 'check_env.py')], cwd=ROOT, env=env,
                           capture_output=True, text=True, timeout=120)
    assert plain.returncode != 0, 'the hostile shell did not break the plain run: the test shows nothing'

    made = subprocess.run(['make', '-s', '--no-print-directory', 'check-env'], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)
    assert made.returncode == 0, made.stderr[-2000:]
    ran = json.loads(made.stdout.strip().splitlines()[-1])
    assert ran['received'] is True
    venv = ROOT / '.venv'
    assert Path(ran['python']).parent == venv / 'bin'
    assert Path(ran['rclpy']).is_relative_to(venv) and Path(ran['interfaces']).is_relative_to(venv)
    assert ran['VIRTUAL_ENV'] == str(venv)
    assert ran['ROS_DOMAIN_ID'] == domain                      # the user's domain is kept
    assert str(venv / 'lib') in ran['LD_LIBRARY_PATH']
    assert not any(str(tmp_path) in p for p in ran['LD_LIBRARY_PATH'])


@pytest.mark.parametrize('name, value', [('ROS_DOMAIN_ID', '42'), ('RIDECOMFORT_DDS', 'network'),
                                         ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'OFF')])
def test_the_users_own_settings_are_kept(tmp_path, name, value):
    env = {**hostile_environment(tmp_path), name: value}
    out = subprocess.run(['bash', str(ROOT / 'tools' / 'project_env.sh'), 'printenv', name], env=env,
                         capture_output=True, text=True, timeout=30, check=True).stdout
    assert out.strip() == value


def test_the_suite_writes_bytecode_whatever_the_shell_says():
    """``make test`` runs its interpreters with bytecode writing on even where the shell sets
    PYTHONDONTWRITEBYTECODE (as container images often do; tools/project_env.sh, as for every
    target): the test target's own command line, its pytest run replaced by a look at the
    interpreter's flag and environment."""
    dry = subprocess.run(['make', '-n', '-B', '--no-print-directory', 'test'], cwd=ROOT, capture_output=True,
                         text=True, timeout=60, check=True).stdout
    line = next(line for line in dry.splitlines() if '-m pytest' in line)
    look = 'import os, sys; print(sys.flags.dont_write_bytecode, "PYTHONDONTWRITEBYTECODE" in os.environ)'
    command = line.split('-m pytest')[0] + f"-c '{look}'"
    env = {**os.environ, 'PYTHONDONTWRITEBYTECODE': '1'}
    out = subprocess.run(['bash', '-c', command], cwd=ROOT, env=env, capture_output=True, text=True, timeout=60,
                         check=True).stdout
    assert out.split() == ['0', 'False'], (command, out)
