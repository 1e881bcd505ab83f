"""mypy passes on every package: the libraries, the node runtime and the application (issue 23).

As ``demo_nodes_py``'s test_mypy. The configuration is ``mypy.ini`` at the top: the bodies of
unannotated functions are checked too; numpy, numba, rclpy and foxglove ship their types,
scipy's and PyYAML's come from scipy-stubs and types-PyYAML (pinned in requirements-test.txt);
the message packages carry none. Every package is in ``GATED``, the application
(``ridecomfort``: the CLI verbs, report, graph runner and live view) too. The cache lives in
``.mypy_cache``, so a second run takes seconds.
"""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: The packages the gate checks.
GATED = ('ride_common', 'road_profile', 'halfcar_model', 'comfort_eval', 'suspension_optimizer',
         'ride_analysis', 'ride_bag', 'ridecomfort_ros', 'ridecomfort')


def test_mypy_reports_nothing_on_the_packages(monkeypatch):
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
