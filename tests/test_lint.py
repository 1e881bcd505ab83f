"""The tree is lint-clean: ``ruff check`` with the repository's ``ruff.toml`` (pycodestyle errors
and warnings, pyflakes) over the sources, the tests, the tools and the benchmarks.

ruff is pinned in requirements-test.txt, so in CI this runs; it is skipped only where ruff is
not installed at all.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ('src', 'tests', 'tools', 'benchmarks')


def ruff_command() -> list[str] | None:
    """The ruff next to this interpreter (its venv's console script), else ``python -m ruff``."""
    script = Path(sys.executable).parent / 'ruff'
    if script.is_file():
        return [str(script)]
    if importlib.util.find_spec('ruff') is not None:
        return [sys.executable, '-m', 'ruff']
    return None


def test_ruff_check_reports_nothing():
    ruff = ruff_command()
    if ruff is None:
        pytest.skip('ruff is not installed (pinned in requirements-test.txt)')
    proc = subprocess.run([*ruff, 'check', '--no-cache', '--config', str(ROOT / 'ruff.toml'), *CHECKED],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, f'ruff check failed:\n{proc.stdout}{proc.stderr}'
