"""The optional C extension only; everything else is declared in setup.cfg."""

import os
from pathlib import Path
import sys

from setuptools import Extension, setup


def ros_include_dirs() -> list[str]:
    """The ROS 2 headers of this environment (rcl, rmw, rcutils, rosidl...): the venv's ROS
    wheels or a ROS install on AMENT_PREFIX_PATH, each package in include/<pkg>/<pkg>/."""
    prefixes = [sys.prefix, *os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)]
    dirs = []
    for prefix in dict.fromkeys(p for p in prefixes if p):
        include = Path(prefix) / 'include'
        if include.is_dir():
            dirs += [str(d) for d in sorted(include.iterdir()) if (d / d.name).is_dir()]
            dirs.append(str(include))
    return dirs


# The recorder's compiled take loop; optional: without a compiler or the rcl headers the build
# goes on and the recorder uses rclpy's take (ride_bag.bag_recorder_node says which it uses).
rcltake = Extension('ride_bag._rcltake', sources=['ride_bag/_rcltake.c'],
                    include_dirs=ros_include_dirs(), libraries=['dl'],
                    extra_compile_args=['-O2'], optional=True)

setup(ext_modules=[rcltake])
