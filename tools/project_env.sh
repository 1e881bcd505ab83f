#!/usr/bin/env bash
# Run a command in the project's own environment, whatever the calling shell holds: what the
# Makefile's targets and .ci/run run in.
#
#   tools/project_env.sh COMMAND [ARG ...]
#
# Why: the ROS 2 wheels' bootstrap (ros_wheels_bootstrapper.pth in site-packages) re-executes
# every fresh interpreter of the venv once with LD_LIBRARY_PATH = the venv's lib/ and the
# wheels' ros_*.libs directories added, and sets _ROS_WHEELS_BOOTSTRAP_COMPLETE=1 so that it
# does nothing in the children. A shell in which another ROS-wheel venv ran has both set, for
# *that* venv: this venv's interpreter then skips its bootstrap and rclpy or the interface
# packages' libraries are not found (or another build's are loaded). Likewise a sourced ROS 2
# install (AMENT_PREFIX_PATH, PYTHONPATH, its LD_LIBRARY_PATH, RMW_IMPLEMENTATION) or an
# activated venv would mix other packages into the suite's.
#
# So this removes what would make another installation's Python packages, libraries, middleware
# or Fast DDS profile apply, and activates the project's venv; the bootstrap then sets
# LD_LIBRARY_PATH for this venv. Kept, as the user's choice: ROS_DOMAIN_ID,
# ROS_AUTOMATIC_DISCOVERY_RANGE (ridecomfort_ros.transport maps it), RIDECOMFORT_* (e.g.
# RIDECOMFORT_DDS), everything else.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# the ROS wheels' bootstrap and the dynamic loader
unset _ROS_WHEELS_BOOTSTRAP_COMPLETE LD_LIBRARY_PATH LD_PRELOAD
# another Python or venv
unset PYTHONPATH PYTHONHOME PYTHONSTARTUP PYTHONUSERBASE VIRTUAL_ENV VIRTUAL_ENV_PROMPT CONDA_PREFIX
# bytecode is written even where the shell says not to (as container images often do): the demo
# and the suite start hundreds of interpreters (nodes, CLI commands, graph runners, the test
# workers), and each would compile again every module it imports that has no current .pyc (the
# sources edited since the set-up, the tests with pytest's assertion rewriting)
unset PYTHONDONTWRITEBYTECODE
# a sourced ROS 2 install or colcon workspace
unset AMENT_PREFIX_PATH CMAKE_PREFIX_PATH COLCON_PREFIX_PATH ROS_PACKAGE_PATH
# another middleware, Fast DDS profile or transport (the suite's loopback profile applies)
unset RMW_IMPLEMENTATION ROS_LOCALHOST_ONLY FASTRTPS_DEFAULT_PROFILES_FILE FASTDDS_DEFAULT_PROFILES_FILE \
  FASTDDS_BUILTIN_TRANSPORTS FASTDDS_ENVIRONMENT_FILE
for name in $(compgen -e); do
  case "$name" in RMW_FASTRTPS_*|RMW_CONNEXT_*|CYCLONEDDS_*) unset "$name" ;; esac
done

export VIRTUAL_ENV="$root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
exec "$@"
