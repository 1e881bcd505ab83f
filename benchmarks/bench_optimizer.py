"""Frequency-domain evaluation throughput of the optimiser, against a straightforward
per-candidate loop and against the numpy broadcast route, side by side in one run (medians).

- fused, grid: the sweep's call, front (k, c) pairs against rear pairs (144 x 144 = 20,736
  designs), through `half_car_metrics` (the compiled fused path);
- fused, scattered: the same function on 20,736 unrelated designs;
- broadcast: `half_car_metrics_broadcast`, the numpy route (response_psd broadcast over designs
  and lines, chunk by chunk), the implementation before the fused path;
- loop (the anchor): what a user would write first: for each candidate and each frequency line,
  assemble K - w^2 M + j w C from the Lagrange matrices and np.linalg.solve it, then the PSDs
  and the integrals. Same 256 lines, same outputs, same W_k.
Also: the default `optimize` end to end (median of several runs in this process), and in fresh
processes the one-off costs of the compiled path: importing numba, the first call with an
empty cache (compilation) and with a warm cache (numba's start-up and loading the cached code),
and with the extensions the set-up built ahead of time (no numba).

``--parallel`` adds an experiment: the same per-design loop compiled with numba's
``parallel=True`` (prange over designs; not used by the package), its throughput against the
serial loop and whether its numbers are bit-identical.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from timing import median_time  # noqa: E402

from comfort_eval.metrics import aw_from_psd
from halfcar_model import matrices
from halfcar_model.frequency import frequency_grid, integrate_psd
from halfcar_model.vehicle import load_vehicle
from suspension_optimizer.evaluation import (
    METRIC_NAMES,
    half_car_metrics,
    half_car_metrics_broadcast,
)
from suspension_optimizer.optimize import optimize
from suspension_optimizer.problem import problem_from_settings


def loop_metrics(problem, designs):
    """Per candidate, per frequency: a 5x5 complex solve of the Lagrange system."""
    f = frequency_grid(problem.band_hz, problem.lines)
    Gq = problem.road.temporal(f, problem.speed)
    out = []
    for kf, cf, kr, cr in designs:
        v = problem.vehicle.replace(front_suspension_stiffness=kf, front_suspension_damping=cf,
                                    rear_suspension_stiffness=kr, rear_suspension_damping=cr)
        M = matrices.mass_matrix(v)
        K, Ku = matrices.stiffness_matrices(v)
        C, Cu = matrices.damping_matrices(v)
        Cq, Cv, Ca, Du, Dv = matrices.output_matrices(v)
        H = np.empty((f.size, Cq.shape[0]), dtype=complex)
        for i, w in enumerate(2 * np.pi * f):
            u = np.array([1.0, np.exp(-1j * w * v.wheelbase / problem.speed)])
            q = np.linalg.solve(K - w ** 2 * M + 1j * w * C, (Ku + 1j * w * Cu) @ u)
            H[i] = (Cq + 1j * w * Cv - w ** 2 * Ca) @ q + (Du + 1j * w * Dv) @ u
        P = np.abs(H) ** 2 * Gq[:, None]
        names = matrices.OUTPUT_NAMES
        out.append((aw_from_psd(f, P[:, names.index('seat_accel')]),
                    *(np.sqrt(integrate_psd(f, P[:, names.index(n)]))
                      for n in ('front_rdl', 'rear_rdl', 'front_deflection', 'rear_deflection'))))
    return np.array(out)


#: Run in a fresh interpreter: the one-off costs of the compiled path, as JSON. Argument ``jit``:
#: numba's compilation and cache (the extensions built by the set-up left aside); ``aot``: those.
FIRST_CALL = r'''
import json, sys, time
t0 = time.perf_counter()
import scipy.optimize                       # the optimiser imports it anyway
from halfcar_model import compiled
from halfcar_model.vehicle import load_vehicle
from suspension_optimizer.evaluation import half_car_metrics, quarter_car_metrics
from suspension_optimizer.optimize import optimize
from suspension_optimizer.problem import problem_from_settings
t1 = time.perf_counter()
if sys.argv[1] == 'jit':
    compiled.aot_module = lambda module: None
    import numba                            # noqa: F401
t2 = time.perf_counter()
problem = problem_from_settings(load_vehicle(), {})
half_car_metrics(problem, 30e3, 1500.0, 30e3, 1500.0)
t3 = time.perf_counter()
quarter_car_metrics(problem, 'front', 30e3, 1500.0)
t4 = time.perf_counter()
optimize(problem)
t5 = time.perf_counter()
print(json.dumps({'imports': t1 - t0, 'numba_import': t2 - t1, 'first_half_car': t3 - t2,
                  'first_quarter_car': t4 - t3, 'first_optimize': t5 - t4, 'process': t5 - t0,
                  'numba_loaded': 'numba' in sys.modules}))
'''


def first_call_costs(runs: int = 3) -> dict:
    """Medians over ``runs`` pairs of fresh processes sharing a new, empty numba cache
    directory: the first process compiles (cold), the second loads the cache (warm); and over
    ``runs`` processes with the set-up's ahead-of-time extensions (aot)."""
    rows = {'cold': [], 'warm': [], 'aot': []}
    for _ in range(runs):
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, 'NUMBA_CACHE_DIR': cache}
            for label in ('cold', 'warm', 'aot'):
                done = subprocess.run([sys.executable, '-c', FIRST_CALL, 'aot' if label == 'aot' else 'jit'],
                                      env=env, check=True, capture_output=True, text=True, timeout=600)
                rows[label].append(json.loads(done.stdout))
    return {label: {key: statistics.median(r[key] for r in runs) for key in runs[0]} for label, runs in rows.items()}


def parallel_experiment(problem, designs, repeats=7):
    """Serial vs numba prange over designs, same per-design code: (ratio, bit-identical)."""
    import numba

    from suspension_optimizer import _fused_kernels as fk
    from suspension_optimizer import _fused_metrics as fm

    @numba.njit(parallel=True, nogil=True, error_model='numpy', fastmath={'reassoc', 'contract'})
    def parallel_mean_squares(kf, cf, kr, cr, L, a, b, ls, Gf_inv, Gr_inv, out):
        for n in numba.prange(kf.size):
            m0, m1, m2, m3, m4 = fk._design_mean_squares(kf[n], cf[n], kr[n], cr[n], L, a, b, ls,
                                                         Gf_inv, Gr_inv)
            out[n, 0] = m0
            out[n, 1] = m1
            out[n, 2] = m2
            out[n, 3] = m3
            out[n, 4] = m4

    v = problem.vehicle
    f = frequency_grid(problem.band_hz, problem.lines)
    L = fm.line_constants(v, f, problem.speed, np.ones((len(fm.OUTPUTS), f.size)))
    args = (*[np.ascontiguousarray(x) for x in designs], L, v.cg_to_front_axle, v.cg_to_rear_axle,
            v.seat_position, 1.0 / v.front_static_load, 1.0 / v.rear_static_load)
    serial, parallel = (np.empty((designs[0].size, len(fm.OUTPUTS))) for _ in range(2))
    t0 = time.perf_counter()
    parallel_mean_squares(*args, parallel)
    compile_s = time.perf_counter() - t0
    t_serial, t_parallel = [], []
    for _ in range(repeats):      # interleaved, so both see the same machine load
        t_serial.append(median_time(lambda: fk._mean_squares(*args, serial), 1))
        t_parallel.append(median_time(lambda: parallel_mean_squares(*args, parallel), 1))
    return (statistics.median(t_serial) / statistics.median(t_parallel),
            bool(np.array_equal(serial, parallel)), compile_s, numba.threading_layer())


def main():
    problem = problem_from_settings(load_vehicle(), {})
    rng = np.random.default_rng(0)
    n_pairs = 144
    kf, cf = rng.uniform(20e3, 40e3, n_pairs), rng.uniform(800, 2500, n_pairs)
    kr, cr = rng.uniform(20e3, 40e3, n_pairs), rng.uniform(800, 2500, n_pairs)
    n = n_pairs * n_pairs
    grid = (kf[:, None], cf[:, None], kr[None, :], cr[None, :])
    flat = [x.ravel() for x in np.broadcast_arrays(*grid)]
    perm = rng.permutation(n)
    scattered = [x[perm] for x in flat]
    half_car_metrics(problem, *(x[:1] for x in scattered))        # compile / load the cache
    t_grid = median_time(lambda: half_car_metrics(problem, *grid), 7)
    t_scatter = median_time(lambda: half_car_metrics(problem, *scattered), 7)
    t_grid_old = median_time(lambda: half_car_metrics_broadcast(problem, *grid), 5)
    t_scatter_old = median_time(lambda: half_car_metrics_broadcast(problem, *scattered), 5)
    n_loop = 40
    designs = list(zip(*(x[:n_loop] for x in scattered)))
    t_loop = median_time(lambda: loop_metrics(problem, designs), 3)

    # same numbers from every route
    ref = loop_metrics(problem, designs)
    fused = half_car_metrics(problem, *scattered)
    old = half_car_metrics_broadcast(problem, *scattered)
    worst = max(np.max(np.abs(fused[name][:n_loop] - ref[:, j]) / ref[:, j])
                for j, name in enumerate(METRIC_NAMES))
    worst_old = max(np.max(np.abs(fused[name] - old[name]) / old[name]) for name in METRIC_NAMES)

    rate = {'grid': n / t_grid, 'scattered': n / t_scatter, 'grid_old': n / t_grid_old,
            'scattered_old': n / t_scatter_old, 'loop': n_loop / t_loop}
    print(f'Frequency-domain evaluation, {problem.lines} lines, seat a_w (W_k) + RDL + '
          f'deflection, {n:,} designs, median:')
    for key, label in (('grid', 'fused, grid sweep (front x rear pairs)'),
                       ('scattered', 'fused, scattered designs')):
        print(f'  {label:40s} {rate[key]:12,.0f} designs/s  {rate[key] / rate["loop"]:7.0f}x '
              f'loop  {rate[key] / rate[key + "_old"]:5.1f}x broadcast')
    for key, label in (('grid_old', 'broadcast (numpy), grid sweep'),
                       ('scattered_old', 'broadcast (numpy), scattered designs')):
        print(f'  {label:40s} {rate[key]:12,.0f} designs/s  {rate[key] / rate["loop"]:7.0f}x loop')
    print(f'  {"per-candidate x per-frequency solve":40s} {rate["loop"]:12,.0f} designs/s')
    print(f'  largest relative difference fused vs loop: {worst:.1e}, '
          f'fused vs broadcast: {worst_old:.1e}')

    optimize(problem)
    t_opt = []
    for _ in range(7):
        t0 = time.perf_counter()
        result = optimize(problem)
        t_opt.append(time.perf_counter() - t0)
    print(f'\nDefault optimize (grid 12, class C, 30 km/h), median of {len(t_opt)}: '
          f'{statistics.median(t_opt):.3f} s (min {min(t_opt):.3f}, max {max(t_opt):.3f}), '
          f'{result.evaluations:,} evaluations, objective {result.optimum.objective:.4f}')

    costs = first_call_costs()
    print('\nOne-off costs in a fresh process (median of 3; numba cache in a new directory):')
    print(f'  imports (scipy.optimize, the package)     {costs["warm"]["imports"]:6.2f} s')
    print(f'  import numba                              {costs["warm"]["numba_import"]:6.2f} s')
    for label, what in (('cold', 'numba, cold cache'), ('warm', 'numba, warm cache'),
                        ('aot', 'built by the set-up')):
        c = costs[label]
        print(f'  {what:<19}: first half-car call {c["first_half_car"]:6.2f} s, first '
              f'quarter-car call {c["first_quarter_car"]:5.2f} s, then optimize '
              f'{c["first_optimize"]:5.2f} s, whole process {c["process"]:5.2f} s'
              + ('' if label != 'aot' else f' (numba imported: {bool(c["numba_loaded"])})'))

    if '--parallel' in sys.argv[1:]:
        ratio, identical, compile_s, layer = parallel_experiment(problem, scattered)
        print(f'\nExperiment, prange over designs ({layer} threading layer, compiled in '
              f'{compile_s:.1f} s): {ratio:.2f}x the serial loop, bit-identical: {identical}')


if __name__ == '__main__':
    main()
