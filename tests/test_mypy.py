"""mypy passes on the libraries and the node runtime (issue 23), as ``demo_nodes_py``'s test_mypy.

The configuration is ``mypy.ini`` at the top: the bodies of unannotated functions are checked
too; numpy and numba ship their types, scipy's and PyYAML's come from scipy-stubs and
types-PyYAML (pinned in requirements-test.txt); rclpy and the message packages carry none.
Every package but the application (``ridecomfort``) is in ``GATED``. The cache lives in
``.mypy_cache``, so a second run takes seconds.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The packages the gate checks.
GATED = ('ride_common', 'road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer',
         'ride_analysis', 'ride_bag', 'ridecomfort_ros')


def test_mypy_reports_nothing_on_the_libraries(monkeypatch):
    api = pytest.importorskip('mypy.api', reason='mypy is pinned in requirements-test.txt')
    monkeypatch.chdir(ROOT)
    # every package from its source tree, as colcon and the editable install lay them out
    packages = sorted(p.name for p in (ROOT / 'src').iterdir() if (p / p.name / '__init__.py').is_file())
    monkeypatch.setenv('MYPYPATH', ':'.join(str(ROOT / 'src' / p) for p in packages))
    args = ['--config-file', str(ROOT / 'mypy.ini'), '--cache-dir', str(ROOT / '.mypy_cache'),
            '--no-error-summary', '--show-error-codes']
    for p in GATED:
        args += ['-p', p]
    stdout, stderr, status = api.run(args)
    assert status == 0, stdout + stderr
