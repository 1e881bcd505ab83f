"""Where the suite's parameter files are: ``config/`` of the checkout, or the installed share directory.

The checkout's ``config/`` is the source of truth; colcon or pip install it as this package's
``<prefix>/share/ridecomfort/config``.
"""

from __future__ import annotations

import os
from pathlib import Path
import sys


def config_dir() -> Path:
    """Return the directory of ``emorv.yaml`` and the nodes' parameter files; OSError if there is none."""
    candidates = [Path(__file__).resolve().parents[3] / 'config']
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    candidates += [Path(p) / 'share' / 'ridecomfort' / 'config' for p in prefixes]
    for candidate in candidates:
        if (candidate / 'emorv.yaml').is_file():
            return candidate
    raise OSError('cannot find the suite\'s parameter files (config/emorv.yaml): is the workspace installed?')
