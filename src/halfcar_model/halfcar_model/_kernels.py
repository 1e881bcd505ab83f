"""Compiled inner loops of :class:`halfcar_model.simulate.Simulator` (numba).

Both kernels step the same shifted first-order-hold recursion, block by block:

    w[k] = T w[k-1] + Bw u[k-1],       z[k] = [w[k], u[k], u[k] - u[k-1]],
    y[k] = My' z[k],                    x[k] = Mx' z[k],

``T`` diagonal in modal coordinates (a pole per mode, the state as real and imaginary parts)
or the dense ``Phi`` in physical ones. The caller's scratch ``Z`` (rows of z, block) holds the
z columns of one block, ``acc`` (outputs or states, block) its outputs. Per block it fills
the z columns (inputs, differences, drive ``Bw u[k-1]``), runs the recursion over them (the
only sequential part: four multiply-adds per mode and sample, latency-bound, all modes
interleaved), then forms the outputs as ``M' Z`` with time innermost into the scratch ``acc``
and stores them row-major. Every loop but the recursion is a unit-stride loop over the block
that LLVM vectorises, and the block stays in L1 cache.

Why this shape (measured side by side while choosing it, half-car, 10 states, 9 outputs): with
sizes known only at run time, a per-sample loop (drive, recursion and outputs of one sample at
a time) ran at half this speed or less, its short inner loops neither vectorising nor keeping
accumulators in registers; accumulating straight into the output, or into time-contiguous
output rows, was slower than the L1 scratch; scratch rows exactly 1 KiB apart measured slower
than padded ones (4 KiB aliasing between rows stored and loaded); a BLAS block-Toeplitz (zero-
state responses of all blocks through the Markov parameters) needs ~700 multiply-adds per sample
and ran 4-6x slower.

Floating point: only multiply-add contraction (FMA) is allowed, no reassociation, so results
do not depend on the vector width. Built ahead of time by the set-up
(:mod:`halfcar_model.compiled`: no numba at run time); else compiled once per process for one
float64 signature (``cache=True``: later processes load the machine code from numba's cache),
on first use.
"""

from __future__ import annotations

import functools

import numba

_FASTMATH = {'contract'}           # numba wants a set

_f8_2d = numba.float64[:, ::1]
_f8_1d = numba.float64[::1]
#: (u, u_prev, advance_first, transition, drive, state, y_map, y, x_map, x, Z, acc, block)
SIGNATURE = numba.void(_f8_2d, _f8_1d, numba.boolean, _f8_2d, _f8_2d, _f8_1d,
                       _f8_2d, _f8_2d, _f8_2d, _f8_2d, _f8_2d, _f8_2d, numba.intp)


@numba.njit(nogil=True)
def _check_shapes(u, drive, y_map, y, x_map, x, Z, acc, block):
    """Refuse inconsistent arrays (the loops index without bounds checks)."""
    n, m = u.shape
    if (block < 1 or Z.shape[1] < block or acc.shape[1] < block
            or drive.shape[0] != m or Z.shape[0] != drive.shape[1] + 2 * m
            or y_map.shape[0] != Z.shape[0] or x_map.shape[0] != Z.shape[0]
            or y.shape[0] != n or y.shape[1] != y_map.shape[1] or acc.shape[0] < y.shape[1]
            or (x.shape[1] and (x.shape[0] != n or x.shape[1] != x_map.shape[1]
                                or acc.shape[0] < x.shape[1]))):
        raise ValueError('simulation kernel: inconsistent array shapes')


@numba.njit(nogil=True, fastmath=_FASTMATH)
def _load_inputs(u, k0, n, u_prev, drive, Z):
    """Columns 0..n-1 of Z from the inputs u[k0:k0+n].

    Rows ns.. the input, ns+m.. its difference to the previous sample, rows ..ns the drive ``drive'
    u[k-1]``.
    """
    m = u.shape[1]
    ns = drive.shape[1]
    for j in range(m):
        prev = u_prev[j]
        for t in range(n):
            cur = u[k0 + t, j]
            Z[ns + j, t] = cur
            Z[ns + m + j, t] = cur - prev
            prev = cur
        u_prev[j] = prev
    for i in range(ns):
        c = drive[0, i]
        for t in range(n):
            Z[i, t] = c * (Z[ns, t] - Z[ns + m, t])
    for j in range(1, m):
        for i in range(ns):
            c = drive[j, i]
            for t in range(n):
                Z[i, t] += c * (Z[ns + j, t] - Z[ns + m + j, t])


@numba.njit(nogil=True, fastmath=_FASTMATH)
def _map_block(M, Z, n, acc, out, k0):
    """Map a block of z columns to outputs or states.

    ``out[k0:k0+n] = (M' Z[:, :n])'``: accumulated in the scratch rows ``acc`` with time
    innermost (four rows of Z per pass), then stored sample by sample, row-major.
    """
    nz, p = M.shape
    for o in range(p):
        c0, c1 = M[0, o], M[1, o]
        for t in range(n):
            acc[o, t] = c0 * Z[0, t] + c1 * Z[1, t]
        i = 2
        while i + 4 <= nz:
            c0, c1, c2, c3 = M[i, o], M[i + 1, o], M[i + 2, o], M[i + 3, o]
            for t in range(n):
                acc[o, t] += ((c0 * Z[i, t] + c1 * Z[i + 1, t])
                              + (c2 * Z[i + 2, t] + c3 * Z[i + 3, t]))
            i += 4
        while i < nz:
            c0 = M[i, o]
            for t in range(n):
                acc[o, t] += c0 * Z[i, t]
            i += 1
    for t in range(n):
        for o in range(p):
            out[k0 + t, o] = acc[o, t]


def _modal_foh(u, u_prev, advance_first, pole, drive, state, y_map, y, x_map, x, Z, acc, block):
    """Run the first-order-hold recursion in modal coordinates over a block.

    Modal recursion: ``pole`` (2, n_modes) real and imaginary parts of the discrete poles,
    ``state`` (2 n_modes) real then imaginary parts of w; both updated in place, as is
    ``u_prev``. ``advance_first=False``: the first sample is the state itself.
    """
    _check_shapes(u, drive, y_map, y, x_map, x, Z, acc, block)
    if pole.shape[0] != 2 or 2 * pole.shape[1] != state.size or drive.shape[1] != state.size:
        raise ValueError('simulation kernel: inconsistent array shapes')
    n_samples = u.shape[0]
    ns = state.size
    nm = ns // 2
    for k0 in range(0, n_samples, block):
        n = block if k0 + block <= n_samples else n_samples - k0
        _load_inputs(u, k0, n, u_prev, drive, Z)
        t0 = 0
        if k0 == 0 and not advance_first:
            for i in range(ns):
                Z[i, 0] = state[i]
            t0 = 1
        for t in range(t0, n):
            # the chain runs through the compact ``state`` (a column of Z is strided)
            for i in range(nm):
                a, b = pole[0, i], pole[1, i]
                wr, wi = state[i], state[nm + i]
                # drive first: the chain from the previous state is two FMAs long
                wr, wi = a * wr + (Z[i, t] - b * wi), a * wi + (Z[nm + i, t] + b * wr)
                state[i], state[nm + i] = wr, wi
                Z[i, t], Z[nm + i, t] = wr, wi
        _map_block(y_map, Z, n, acc, y, k0)
        if x.shape[1]:
            _map_block(x_map, Z, n, acc, x, k0)


def _physical_foh(u, u_prev, advance_first, Phi, drive, state, y_map, y, x_map, x, Z, acc, block):
    """Run the same recursion with a dense transition matrix ``Phi`` (n, n) and a real state (n).

    The fallback for a near-defective A.
    """
    _check_shapes(u, drive, y_map, y, x_map, x, Z, acc, block)
    if Phi.shape[0] != state.size or Phi.shape[1] != state.size or drive.shape[1] != state.size:
        raise ValueError('simulation kernel: inconsistent array shapes')
    n_samples = u.shape[0]
    ns = state.size
    for k0 in range(0, n_samples, block):
        n = block if k0 + block <= n_samples else n_samples - k0
        _load_inputs(u, k0, n, u_prev, drive, Z)
        t0 = 0
        if k0 == 0 and not advance_first:
            for i in range(ns):
                Z[i, 0] = state[i]
            t0 = 1
        for t in range(t0, n):
            for i in range(ns):
                s = Z[i, t]
                for j in range(ns):
                    s += Phi[i, j] * state[j]
                Z[i, t] = s
            for i in range(ns):
                state[i] = Z[i, t]
        _map_block(y_map, Z, n, acc, y, k0)
        if x.shape[1]:
            _map_block(x_map, Z, n, acc, x, k0)


@functools.cache
def foh_kernel(modal: bool):
    """Return the compiled kernel (compiled, or loaded from numba's cache, on the first request)."""
    fn = _modal_foh if modal else _physical_foh
    try:
        return numba.njit(SIGNATURE, cache=True, nogil=True, fastmath=_FASTMATH)(fn)
    except RuntimeError:            # no writable cache location: compile for this process only
        return numba.njit(SIGNATURE, nogil=True, fastmath=_FASTMATH)(fn)


#: The kernels by name, as :mod:`halfcar_model.compiled` loads them (built ahead of time by the
#: set-up, or by numba): name -> (the numba dispatcher's maker, signature).
KERNELS = {
    'modal_foh': (lambda: foh_kernel(True), SIGNATURE),
    'physical_foh': (lambda: foh_kernel(False), SIGNATURE),
}
