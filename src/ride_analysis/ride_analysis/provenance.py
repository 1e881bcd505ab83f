"""Where a result came from.

The suite's package versions and the checkout's git revision, which the study's ``provenance`` block
and the report's both record.
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import time

SUITE_PACKAGES = ('halfcar_model', 'road_profile', 'comfort_eval', 'suspension_optimizer', 'ride_bag',
                  'ridecomfort_ros', 'ridecomfort', 'ride_common')


def git_revision(where: Path) -> dict | None:
    """Return the checkout's commit and whether tracked files differ from it.

    Read-only git calls (GIT_OPTIONAL_LOCKS=0 keeps ``git status`` from touching the index); None
    outside git.
    """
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


def provenance(command: str | None = None) -> dict:
    """Software versions and the checkout, to reproduce the study."""
    from importlib.metadata import PackageNotFoundError, version
    import platform
    versions: dict[str, str | None] = {'python': platform.python_version()}
    for name in ('numpy', 'scipy', 'numba', 'dask', 'distributed', 'pyarrow', 'matplotlib',
                 'PyYAML', *SUITE_PACKAGES):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            versions[name] = None
    return {'created_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime()), 'command': command,
            'cwd': os.getcwd(), 'versions': versions,
            'git': git_revision(Path(__file__).resolve().parent),
            'platform': platform.platform()}
