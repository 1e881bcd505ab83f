"""The set-up's last step: compiled code ready before the first run, so that the first drive
after ``make setup`` starts as fast as the second.

- the kernel modules of :data:`KERNEL_MODULES`, compiled ahead of time into extension modules
  beside their sources for this machine's CPU (``numba.pycc``; see
  :mod:`halfcar_model.compiled`, which loads them without importing numba);
- numba's on-disk cache of the kernels still compiled on use (the nonlinear model's), filled by
  a short nonlinear ride;
- the bytecode of the workspace's sources (``compileall``), which a first import would
  otherwise write while the nodes start;
- the ISO 2631-1 weighting designs at the common sample rates in their on-disk cache
  (:mod:`comfort_eval.design_cache`), so that the comfort monitor needs no scipy to start.

A step that fails prints one line and the others go on: the kernels are then compiled on first
use, as without this step. ``--check`` only reports which extensions are current.

    .venv/bin/python tools/build_kernels.py [--check]
"""

from __future__ import annotations

import argparse
import compileall
from concurrent.futures import ProcessPoolExecutor
from importlib import import_module
import multiprocessing
from pathlib import Path
import sys
import time
import warnings

ROOT = Path(__file__).resolve().parents[1]
#: The modules whose ``KERNELS`` are built ahead of time.
KERNEL_MODULES = ('halfcar_model._kernels', 'suspension_optimizer._fused_kernels')


def _forwarder(dispatcher, arity: int):
    """A plain function calling ``dispatcher`` with its arguments: exported through it, the
    kernel is compiled with its own numba options (fastmath, error model), which an exported
    function's body would not get."""
    args = ', '.join(f'a{i}' for i in range(arity))
    namespace = {'kernel': dispatcher}
    exec(f'def forward({args}):\n    return kernel({args})\n', namespace)
    return namespace['forward']


def _constant(value: int):
    namespace = {}
    exec(f'def constant():\n    return {int(value)}\n', namespace)
    return namespace['constant']


def build(module: str) -> Path:
    """Compile ``module``'s kernels into its ahead-of-time extension; returns its path."""
    from numba.core import sigutils

    from halfcar_model.compiled import AOT_SUFFIX, DIGEST_EXPORT, digest
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')                 # numba.pycc's pending deprecation
        from numba.pycc import CC
    stamp = digest(module)
    if stamp is None:
        raise RuntimeError('unknown CPU (no /proc/cpuinfo flags): the kernels compile on use')
    kernels = import_module(module)
    cc = CC(module.rpartition('.')[2] + AOT_SUFFIX, source_module=kernels)
    cc.output_dir = str(Path(kernels.__file__).parent)
    cc.target_cpu = 'host'
    for name, (make, signature) in kernels.KERNELS.items():
        args, _ = sigutils.normalize_signature(signature)
        cc.export(name, signature)(_forwarder(make(), len(args)))
    cc.export(DIGEST_EXPORT, 'i8()')(_constant(stamp))
    cc.compile()
    return Path(cc.output_dir) / cc.output_file


def warm_jit_cache():
    """A short nonlinear ride: numba compiles its kernel once and caches it on disk."""
    import numpy as np

    from halfcar_model.elements import NonlinearElements
    from halfcar_model.nonlinear import simulate_nonlinear
    from halfcar_model.vehicle import load_vehicle
    fs = 200.0
    q = 0.01 * np.sin(2 * np.pi * 1.5 * np.arange(400) / fs)
    simulate_nonlinear(load_vehicle(), NonlinearElements(), q, fs, speed=30 / 3.6)


def _bytecode():
    if not compileall.compile_dir(ROOT / 'src', quiet=1, workers=0):
        raise RuntimeError('some files did not compile')


def _weighting_designs():
    from comfort_eval.weighting import fill_design_cache
    for line in fill_design_cache():
        print(f'kernels: {line}', flush=True)


#: The steps, each in a process of its own (two at a time: the set-up has the machine).
STEPS = {**{f'{m} ahead of time': (build, m) for m in KERNEL_MODULES},
         'the nonlinear kernel in numba\'s cache': (warm_jit_cache,),
         'bytecode of src/': (_bytecode,),
         'the weighting designs in their cache': (_weighting_designs,)}


def _run(what: str) -> str:
    fn, *args = STEPS[what]
    t0 = time.perf_counter()
    try:
        fn(*args)
    except Exception as exc:                          # the kernels then compile on first use
        return f'kernels: {what} failed ({type(exc).__name__}: {exc}); compiled on first use instead'
    return f'kernels: {what}: {time.perf_counter() - t0:.1f} s'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--check', action='store_true', help='only report which extensions are current')
    args = parser.parse_args()
    if args.check:
        from halfcar_model.compiled import aot_module
        stale = [m for m in KERNEL_MODULES if aot_module(m) is None]
        print('kernels: ' + ('all current' if not stale else 'not built or stale: ' + ', '.join(stale)))
        sys.exit(1 if stale else 0)
    with ProcessPoolExecutor(max_workers=2, mp_context=multiprocessing.get_context('spawn')) as pool:
        for line in pool.map(_run, STEPS):
            print(line, flush=True)


if __name__ == '__main__':
    main()
