"""Where a result came from: the suite's package versions and the checkout's git revision, which
the study's ``provenance`` block and the report's both record."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess

SUITE_PACKAGES = ('halfcar_model', 'road_profile', 'comfort_eval', 'suspension_optimizer', 'ride_bag',
                  'ridecomfort_ros', 'ridecomfort', 'ride_common')


def git_revision(where: Path) -> dict | None:
    """The checkout's commit and whether tracked files differ from it (read-only git calls;
    GIT_OPTIONAL_LOCKS=0 keeps ``git status`` from touching the index). None outside git."""
    env = {**os.environ, 'GIT_OPTIONAL_LOCKS': '0'}
    try:
        head = subprocess.run(['git', 'rev-parse', 'HEAD'], cwd=where, env=env, capture_output=True, text=True,
                              timeout=10)
        if head.returncode:
            return None
        status = subprocess.run(['git', 'status', '--porcelain', '--untracked-files=no'], cwd=where, env=env,
                                capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return {'commit': head.stdout.strip(), 'modified_files': len(status.stdout.splitlines())
            if status.returncode == 0 else None}
