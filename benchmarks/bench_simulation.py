"""Time-domain simulation: throughput against scipy, a compiled C loop and the previous kernel,
the per-call cost of small blocks, the kernel's compile cost, and the discretisation error
against the frequency domain.

Throughput: the full 10-state half-car (default vehicle) with all outputs on a class C road at
30 km/h sampled at 1 kHz (2 M samples), all in one run, medians of interleaved repeats:

- ours: HalfCarSimulator, one call, streamed in 16 k blocks, and with the states;
- the previous kernel (modal recursions through scipy.signal.lfilter, GEMMs for drive and
  outputs), kept here as the "before" anchor;
- scipy.signal.lsim (FOH interpolation, the call a user would write) and scipy.signal.dlsim on
  the FOH-discretised model, on the first 100 k samples (rates per sample);
- a plain C loop of the same FOH recursion in physical coordinates (``foh_physical.c``, gcc -O3,
  sizes from the model), called through ctypes, in one call and in 16 k blocks; skipped when
  gcc is missing.

A one-call figure includes the first touch of a fresh 2 M-sample result (144 MB; page faults are
slow on a virtual machine); the 16 k-block figures reuse memory and show the arithmetic.

Small blocks: the vehicle node steps 50 samples at a time with the states; the cost per call,
ours against the previous kernel. Compile cost: a fresh process constructing a simulator and
stepping its first block, with an empty numba cache (cold) and again with it filled (warm).

Accuracy: RMS of every output on a long random ISO class C road (30 km/h, 1 kHz) against the
frequency-domain RMS over the same band, for our FOH and for a zero-order hold.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.linalg
import scipy.signal

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / 'src' / 'halfcar_model' / 'test'))

from test_halfcar_time_domain import random_road  # noqa: E402
from timing import median_time  # noqa: E402

from halfcar_model import frequency, matrices  # noqa: E402
from halfcar_model.simulate import MAX_EIGENVECTOR_CONDITION, HalfCarSimulator, discretize_foh, simulate  # noqa: E402
from halfcar_model.state_space import state_space  # noqa: E402
from halfcar_model.vehicle import load_vehicle  # noqa: E402
from road_profile.iso8608 import RoadSpectrum  # noqa: E402
from road_profile.wheel_inputs import wheel_input_pair  # noqa: E402

FS, SPEED = 1000.0, 30 / 3.6
ROUNDS = 7


class PreviousSimulator:
    """The kernel before the compiled one, for the before/after figures: modal recursions
    ``xi_i[k] = lambda_i xi_i[k-1] + r_i[k]`` through scipy.signal.lfilter per mode, drive and
    outputs as GEMMs, in chunks of 16384 samples (modal path only, half-car start rule)."""

    CHUNK = 16384

    def __init__(self, vehicle, fs):
        ss = self.ss = state_space(vehicle)
        self.vehicle, self.fs = vehicle, fs
        _, G0, G1 = discretize_foh(ss.A, ss.B, 1.0 / fs)
        W = np.vstack([G1.T, (G0 - G1).T])
        lam, V = np.linalg.eig(ss.A)
        assert np.linalg.cond(V) < MAX_EIGENVECTOR_CONDITION
        keep = lam.imag >= 0
        weight = np.where(lam[keep].imag > 0, 2.0, 1.0)
        self._to_state = np.linalg.inv(V)[keep]
        self._pole = np.exp(lam[keep] / fs)
        self._drive = np.ascontiguousarray(W @ self._to_state.T).view(float)
        self._out = self._interleave((ss.C @ V[:, keep] * weight).T)
        self._phys = self._interleave((V[:, keep] * weight).T)
        self._x = self._u_last = None
        self._fresh = False

    @staticmethod
    def _interleave(Z):
        R = np.empty((2 * Z.shape[0], Z.shape[1]))
        R[0::2], R[1::2] = Z.real, -Z.imag
        return R

    def step(self, u, return_states=False):
        u = np.asarray(u, dtype=float).reshape(-1, 2)
        n = u.shape[0]
        y = np.empty((n, self._out.shape[1]))
        x = np.empty((n, self._phys.shape[1])) if return_states else None
        if n and self._u_last is None:
            x0 = np.concatenate([matrices.rigid_placement(self.vehicle, u[0]), np.zeros(5)])
            self._x = self._to_state @ (x0 - self.ss.input_shift @ u[0])
            self._u_last, self._fresh = u[0], True
        for lo in range(0, n, self.CHUNK):
            hi = min(n, lo + self.CHUNK)
            self._chunk(u[lo:hi], y[lo:hi], None if x is None else x[lo:hi])
        return (y, x) if return_states else y

    def _chunk(self, u, y, x):
        n, m = u.shape
        up = np.empty((n, 2 * m))
        up[:, :m], up[0, m:], up[1:, m:] = u, self._u_last, u[:-1]
        drive = up @ self._drive
        r = drive.view(complex)
        if self._fresh:
            r[0] = self._x
        for i, pole in enumerate(self._pole):
            zi = [0j] if self._fresh else [pole * self._x[i]]
            r[:, i] = scipy.signal.lfilter([1.0], [1.0, -pole], r[:, i], zi=zi)[0]
        self._x, self._fresh, self._u_last = r[-1].copy(), False, u[-1].copy()
        np.matmul(drive, self._out, out=y)
        y += u @ self.ss.D.T
        if np.any(self.ss.E):
            y += (up[:, :m] - up[:, m:]) * self.fs @ self.ss.E.T
        if x is not None:
            np.matmul(drive, self._phys, out=x)
            x += u @ self.ss.input_shift.T


class CLoop:
    """The C loop compiled for this model's sizes (``foh_physical.c``, gcc -O3) as a block-wise
    simulator: ``step(u) -> y`` with the state carried across calls. ``CLoop.build`` gives None
    without gcc."""

    @classmethod
    def build(cls, ss, fs, workdir):
        gcc = shutil.which('gcc')
        if gcc is None:
            return None
        (n, m), p = ss.B.shape, ss.C.shape[0]
        lib_path = Path(workdir) / 'foh_physical.so'
        subprocess.run([gcc, '-O3', '-shared', '-fPIC', f'-DNX={n}', f'-DNU={m}', f'-DNY={p}',
                        str(HERE / 'foh_physical.c'), '-o', str(lib_path)], check=True)
        lib = ctypes.CDLL(str(lib_path))
        ptr = ctypes.POINTER(ctypes.c_double)
        lib.foh_physical.argtypes = [ctypes.c_long, ctypes.c_int] + [ptr] * 6 \
            + [ctypes.c_double] + [ptr] * 4
        lib.foh_physical.restype = None
        return lambda x0: cls(lib, ss, fs, x0)

    def __init__(self, lib, ss, fs, x0):
        """``x0``: the model state (x - input_shift u) at the first sample."""
        Phi, G0, G1 = discretize_foh(ss.A, ss.B, 1.0 / fs)
        self._lib, self._fs, self._p = lib, fs, ss.C.shape[0]
        self._mats = [np.ascontiguousarray(a, dtype=float)
                      for a in (Phi, G0, G1, ss.C, ss.D, ss.E)]
        self._x = np.array(x0, dtype=float)
        self._u_prev = None

    def step(self, u):
        u = np.ascontiguousarray(u, dtype=float)
        fresh = self._u_prev is None
        if fresh:
            self._u_prev = u[0].copy()
        y = np.empty((u.shape[0], self._p))
        ptr = ctypes.POINTER(ctypes.c_double)
        arrays = self._mats[:6] + [u, self._x, self._u_prev, y]
        pointers = [a.ctypes.data_as(ptr) for a in arrays]
        self._lib.foh_physical(u.shape[0], int(fresh), *pointers[:6], self._fs, *pointers[6:])
        return y


def road_input(v, n):
    """Wheel inputs (n, 2), m, of a random class C road at 30 km/h, 1 kHz."""
    q = random_road(FS, (n + 2000) / FS, RoadSpectrum.from_class('C'), SPEED, (0.5, 80.0), seed=1)
    q1, q2 = wheel_input_pair(q, FS, v.wheelbase, SPEED)
    return np.column_stack([q1, q2])[:n]


def interleaved_medians(cases, repeats):
    """Median wall time (s) of each case, the cases run in turn in every round (the machine's
    load drifts: this keeps the ratios side by side)."""
    for fn in cases.values():
        fn()                                                 # warm: compile, first touch
    times = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            times[name].append(median_time(fn, 1))
    return {name: statistics.median(ts) for name, ts in times.items()}


def streamed(sim, u, block, states=False):
    for lo in range(0, u.shape[0], block):
        if states:
            sim.step(u[lo:lo + block], return_states=True)
        else:
            sim.step(u[lo:lo + block])


def throughput():
    v = load_vehicle()
    ss = state_space(v)
    n_ours, n_scipy = 2_000_000, 100_000
    u = road_input(v, n_ours)
    us = u[:n_scipy]
    x0 = np.concatenate([matrices.rigid_placement(v, u[0]), np.zeros(5)])
    x0_model = x0 - ss.input_shift @ u[0]
    sys_c = (ss.A, ss.B, ss.C, ss.D)
    dsys = scipy.signal.cont2discrete(sys_c, 1 / FS, method='foh')
    t = np.arange(n_scipy) / FS
    with tempfile.TemporaryDirectory() as tmp:
        c_loop = CLoop.build(ss, FS, tmp)
        y_ours = HalfCarSimulator(v, FS).step(u)
        y_prev = PreviousSimulator(v, FS).step(u)
        cases = {
            'ours, one call': (n_ours, lambda: HalfCarSimulator(v, FS).step(u)),
            'ours, 16 k blocks': (n_ours, lambda: streamed(HalfCarSimulator(v, FS), u, 16384)),
            'ours, one call, with states':
                (n_ours, lambda: HalfCarSimulator(v, FS).step(u, return_states=True)),
            'previous (lfilter), one call': (n_ours, lambda: PreviousSimulator(v, FS).step(u)),
            'previous (lfilter), 16 k blocks':
                (n_ours, lambda: streamed(PreviousSimulator(v, FS), u, 16384)),
            'scipy.signal.lsim (interp=True)':
                (n_scipy, lambda: scipy.signal.lsim(sys_c, us, t, interp=True)),
            'scipy.signal.dlsim (FOH model)': (n_scipy, lambda: scipy.signal.dlsim(dsys, us)),
        }
        if c_loop is None:
            print('gcc not found: the C loop anchor is skipped')
        else:
            y_c = c_loop(x0_model).step(u)
            cases['C loop, physical (gcc -O3)'] = (n_ours, lambda: c_loop(x0_model).step(u))
            cases['C loop, 16 k blocks'] = (n_ours, lambda: streamed(c_loop(x0_model), u, 16384))
        med = interleaved_medians({name: fn for name, (_, fn) in cases.items()}, ROUNDS)
    rate = {name: cases[name][0] / med[name] for name in cases}
    ours, lsim = rate['ours, one call'], rate['scipy.signal.lsim (interp=True)']
    print(f'Time-domain simulation, {ss.A.shape[0]} states, {ss.C.shape[0]} outputs, class C road '
          f'at 30 km/h, fs = 1 kHz, {n_ours:,} samples (lsim, dlsim: {n_scipy:,}); median of '
          f'{ROUNDS}:')
    for name in cases:
        print(f'  {name:<34} {rate[name] / 1e6:8.3f} M samples/s   ours (one call)/this = '
              f'{ours / rate[name]:7.2f}x')
    print(f'  ratios: ours/lsim = {ours / lsim:.1f}x (target >= 50; 16 k blocks '
          f'{rate["ours, 16 k blocks"] / lsim:.1f}x), '
          f'ours/previous = {ours / rate["previous (lfilter), one call"]:.1f}x, '
          f'ours 16 k blocks/previous 16 k blocks = '
          f'{rate["ours, 16 k blocks"] / rate["previous (lfilter), 16 k blocks"]:.1f}x')
    if c_loop is not None:
        c, c16 = rate['C loop, physical (gcc -O3)'], rate['C loop, 16 k blocks']
        print(f'          ours/C = {ours / c:.2f} (target >= 0.40; 16 k blocks '
              f'{rate["ours, 16 k blocks"] / c16:.2f}), C/lsim = {c / lsim:.1f}x')
    rms = np.sqrt(np.mean(y_prev ** 2, axis=0))
    print(f'  agreement, max |diff| / RMS over all outputs: ours vs previous '
          f'{(np.abs(y_ours - y_prev).max(axis=0) / rms).max():.1e}'
          + ('' if c_loop is None else
             f', C vs previous {(np.abs(y_c - y_prev).max(axis=0) / rms).max():.1e}'))


def block_cost(block=50, calls=2000):
    """Per-call cost of the vehicle node's small blocks (with states), ours vs previous."""
    v = load_vehicle()
    u = road_input(v, block * calls)
    sims = {'ours': HalfCarSimulator, 'previous (lfilter)': PreviousSimulator}
    med = interleaved_medians({
        name + (', with states' if states else ''):
            (lambda cls=cls, states=states: streamed(cls(v, FS), u, block, states))
        for name, cls in sims.items() for states in (True, False)}, ROUNDS)
    construct = interleaved_medians(
        {name: (lambda cls=cls: cls(v, FS)) for name, cls in sims.items()}, 21)
    print(f'\nSmall blocks ({block} samples, {calls} calls; median of {ROUNDS}), per call:')
    for name, t in med.items():
        print(f'  {name:<30} {1e6 * t / calls:8.1f} us per call')
    ratio = med['previous (lfilter), with states'] / med['ours, with states']
    print(f'  previous/ours with states = {ratio:.1f}x; construction (parameter change): '
          + ', '.join(f'{name} {1e3 * t:.2f} ms' for name, t in construct.items()))


FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from halfcar_model.simulate import HalfCarSimulator
from halfcar_model.vehicle import load_vehicle
v = load_vehicle()
t1 = time.perf_counter()
sim = HalfCarSimulator(v, 1000.0)
t2 = time.perf_counter()
sim.step(np.zeros((50, 2)), return_states=True)
t3 = time.perf_counter()
sim.step(np.zeros((50, 2)), return_states=True)
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def compile_cost():
    """A fresh process: import, first simulator (numba import and kernel compile or cache
    load), first and second 50-sample step; with an empty numba cache, then a filled one."""
    print('\nFirst use in a fresh process (numba cache in a temp dir):')
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ('cold (empty cache)', 'warm (cache filled)'):
            out = subprocess.run([sys.executable, '-c', FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            imp, construct, first, second = map(float, out)
            print(f'  {label:<20} import {imp:6.2f} s   first simulator {construct:6.2f} s   '
                  f'first step {1e3 * first:6.2f} ms   second {1e6 * second:7.1f} us')


def discretize_zoh(A: np.ndarray, B: np.ndarray, dt: float):
    """(Phi, Gamma) of the zero-order-hold discretisation: the hold the simulator does not use,
    measured here beside its first-order hold."""
    n, m = B.shape
    blk = np.zeros((n + m, n + m))
    blk[:n, :n], blk[:n, n:] = A * dt, B * dt
    E = scipy.linalg.expm(blk)
    return E[:n, :n], E[:n, n:]


def zoh_outputs(v, q1, q2, fs):
    ss = state_space(v)
    Phi, Gam = discretize_zoh(ss.A, ss.B, 1 / fs)
    u = np.column_stack([q1, q2])
    x0 = np.concatenate([matrices.rigid_placement(v, u[0]), np.zeros(5)])
    _, y, _ = scipy.signal.dlsim((Phi, Gam, ss.C, ss.D, 1 / fs), u, x0=x0)
    return y


def accuracy():
    v = load_vehicle()
    speed, fs, band = SPEED, FS, (0.5, 40.0)
    road = RoadSpectrum.from_class('C')
    q = random_road(fs, 300.0, road, speed, band, seed=3)
    ride = simulate(v, q, fs, speed)
    keep = ride.t > 5.0
    q1, q2 = wheel_input_pair(q, fs, v.wheelbase, speed)
    y_zoh = zoh_outputs(v, q1, q2, fs)
    fd = frequency.response_rms(v, speed, road, band=band, lines=4096)
    print('\nRMS error against the frequency domain, class C, 30 km/h, 1 kHz, 300 s:')
    print(f'  {"output":<18} {"FOH (ours)":>11} {"ZOH":>9}')
    for j, name in enumerate(matrices.OUTPUT_NAMES):
        foh = np.sqrt(np.mean(ride.outputs[name][keep] ** 2)) / fd[name] - 1
        zoh = np.sqrt(np.mean(y_zoh[keep, j] ** 2)) / fd[name] - 1
        print(f'  {name:<18} {100 * foh:+10.3f}% {100 * zoh:+8.3f}%')


if __name__ == '__main__':
    t_start = time.perf_counter()
    throughput()
    block_cost()
    compile_cost()
    accuracy()
    print(f'\n({time.perf_counter() - t_start:.0f} s; load average {os.getloadavg()[0]:.1f} '
          f'on {os.cpu_count()} cores)')
