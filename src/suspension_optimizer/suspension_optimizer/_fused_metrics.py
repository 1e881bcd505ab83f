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
temporaries of (designs x lines) are built: the loop over lines of one design compiles
(numba, cached on disk) to SIMD code, 15-80x faster than the numpy broadcast of the same
formulas (``benchmarks/bench_optimizer.py``). One design's numbers do not depend on the other
designs of the call. The loop is serial and releases the GIL: numba's ``parallel=True`` gave
1.0-1.3x on this project's shared 2-core machines, for twice the compile time and a threading
layer (OpenMP) that is not fork-safe.

Another output is a weight row here (:data:`OUTPUTS`) and its |.|^2 in :func:`_powers`, which
has the body points above the axles (y_f, y_r) and the body bounce and pitch at hand.

Per corner (k, c, tyre kappa_t = k_t + j w c_t, hop = kappa_t - w^2 m_u, kappa = k + j w c,
D = kappa + hop) the body sees the dynamic stiffness S = kappa hop / D and the road force
P q (P = kappa kappa_t / D); the unsprung mass follows as deflection = (hop / D) y - (kappa_t /
D) q and tyre load = kappa_t (q - y + deflection) = -P y + kappa_t (1 - kappa_t / D) q, with y
the body point above the axle.
"""

from __future__ import annotations

import numpy as np
from numba import njit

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

# reassoc: the sums over lines vectorise; contract: fused multiply-add. error_model='numpy':
# no ZeroDivisionError check, which would keep the divisions (and the loop) scalar. The helpers
# are inlined by numba (inline='always'): as calls, their tuple results keep the loop scalar.
_JIT = dict(cache=True, nogil=True, error_model='numpy', fastmath={'reassoc', 'contract'})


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


@njit(inline='always', **_JIT)
def _corner(k, c, w, kt_re, kt_im, hop_re, hop_im, q_re, q_im, G_inv):
    """One corner at one line: S, the road force F = P q, and the coefficients of deflection
    = A_d y + B_d and relative load = A_l y + B_l in the body point motion y (real pairs)."""
    kap_im = w * c
    d_re = k + hop_re
    d_im = kap_im + hop_im
    s = 1.0 / (d_re * d_re + d_im * d_im)
    di_re = d_re * s                                # 1 / D
    di_im = -d_im * s
    ad_re = hop_re * di_re - hop_im * di_im         # hop / D
    ad_im = hop_re * di_im + hop_im * di_re
    kd_re = kt_re * di_re - kt_im * di_im           # kappa_t / D
    kd_im = kt_re * di_im + kt_im * di_re
    S_re = k * ad_re - kap_im * ad_im               # kappa hop / D
    S_im = k * ad_im + kap_im * ad_re
    P_re = k * kd_re - kap_im * kd_im               # kappa kappa_t / D
    P_im = k * kd_im + kap_im * kd_re
    l_re = kt_re * (1.0 - kd_re) + kt_im * kd_im    # kappa_t (1 - kappa_t / D)
    l_im = kt_im * (1.0 - kd_re) - kt_re * kd_im
    return (S_re, S_im,
            P_re * q_re - P_im * q_im, P_re * q_im + P_im * q_re,
            ad_re, ad_im,
            -(kd_re * q_re - kd_im * q_im), -(kd_re * q_im + kd_im * q_re),
            -P_re * G_inv, -P_im * G_inv,
            (l_re * q_re - l_im * q_im) * G_inv, (l_re * q_im + l_im * q_re) * G_inv)


@njit(inline='always', **_JIT)
def _powers(L, i, a, b, ls, front, rear):
    """|H|^2 of the outputs at line i from the two corners: the 2x2 body solve."""
    (Sf_re, Sf_im, Ff_re, Ff_im, Adf_re, Adf_im, Bdf_re, Bdf_im,
     Alf_re, Alf_im, Blf_re, Blf_im) = front
    (Sr_re, Sr_im, Fr_re, Fr_im, Adr_re, Adr_im, Bdr_re, Bdr_im,
     Alr_re, Alr_im, Blr_re, Blr_im) = rear
    z11_re = Sf_re + Sr_re + L[_C11_RE, i]
    z11_im = Sf_im + Sr_im + L[_C11_IM, i]
    z12_re = a * Sf_re - b * Sr_re + L[_C12_RE, i]
    z12_im = a * Sf_im - b * Sr_im + L[_C12_IM, i]
    z22_re = a * a * Sf_re + b * b * Sr_re + L[_C22_RE, i]
    z22_im = a * a * Sf_im + b * b * Sr_im + L[_C22_IM, i]
    det_re = z11_re * z22_re - z11_im * z22_im - (z12_re * z12_re - z12_im * z12_im)
    det_im = z11_re * z22_im + z11_im * z22_re - 2.0 * z12_re * z12_im
    s = 1.0 / (det_re * det_re + det_im * det_im)
    inv_re = det_re * s
    inv_im = -det_im * s
    F1_re = Ff_re + Fr_re
    F1_im = Ff_im + Fr_im
    F2_re = a * Ff_re - b * Fr_re
    F2_im = a * Ff_im - b * Fr_im
    zn_re = z22_re * F1_re - z22_im * F1_im - (z12_re * F2_re - z12_im * F2_im)
    zn_im = z22_re * F1_im + z22_im * F1_re - (z12_re * F2_im + z12_im * F2_re)
    tn_re = z11_re * F2_re - z11_im * F2_im - (z12_re * F1_re - z12_im * F1_im)
    tn_im = z11_re * F2_im + z11_im * F2_re - (z12_re * F1_im + z12_im * F1_re)
    zb_re = zn_re * inv_re - zn_im * inv_im
    zb_im = zn_re * inv_im + zn_im * inv_re
    th_re = tn_re * inv_re - tn_im * inv_im
    th_im = tn_re * inv_im + tn_im * inv_re
    yf_re = zb_re + a * th_re                       # body points above the axles and the seat
    yf_im = zb_im + a * th_im
    yr_re = zb_re - b * th_re
    yr_im = zb_im - b * th_im
    ys_re = zb_re + ls * th_re
    ys_im = zb_im + ls * th_im
    t_re = L[_SEAT_RE, i]
    t_im = L[_SEAT_IM, i]
    seat_re = t_re * ys_re - t_im * ys_im
    seat_im = t_re * ys_im + t_im * ys_re
    df_re = Adf_re * yf_re - Adf_im * yf_im + Bdf_re
    df_im = Adf_re * yf_im + Adf_im * yf_re + Bdf_im
    dr_re = Adr_re * yr_re - Adr_im * yr_im + Bdr_re
    dr_im = Adr_re * yr_im + Adr_im * yr_re + Bdr_im
    lf_re = Alf_re * yf_re - Alf_im * yf_im + Blf_re
    lf_im = Alf_re * yf_im + Alf_im * yf_re + Blf_im
    lr_re = Alr_re * yr_re - Alr_im * yr_im + Blr_re
    lr_im = Alr_re * yr_im + Alr_im * yr_re + Blr_im
    return (seat_re * seat_re + seat_im * seat_im, df_re * df_re + df_im * df_im,
            dr_re * dr_re + dr_im * dr_im, lf_re * lf_re + lf_im * lf_im,
            lr_re * lr_re + lr_im * lr_im)


@njit(inline='always', **_JIT)
def _design_mean_squares(kf, cf, kr, cr, L, a, b, ls, Gf_inv, Gr_inv):
    """The weighted sums over the lines for one design."""
    m0 = m1 = m2 = m3 = m4 = 0.0
    for i in range(L.shape[1]):
        w = L[_W, i]
        front = _corner(kf, cf, w, L[_KTF_RE, i], L[_KTF_IM, i], L[_HOPF_RE, i], L[_HOPF_IM, i],
                        1.0, 0.0, Gf_inv)
        rear = _corner(kr, cr, w, L[_KTR_RE, i], L[_KTR_IM, i], L[_HOPR_RE, i], L[_HOPR_IM, i],
                       L[_DELAY_RE, i], L[_DELAY_IM, i], Gr_inv)
        p0, p1, p2, p3, p4 = _powers(L, i, a, b, ls, front, rear)
        m0 += p0 * L[_WEIGHTS, i]
        m1 += p1 * L[_WEIGHTS + 1, i]
        m2 += p2 * L[_WEIGHTS + 2, i]
        m3 += p3 * L[_WEIGHTS + 3, i]
        m4 += p4 * L[_WEIGHTS + 4, i]
    return m0, m1, m2, m3, m4


@njit(**_JIT)
def _mean_squares(kf, cf, kr, cr, L, a, b, ls, Gf_inv, Gr_inv, out):
    for n in range(kf.size):
        m0, m1, m2, m3, m4 = _design_mean_squares(kf[n], cf[n], kr[n], cr[n], L, a, b, ls,
                                                  Gf_inv, Gr_inv)
        out[n, 0] = m0
        out[n, 1] = m1
        out[n, 2] = m2
        out[n, 3] = m3
        out[n, 4] = m4


def mean_squares(v: Vehicle, freq_hz, speed: float, weights, kf, cf, kr, cr) -> np.ndarray:
    """Weighted mean squares (designs..., len(OUTPUTS)) of the outputs for the designs
    (kf, cf, kr, cr: arrays that broadcast; N/m and N s/m), vehicle ``v`` otherwise, at
    ``speed`` (m/s); ``weights`` (len(OUTPUTS), lines) as in :func:`line_constants`."""
    L = line_constants(v, freq_hz, speed, weights)
    designs = _flat_designs(kf, cf, kr, cr)
    out = np.empty((designs[0].size, len(OUTPUTS)))
    a, b, ls = (float(x) for x in (v.cg_to_front_axle, v.cg_to_rear_axle, v.seat_position))
    G_inv = [1.0 / float(x) for x in (v.front_static_load, v.rear_static_load)]
    for lo in range(0, out.shape[0], CHUNK_DESIGNS):
        part = slice(lo, lo + CHUNK_DESIGNS)
        _mean_squares(*(x[part] for x in designs), L, a, b, ls, *G_inv, out[part])
    shape = np.broadcast_shapes(*(np.shape(x) for x in (kf, cf, kr, cr)))
    return out.reshape(shape + (len(OUTPUTS),))


def _flat_designs(*params):
    """The design variables broadcast against each other, as contiguous 1-D float arrays."""
    return [np.ascontiguousarray(x, dtype=float).ravel()
            for x in np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in params))]


def quarter_line_constants(qc: QuarterCar, freq_hz, weights) -> np.ndarray:
    """The quarter car's per-line constants; ``weights`` (len(QUARTER_OUTPUTS), lines)."""
    w = 2 * np.pi * np.asarray(freq_hz, dtype=float)
    kt = qc.tire_stiffness + 1j * w * qc.tire_damping
    hop = kt - w * w * qc.unsprung_mass
    return np.vstack([w, w * w * qc.sprung_mass, kt.real, kt.imag, hop.real, hop.imag,
                      np.asarray(weights, dtype=float)])


@njit(**_JIT)
def _quarter_mean_squares(k, c, L, G_inv, out):
    for n in range(k.size):
        m0 = m1 = m2 = 0.0
        for i in range(L.shape[1]):
            w = L[_Q_W, i]
            (S_re, S_im, P_re, P_im, Ad_re, Ad_im, Bd_re, Bd_im, Al_re, Al_im, Bl_re,
             Bl_im) = _corner(k[n], c[n], w, L[_Q_KT_RE, i], L[_Q_KT_IM, i], L[_Q_HOP_RE, i],
                              L[_Q_HOP_IM, i], 1.0, 0.0, G_inv)
            d_re = S_re - L[_Q_W2M, i]                  # z = P / (S - w^2 m)
            s = 1.0 / (d_re * d_re + S_im * S_im)
            z_re = (P_re * d_re + P_im * S_im) * s
            z_im = (P_im * d_re - P_re * S_im) * s
            df_re = Ad_re * z_re - Ad_im * z_im + Bd_re
            df_im = Ad_re * z_im + Ad_im * z_re + Bd_im
            l_re = Al_re * z_re - Al_im * z_im + Bl_re
            l_im = Al_re * z_im + Al_im * z_re + Bl_im
            w2 = w * w
            m0 += w2 * w2 * (z_re * z_re + z_im * z_im) * L[_Q_WEIGHTS, i]
            m1 += (df_re * df_re + df_im * df_im) * L[_Q_WEIGHTS + 1, i]
            m2 += (l_re * l_re + l_im * l_im) * L[_Q_WEIGHTS + 2, i]
        out[n, 0] = m0
        out[n, 1] = m1
        out[n, 2] = m2


def quarter_mean_squares(qc: QuarterCar, freq_hz, weights, k, c) -> np.ndarray:
    """Weighted mean squares (designs..., len(QUARTER_OUTPUTS)) of the quarter car ``qc`` with
    suspension stiffness k (N/m) and damping c (N s/m) (arrays that broadcast) in place of
    its own; ``weights`` (len(QUARTER_OUTPUTS), lines) as for :func:`mean_squares`."""
    L = quarter_line_constants(qc, freq_hz, weights)
    designs = _flat_designs(k, c)
    out = np.empty((designs[0].size, len(QUARTER_OUTPUTS)))
    G_inv = 1.0 / float(qc.static_load)
    for lo in range(0, out.shape[0], CHUNK_DESIGNS):
        part = slice(lo, lo + CHUNK_DESIGNS)
        _quarter_mean_squares(*(x[part] for x in designs), L, G_inv, out[part])
    return out.reshape(np.broadcast_shapes(np.shape(k), np.shape(c)) + (len(QUARTER_OUTPUTS),))
