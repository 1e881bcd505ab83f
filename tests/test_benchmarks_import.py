"""Every benchmark imports: `make bench` must not find a module moved away under it (the
benchmarks themselves are not run here: they measure time, which tests never assert)."""

import importlib.util
from pathlib import Path
import sys

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / 'benchmarks'


@pytest.mark.parametrize('path', sorted(BENCHMARKS.glob('bench_*.py')) + [BENCHMARKS / 'soak.py'],
                         ids=lambda p: p.stem)
def test_benchmark_imports(path, monkeypatch):
    monkeypatch.syspath_prepend(str(BENCHMARKS))          # as `python benchmarks/bench_x.py` runs it
    spec = importlib.util.spec_from_file_location(f'_bench_{path.stem}', path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)                           # runs nothing: each has a __main__ guard
