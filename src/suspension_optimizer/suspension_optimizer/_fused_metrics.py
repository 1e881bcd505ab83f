"""The optimiser's fused evaluation: half-car response, weighting and integration in one pass.

For each design (front and rear suspension stiffness k (N/m) and damping c (N s/m); every other
vehicle parameter fixed) and each output o of :data:`OUTPUTS` this computes the weighted mean
square ``sum_l w_o[l] |H_o(f_l)|^2`` over the frequency lines, where H is the half-car's
frequency response per metre of front-wheel road with the rear input delayed by L/v. The
caller's weights hold the quadrature, the road PSD and (for the seat) |W_k|^2, so a mean
square is an integral ``int |H|^2 G_q df`` and a_w^2 is ``int |W_k H|^2 G_q df``.

The response is the closed form of :func:`halfcar_model.frequency.frequency_response` (dynamic
condensation of the seat and the two unsprung masses onto the body, Cramer's rule on the 2x2
body system), written out in real arithmetic per design and line, so that no complex
temporaries of (designs x lines) are built: the loop over lines of one design
(:mod:`._fused_kernels`) compiles (numba; built ahead of time by the set-up,
:mod:`halfcar_model.compiled`, else on first use and cached on disk) to SIMD code, 15-80x
faster than the numpy broadcast of the same formulas (``benchmarks/bench_optimizer.py``). One
design's numbers do not depend on the other designs of the call. The loop is serial and
releases the GIL: numba's ``parallel=True`` gave 1.0-1.3x on this project's shared 2-core
machines, for twice the compile time and a threading layer (OpenMP) that is not fork-safe.

Another output is a weight row here (:data:`OUTPUTS`) and its |.|^2 in :func:`._fused_kernels._powers`, which
has the body points above the axles (y_f, y_r) and the body bounce and pitch at hand.

Per corner (k, c, tyre kappa_t = k_t + j w c_t, hop = kappa_t - w^2 m_u, kappa = k + j w c,
D = kappa + hop) the body sees the dynamic stiffness S = kappa hop / D and the road force
P q (P = kappa kappa_t / D); the unsprung mass follows as deflection = (hop / D) y - (kappa_t /
D) q and tyre load = kappa_t (q - y + deflection) = -P y + kappa_t (1 - kappa_t / D) q, with y
the body point above the axle.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace

import numpy as np

from halfcar_model.quarter_car import QuarterCar
from halfcar_model.vehicle import Vehicle

#: Outputs, in the order of the weights' rows and of the result's columns.
OUTPUTS = ('seat_accel', 'front_deflection', 'rear_deflection', 'front_rdl', 'rear_rdl')
#: The same for one axle's quarter car (:class:`halfcar_model.quarter_car.QuarterCar`).
QUARTER_OUTPUTS = ('body_accel', 'deflection', 'rdl')

# rows of the per-line constants
(_W, _SEAT_RE, _SEAT_IM, _C11_RE, _C11_IM, _C12_RE, _C12_IM, _C22_RE, _C22_IM,
 _KTF_RE, _KTF_IM, _HOPF_RE, _HOPF_IM, _KTR_RE, _KTR_IM, _HOPR_RE, _HOPR_IM,
 _DELAY_RE, _DELAY_IM, _WEIGHTS) = range(20)
_ROWS = _WEIGHTS + len(OUTPUTS)
# the quarter car's
_Q_W, _Q_W2M, _Q_KT_RE, _Q_KT_IM, _Q_HOP_RE, _Q_HOP_IM, _Q_WEIGHTS = range(7)

#: Designs per call of the compiled loop: bounds the work between checks for Ctrl-C.
CHUNK_DESIGNS = 1 << 14
#: The module of the compiled loops.
KERNEL_MODULE = 'suspension_optimizer._fused_kernels'


@functools.cache
def kernels() -> SimpleNamespace:
    """Return the compiled loops (``mean_squares``, ``quarter_mean_squares``).

    From the set-up's ahead-of-time build, no numba import, or else numba's (which may raise ImportError
    or RuntimeError where it cannot load).
    """
    from halfcar_model.compiled import kernel
    return SimpleNamespace(**{name: kernel(KERNEL_MODULE, name) for name in ('mean_squares', 'quarter_mean_squares')})


def line_constants(v: Vehicle, freq_hz, speed: float, weights) -> np.ndarray:
    """Everything that depends only on the frequency line, as real rows (_ROWS, lines).

    ``weights`` (len(OUTPUTS), lines): the quadrature weights of each output's mean square,
    times the road PSD.
    """
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    w2 = w * w
    kappa_s = v.seat_stiffness + 1j * w * v.seat_damping
    seat_transmissibility = kappa_s / (kappa_s - w2 * v.seat_mass)
    S_s = kappa_s * (1.0 - seat_transmissibility)
    ls = v.seat_position
    kt_f = v.front_tire_stiffness + 1j * w * v.front_tire_damping
    kt_r = v.rear_tire_stiffness + 1j * w * v.rear_tire_damping
    complex_rows = (
        -w2 * seat_transmissibility,                 # seat acceleration per seat-point motion
        S_s - w2 * v.body_mass,                      # body 2x2 system without the corners
        ls * S_s,
        ls ** 2 * S_s - w2 * v.pitch_inertia,
        kt_f, kt_f - w2 * v.front_unsprung_mass,
        kt_r, kt_r - w2 * v.rear_unsprung_mass,
        np.exp(-1j * w * (v.wheelbase / speed)),     # rear road input per front
    )
    out = np.empty((_ROWS, w.size))
    out[_W] = w
    for i, z in enumerate(complex_rows):
        out[1 + 2 * i] = z.real
        out[2 + 2 * i] = z.imag
    out[_WEIGHTS:] = weights
    return out


def mean_squares(v: Vehicle, freq_hz, speed: float, weights, kf, cf, kr, cr) -> np.ndarray:
    """Return the half-car's weighted mean squares for many designs, fused over the lines.

    Weighted mean squares (designs..., len(OUTPUTS)) of the outputs for the designs
    (kf, cf, kr, cr: arrays that broadcast; N/m and N s/m), vehicle ``v`` otherwise, at
    ``speed`` (m/s); ``weights`` (len(OUTPUTS), lines) as in :func:`line_constants`.
    """
    L = line_constants(v, freq_hz, speed, weights)
    designs = _flat_designs(kf, cf, kr, cr)
    out = np.empty((designs[0].size, len(OUTPUTS)))
    a, b, ls = (float(x) for x in (v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position))
    G_inv = [1.0 / float(x) for x in (v.front_static_load, v.rear_static_load)]
    loop = kernels().mean_squares
    for lo in range(0, out.shape[0], CHUNK_DESIGNS):
        part = slice(lo, lo + CHUNK_DESIGNS)
        loop(*(x[part] for x in designs), L, a, b, ls, *G_inv, out[part])
    shape = np.broadcast_shapes(*(np.shape(x) for x in (kf, cf, kr, cr)))
    return out.reshape(shape + (len(OUTPUTS),))


def _flat_designs(*params):
    """Return the design variables broadcast against each other, as contiguous 1-D float arrays."""
    return [np.ascontiguousarray(x, dtype=float).ravel()
            for x in np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in params))]


def quarter_line_constants(qc: QuarterCar, freq_hz, weights) -> np.ndarray:
    """Return the quarter car's per-line constants; ``weights`` (len(QUARTER_OUTPUTS), lines)."""
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    kt = qc.tire_stiffness + 1j * w * qc.tire_damping
    hop = kt - w * w * qc.unsprung_mass
    return np.vstack([w, w * w * qc.sprung_mass, kt.real, kt.imag, hop.real, hop.imag,
                      np.asarray(weights, dtype=float)])


def quarter_mean_squares(qc: QuarterCar, freq_hz, weights, k, c) -> np.ndarray:
    """Return the quarter car's weighted mean squares for many designs.

    Weighted mean squares (designs..., len(QUARTER_OUTPUTS)) of the quarter car ``qc`` with
    suspension stiffness k (N/m) and damping c (N s/m) (arrays that broadcast) in place of
    its own; ``weights`` (len(QUARTER_OUTPUTS), lines) as for :func:`mean_squares`.
    """
    L = quarter_line_constants(qc, freq_hz, weights)
    designs = _flat_designs(k, c)
    out = np.empty((designs[0].size, len(QUARTER_OUTPUTS)))
    G_inv = 1.0 / float(qc.static_load)
    loop = kernels().quarter_mean_squares
    for lo in range(0, out.shape[0], CHUNK_DESIGNS):
        part = slice(lo, lo + CHUNK_DESIGNS)
        loop(*(x[part] for x in designs), L, G_inv, out[part])
    return out.reshape(np.broadcast_shapes(np.shape(k), np.shape(c)) + (len(QUARTER_OUTPUTS),))
