"""The compiled loops of :mod:`._fused_metrics` (numba).

One design's weighted mean squares over the frequency lines, per design of a call, for the half car and
the quarter car.

The formulas and the layout of the per-line constants ``L`` are :mod:`._fused_metrics`'s; this
module holds only what numba compiles. :data:`KERNELS` lists the loops for
:mod:`halfcar_model.compiled`: the set-up builds them ahead of time (no numba at run time), else
numba compiles them on first use (cached on disk).
"""

from __future__ import annotations

from typing import Literal, TypedDict

from numba import njit

from ._fused_metrics import (  # the layout of the per-line constants
    _C11_IM,
    _C11_RE,
    _C12_IM,
    _C12_RE,
    _C22_IM,
    _C22_RE,
    _DELAY_IM,
    _DELAY_RE,
    _HOPF_IM,
    _HOPF_RE,
    _HOPR_IM,
    _HOPR_RE,
    _KTF_IM,
    _KTF_RE,
    _KTR_IM,
    _KTR_RE,
    _Q_HOP_IM,
    _Q_HOP_RE,
    _Q_KT_IM,
    _Q_KT_RE,
    _Q_W,
    _Q_W2M,
    _Q_WEIGHTS,
    _SEAT_IM,
    _SEAT_RE,
    _W,
    _WEIGHTS,
)


# reassoc: the sums over lines vectorise; contract: fused multiply-add. error_model='numpy':
# no ZeroDivisionError check, which would keep the divisions (and the loop) scalar. The helpers
# are inlined by numba (inline='always'): as calls, their tuple results keep the loop scalar.
class _JitOptions(TypedDict):
    cache: bool
    nogil: bool
    error_model: Literal['python', 'numpy']
    fastmath: set[str]


_JIT: _JitOptions = dict(cache=True, nogil=True, error_model='numpy', fastmath={'reassoc', 'contract'})


@njit(inline='always', **_JIT)
def _corner(k, c, w, kt_re, kt_im, hop_re, hop_im, q_re, q_im, G_inv):
    """One corner at one line.

    S, the road force F = P q, and the coefficients of deflection = A_d y + B_d and relative load = A_l
    y + B_l in the body point motion y (real pairs).
    """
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
    """Return the weighted sums over the lines for one design."""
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



_F8 = 'f8[::1]'
#: The loops by name, as :mod:`halfcar_model.compiled` loads them: name -> (the numba
#: dispatcher's maker, signature).
KERNELS = {
    'mean_squares': (lambda: _mean_squares,
                     f'void({_F8}, {_F8}, {_F8}, {_F8}, f8[:, ::1], f8, f8, f8, f8, f8, f8[:, ::1])'),
    'quarter_mean_squares': (lambda: _quarter_mean_squares, f'void({_F8}, {_F8}, f8[:, ::1], f8, f8[:, ::1])'),
}
