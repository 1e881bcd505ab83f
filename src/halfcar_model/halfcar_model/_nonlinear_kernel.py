"""The nonlinear half-car's time-domain kernel: one numba function over a block of road samples.

It is one function on purpose: numba increments and decrements the reference count of every
array handed to a helper function at each call, which in a per-sample loop costs more than the
arithmetic. So the kernel is a single loop with a small state machine per sample (the stages
below), and the element laws are written once, at the one place where the forces are
evaluated. The method, the conventions and its accuracy are in :mod:`halfcar_model.nonlinear`,
which packs the parameters and owns the state this kernel advances.
"""

from __future__ import annotations

import numba
import numpy as np

# per-axle parameter vector
(_K, _C, _KT, _CT, _G, _S0, _LIFT, _SB, _KB, _PB, _SR, _KR, _PR, _DMODE, _CB, _CR,
 _SMODE, _DN, _SN) = range(19)
_NPAR = 19
# tables per axle: rows of tab[a]
_DV, _DF, _SD, _SF = range(4)
_TOL = 1e-12          # Newton: converged when the force change is below _TOL * static load
_MAXIT = 30
# stages of a sample
_START, _LINEAR_END, _STEP_INIT, _NEWTON = range(4)


@numba.njit(cache=True)
def _ride(u, fs, x, carry, fresh, steps, wmat, n_sub, n_micro, P, Q, R, Cx, Dx, Ex, H,
          tire_axle, tire_div, shift, tol, par, tab, y, xs, ev, counters):
    """Advance over the inputs u (N, 2).

    Outputs y (N, n_out), physical states xs (N, nx) or an empty array, events ev (N, 12) or empty.

    x (nx): model state at the last sample; carry = [u_last (2), element coordinates there (8),
    road slope of the last interval (2)]: both updated in place. steps[level] = [Phi | Gamma0 |
    Gamma1 | Gamma_g0 - Gamma_g1 | Gamma_g1] and wmat[level] = P Gamma_g1 for level 0 (the
    sample interval), 1 (sub-step), 2 (micro-step). counters += [active samples, refined
    sub-steps, Newton iterations, steps whose Newton iteration did not converge].
    """
    n, nx, n_out = u.shape[0], x.size, y.shape[1]
    c_g0, c_g1, c_gd, c_gg = nx, nx + 2, nx + 4, nx + 8
    want_x, want_ev = xs.shape[0] > 0, ev.shape[0] > 0
    u_prev = carry[0:2].copy()
    e = carry[2:10].copy()              # element coordinates at the current state
    ud_prev = carry[10:12].copy()
    u1, du, ud = np.empty(2), np.zeros(2), np.zeros(2)
    w0, dw = np.empty(2), np.empty(2)
    ee = np.empty(8)                    # where the forces are evaluated
    ff, d1, d2, cc = np.empty(4), np.empty(4), np.empty(4), np.empty(4)
    info = np.empty(8)            # per axle: suspension force, stop force, load, dynamic load
    g = np.zeros(4)                     # corrections at the current state (for the outputs)
    gi = np.empty(4)                    # Newton iterate
    rr, J = np.empty(4), np.empty((4, 4))
    xl, xb, eb = np.empty(nx), np.empty(nx), np.empty(8)
    g_step, c_step = np.empty(4), np.empty(4)      # corrections and codes at a step's start
    for k in range(n):
        u1[0], u1[1] = u[k, 0], u[k, 1]
        first = fresh and k == 0
        for i in range(2):
            du[i] = 0.0 if first else u1[i] - u_prev[i]
            ud[i] = du[i] * fs
        if first:
            # the first sample of a ride is the initial state itself (road slope counted 0)
            for i in range(8):
                s = Q[i, 0] * u1[0] + Q[i, 1] * u1[1]
                for j in range(nx):
                    s += P[i, j] * x[j]
                e[i] = s
        else:
            # element coordinates at the interval's start, with this interval's road slope
            for i in range(8):
                e[i] += R[i, 0] * (ud[0] - ud_prev[0]) + R[i, 1] * (ud[1] - ud_prev[1])
        for i in range(8):
            ee[i] = e[i]
        stage = _START
        level, j_sub, m_micro, it = 1, 0, 0, 0
        while True:
            # ---- the element laws at ee: corrections ff, their derivatives, regime codes ----
            quiet = True
            for a in range(2):
                delta, rate = ee[4 * a], ee[4 * a + 1]
                k_lin, c_lin = par[a, _K], par[a, _C]
                if par[a, _SMODE] == 1.0:
                    nt, jj = int(par[a, _SN]), 0
                    while jj < nt - 2 and delta >= tab[a, _SD, jj + 1]:
                        jj += 1
                    ks = (tab[a, _SF, jj + 1] - tab[a, _SF, jj]) \
                        / (tab[a, _SD, jj + 1] - tab[a, _SD, jj])
                    fsp = tab[a, _SF, jj] + ks * (delta - tab[a, _SD, jj])
                    code = float(jj)
                else:
                    ks, fsp, code = k_lin, k_lin * delta, 0.0
                mode = par[a, _DMODE]
                if mode == 2.0:
                    nt, jj = int(par[a, _DN]), 0
                    while jj < nt - 2 and rate >= tab[a, _DV, jj + 1]:
                        jj += 1
                    cd = (tab[a, _DF, jj + 1] - tab[a, _DF, jj]) \
                        / (tab[a, _DV, jj + 1] - tab[a, _DV, jj])
                    fd = tab[a, _DF, jj] + cd * (rate - tab[a, _DV, jj])
                    code += 64.0 * jj
                elif mode == 1.0:
                    if rate < 0.0:
                        cd = par[a, _CB]
                    else:
                        cd = par[a, _CR]
                        code += 64.0
                    fd = cd * rate
                else:
                    cd, fd = c_lin, c_lin * rate
                stop, kst = 0.0, 0.0
                pen = -delta - par[a, _SB]
                if pen > 0.0:
                    stop -= (par[a, _KB] + par[a, _PB] * pen) * pen
                    kst += par[a, _KB] + 2.0 * par[a, _PB] * pen
                    code += 4096.0
                pen = delta - par[a, _SR]
                if pen > 0.0:
                    stop += (par[a, _KR] + par[a, _PR] * pen) * pen
                    kst += par[a, _KR] + 2.0 * par[a, _PR] * pen
                    code += 8192.0
                f_susp = fsp + fd + stop
                i = 2 * a
                ff[i] = f_susp - (k_lin * delta + c_lin * rate)
                d1[i], d2[i], cc[i] = ks + kst - k_lin, cd - c_lin, code
                info[4 * a], info[4 * a + 1] = f_susp, stop
                # tyre: comp = road - unsprung, its rate
                comp, crate = ee[4 * a + 2], ee[4 * a + 3]
                lin = par[a, _KT] * comp + par[a, _CT] * crate
                load = par[a, _G] + lin
                if par[a, _LIFT] == 0.0 or (par[a, _S0] + comp > 0.0 and load > 0.0):
                    ff[i + 1], d1[i + 1], d2[i + 1], cc[i + 1] = 0.0, 0.0, 0.0, 0.0
                    info[4 * a + 2], info[4 * a + 3] = load, lin
                else:
                    ff[i + 1], d1[i + 1], cc[i + 1] = -load, -par[a, _KT], 1.0
                    d2[i + 1] = -par[a, _CT]
                    info[4 * a + 2], info[4 * a + 3] = 0.0, -par[a, _G]
                quiet = quiet and ff[i] == 0.0 and ff[i + 1] == 0.0
            # ---- what the evaluation was for ----
            if stage == _START:
                if first:
                    break
                for i in range(4):
                    g_step[i], c_step[i] = ff[i], cc[i]
                if quiet:
                    # the linear step over the interval, kept if nothing engages at its end either
                    for i in range(nx):
                        s = steps[0, i, c_g0] * u_prev[0] + steps[0, i, c_g0 + 1] * u_prev[1] \
                            + steps[0, i, c_g1] * du[0] + steps[0, i, c_g1 + 1] * du[1]
                        for j in range(nx):
                            s += steps[0, i, j] * x[j]
                        xl[i] = s
                    for i in range(8):
                        s = Q[i, 0] * u1[0] + Q[i, 1] * u1[1] + R[i, 0] * ud[0] + R[i, 1] * ud[1]
                        for j in range(nx):
                            s += P[i, j] * xl[j]
                        ee[i] = s
                    stage = _LINEAR_END
                    continue
                stage = _STEP_INIT
            elif stage == _LINEAR_END:
                if quiet:
                    for i in range(nx):
                        x[i] = xl[i]
                    for i in range(8):
                        e[i] = ee[i]
                    for i in range(4):
                        g[i] = 0.0
                    break
                stage = _STEP_INIT
            elif stage == _NEWTON:
                worst = 0.0
                for i in range(4):
                    rr[i] = ff[i] - gi[i]
                    worst = max(worst, abs(rr[i]))
                if worst > tol and it < _MAXIT:
                    # Newton on r(g) = F(eb + W g) - g: J = I - dF/de W
                    it += 1
                    for i in range(4):
                        for m in range(4):
                            J[i, m] = (1.0 if i == m else 0.0) - d1[i] * wmat[level, 2 * i, m] \
                                - d2[i] * wmat[level, 2 * i + 1, m]
                    for col in range(4):
                        piv = col
                        for row in range(col + 1, 4):
                            if abs(J[row, col]) > abs(J[piv, col]):
                                piv = row
                        if piv != col:
                            for m in range(4):
                                J[col, m], J[piv, m] = J[piv, m], J[col, m]
                            rr[col], rr[piv] = rr[piv], rr[col]
                        for row in range(col + 1, 4):
                            factor = J[row, col] / J[col, col]
                            for m in range(col, 4):
                                J[row, m] -= factor * J[col, m]
                            rr[row] -= factor * rr[col]
                    for col in range(3, -1, -1):
                        s = rr[col]
                        for m in range(col + 1, 4):
                            s -= J[col, m] * rr[m]
                        rr[col] = s / J[col, col]
                    for i in range(4):
                        gi[i] += rr[i]
                    for i in range(8):
                        ee[i] = eb[i] + wmat[level, i, 0] * gi[0] + wmat[level, i, 1] * gi[1] \
                            + wmat[level, i, 2] * gi[2] + wmat[level, i, 3] * gi[3]
                    continue
                # the step's end: x = xb + Gamma_g1 g; the forces there are ff (within tol of gi)
                counters[2] += it
                if worst > tol:
                    counters[3] += 1
                kink = False
                for i in range(4):
                    # stiffness kinks: tyre contact, stops, spring table segment (a change of the
                    # damper segment alone is a damping kink, whose error is small anyway)
                    if i % 2 == 1:
                        kink = kink or cc[i] != c_step[i]
                    else:
                        kink = kink or (cc[i] - 64.0 * ((cc[i] // 64.0) % 64.0)
                                        != c_step[i] - 64.0 * ((c_step[i] // 64.0) % 64.0))
                if level == 1 and kink and n_micro > 1:
                    # a regime change inside this sub-step: redo it in micro-steps (x, g_step
                    # and c_step still hold its start)
                    counters[1] += 1
                    level, m_micro = 2, 0
                else:
                    for i in range(nx):
                        s = xb[i]
                        for j in range(4):
                            s += steps[level, i, c_gg + j] * gi[j]
                        x[i] = s
                    for i in range(8):
                        e[i] = ee[i]
                    for i in range(4):
                        g[i] = ff[i]
                        g_step[i], c_step[i] = ff[i], cc[i]
                    if level == 2:
                        m_micro += 1
                        if m_micro == n_micro:
                            level, j_sub = 1, j_sub + 1
                    else:
                        j_sub += 1
                    if j_sub == n_sub:
                        break
                stage = _STEP_INIT
            if stage == _STEP_INIT:
                if level == 1 and j_sub == 0 and m_micro == 0:
                    counters[0] += 1
                # the road over this (sub- or micro-) step, and the predictor xb, eb
                if level == 1:
                    frac, width = j_sub / n_sub, 1.0 / n_sub
                else:
                    frac = (j_sub * n_micro + m_micro) / (n_sub * n_micro)
                    width = 1.0 / (n_sub * n_micro)
                for i in range(2):
                    w0[i], dw[i] = u_prev[i] + du[i] * frac, du[i] * width
                for i in range(nx):
                    s = steps[level, i, c_g0] * w0[0] + steps[level, i, c_g0 + 1] * w0[1] \
                        + steps[level, i, c_g1] * dw[0] + steps[level, i, c_g1 + 1] * dw[1]
                    for j in range(nx):
                        s += steps[level, i, j] * x[j]
                    for j in range(4):
                        s += steps[level, i, c_gd + j] * g_step[j]
                    xb[i] = s
                for i in range(8):
                    s = Q[i, 0] * (w0[0] + dw[0]) + Q[i, 1] * (w0[1] + dw[1]) + R[i, 0] * ud[0] \
                        + R[i, 1] * ud[1]
                    for j in range(nx):
                        s += P[i, j] * xb[j]
                    eb[i] = s
                for i in range(4):
                    gi[i] = g_step[i]
                for i in range(8):
                    ee[i] = eb[i] + wmat[level, i, 0] * gi[0] + wmat[level, i, 1] * gi[1] \
                        + wmat[level, i, 2] * gi[2] + wmat[level, i, 3] * gi[3]
                it = 0
                stage = _NEWTON
        if first:
            for i in range(4):
                g[i] = ff[i]
        for i in range(2):
            u_prev[i] = u1[i]
            ud_prev[i] = ud[i]
        # ---- outputs: the linear ones plus the corrections; tyre rows from the actual load ----
        for o in range(n_out):
            a = tire_axle[o]
            if a >= 0:
                y[k, o] = info[4 * a + 3] / tire_div[o]
                continue
            s = Dx[o, 0] * u1[0] + Dx[o, 1] * u1[1] + Ex[o, 0] * ud[0] + Ex[o, 1] * ud[1]
            for j in range(nx):
                s += Cx[o, j] * x[j]
            for j in range(4):
                s += H[o, j] * g[j]
            y[k, o] = s
        if want_x:
            for i in range(nx):
                xs[k, i] = x[i] + shift[i, 0] * u1[0] + shift[i, 1] * u1[1]
        if want_ev:
            for a in range(2):
                load, stop = info[4 * a + 2], info[4 * a + 1]
                ev[k, 6 * a] = load
                ev[k, 6 * a + 1] = stop
                ev[k, 6 * a + 2] = info[4 * a]
                ev[k, 6 * a + 3] = 1.0 if load > 0.0 else 0.0
                ev[k, 6 * a + 4] = 1.0 if stop < 0.0 else 0.0
                ev[k, 6 * a + 5] = 1.0 if stop > 0.0 else 0.0
    carry[0:2] = u_prev
    carry[2:10] = e
    carry[10:12] = ud_prev
