"""The kernels the set-up builds ahead of time (:mod:`halfcar_model.compiled`,
``tools/build_kernels.py``): current after ``make setup``, loaded without numba, the same
numbers as numba's own compilation of the same source, and left aside when stale."""

from __future__ import annotations

import importlib.util
from pathlib import Path
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from halfcar_model import compiled

ROOT = Path(__file__).resolve().parents[1]


def _kernel_modules() -> tuple[str, ...]:
    spec = importlib.util.spec_from_file_location('_build_kernels', ROOT / 'tools' / 'build_kernels.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.KERNEL_MODULES


KERNEL_MODULES = _kernel_modules()


def ride_outputs():
    from halfcar_model.simulate import HalfCarSimulator
    from halfcar_model.vehicle import load_vehicle
    rng = np.random.default_rng(3)
    sim = HalfCarSimulator(load_vehicle(), 200.0)
    u = np.cumsum(rng.standard_normal((1500, 2)) * 1e-3, axis=0)
    return np.vstack([sim.step(u[:700]), sim.step(u[700:])])


def design_metrics():
    from halfcar_model.vehicle import load_vehicle
    from suspension_optimizer import _fused_metrics as fm
    from suspension_optimizer.evaluation import half_car_metrics, quarter_car_metrics
    from suspension_optimizer.problem import problem_from_settings
    fm.kernels.cache_clear()
    problem = problem_from_settings(load_vehicle(), {})
    rng = np.random.default_rng(4)
    kf, kr = rng.uniform(15e3, 45e3, (2, 40))
    cf, cr = rng.uniform(600, 2500, (2, 40))
    out = half_car_metrics(problem, kf, cf, kr, cr)
    out.update({f'quarter_{k}': v for k, v in quarter_car_metrics(problem, 'front', kf, cf).items()})
    fm.kernels.cache_clear()
    return out


@pytest.mark.parametrize('module', KERNEL_MODULES)
def test_the_setup_built_every_kernel_module(module):
    assert compiled.aot_module(module) is not None, f'{module}: no current extension (run make setup)'


def test_the_extensions_give_numbas_numbers_exactly(monkeypatch):
    aot_ride, aot_designs = ride_outputs(), design_metrics()
    monkeypatch.setattr(compiled, 'aot_module', lambda module: None)
    jit_ride, jit_designs = ride_outputs(), design_metrics()
    assert np.array_equal(aot_ride, jit_ride)
    assert aot_designs.keys() == jit_designs.keys()
    for name in aot_designs:
        assert np.array_equal(aot_designs[name], jit_designs[name]), name


def test_the_kernels_load_without_numba():
    code = textwrap.dedent(f'''
        import sys
        sys.path.insert(0, {str(ROOT / "tests")!r})
        from test_compiled_kernels import design_metrics, ride_outputs
        ride_outputs(); design_metrics()
        print(sorted(m for m in ('numba', 'llvmlite') if m in sys.modules))
        ''')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300, check=True)
    assert out.stdout.strip() == '[]'


def test_a_stale_extension_is_left_aside(monkeypatch):
    module = 'halfcar_model._kernels'
    current = compiled.digest(module)
    compiled.aot_module.cache_clear()
    monkeypatch.setattr(compiled, 'digest', lambda m: current + 1)      # as after an edit of the source
    try:
        assert compiled.aot_module(module) is None
        kernel = compiled.kernel(module, 'modal_foh')
        assert hasattr(kernel, 'py_func')                                # numba's dispatcher
    finally:
        compiled.aot_module.cache_clear()


def test_the_digest_follows_the_kernel_module_and_its_relative_imports(tmp_path, monkeypatch):
    package = tmp_path / 'kernelpkg'
    package.mkdir()
    (package / '__init__.py').write_text('')
    (package / 'kernels.py').write_text('from .layout import ROWS\nfrom . import helpers\nimport math\n')
    for name in ('layout', 'helpers', 'unrelated'):
        (package / f'{name}.py').write_text('ROWS = 3\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    files = compiled.source_files('kernelpkg.kernels')
    assert [p.name for p in files] == ['kernels.py', 'layout.py', 'helpers.py']
    before = compiled.digest('kernelpkg.kernels')
    (package / 'unrelated.py').write_text('ROWS = 4\n')
    assert compiled.digest('kernelpkg.kernels') == before
    for name in ('layout', 'helpers', 'kernels'):
        text = (package / f'{name}.py').read_text()
        (package / f'{name}.py').write_text(text + '# edited\n')
        after = compiled.digest('kernelpkg.kernels')
        assert after != before, name
        before = after
    assert 0 < before < 2 ** 63
