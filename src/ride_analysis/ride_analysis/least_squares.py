"""The least squares the identifications share.

Levenberg-Marquardt with bounds, the sandwich covariance of Hann-windowed lines, 95 % intervals of
log-fitted parameters, and the warning for parameters the channels cannot tell apart.
"""

from __future__ import annotations

import math

import numpy as np

#: Forward-difference step of a log parameter.
LOG_STEP = 1e-6
#: Correlation of adjacent (1, 2 apart) lines of a Hann-windowed DFT of white noise.
HANN_LINE_CORRELATION = (-2.0 / 3.0, 1.0 / 6.0)
#: The two-sided 95 % quantile of the standard normal distribution.
Z_95 = 1.959963984540054


def levenberg_marquardt(
    residuals, jacobian, x0, bounds, max_iterations: int = 60, tolerance: float = 1e-9
):
    """Minimise ``|r(x)|^2`` by Levenberg-Marquardt with x clipped to ``bounds``.

    ``residuals(x) -> r``, ``jacobian(x) -> (r, J)``; ``bounds`` are (low, high) arrays. Stops when
    a step is below ``tolerance`` or the linearised model promises less than 1e-12 of the cost.
    Returns (x, r, J, iterations).
    """
    x = np.clip(np.asarray(x0, dtype=float), *bounds)
    r, J = jacobian(x)
    cost = float(r @ r)
    lam = 1e-4
    iterations = 0
    for iterations in range(1, max_iterations + 1):
        A = J.T @ J
        g = J.T @ r
        d = np.maximum(np.diag(A), 1e-300)
        improved = converged = False
        for _ in range(16):
            step = np.clip(x - np.linalg.solve(A + lam * np.diag(d), g), *bounds) - x
            promised = -(2.0 * g @ step + step @ A @ step)
            if np.max(np.abs(step)) < tolerance or promised <= 1e-12 * cost:
                converged = True
                break
            r_trial = residuals(x + step)
            c_trial = float(r_trial @ r_trial)
            if c_trial < cost:
                improved = True
                break
            lam *= 10.0
        if converged or not improved:
            break
        x, lam = x + step, max(lam / 10.0, 1e-12)
        if np.max(np.abs(step)) < 1e3 * tolerance:  # converged: keep the last Jacobian
            r = r_trial
            break
        r, J = jacobian(x)
        cost = float(r @ r)
    return x, r, J, iterations


def sandwich_covariance(J, blocks, s2: float) -> np.ndarray:
    """Return the sandwich covariance ``s2 A^-1 B A^-1``.

    A = J'J and B = J' C J, C the line correlation of a Hann window within each block (``blocks``:
    (start, length) of consecutive lines in J's rows).
    """
    A = J.T @ J
    B = A.copy()
    for start, length in blocks:
        Jb = J[start : start + length]
        for lag, rho in enumerate(HANN_LINE_CORRELATION, start=1):
            if length > lag:
                cross = Jb[:-lag].T @ Jb[lag:]
                B += rho * (cross + cross.T)
    Ainv = np.linalg.pinv(A)
    return s2 * Ainv @ B @ Ainv


def intervals(names, estimate, covariance) -> tuple[dict, dict]:
    """Return the 95 % intervals of the log-fitted ``names`` and their log standard deviations."""
    sd = np.sqrt(np.maximum(np.diag(covariance)[: len(names)], 0.0))
    interval = {
        n: [float(estimate[n] * math.exp(-Z_95 * s)), float(estimate[n] * math.exp(Z_95 * s))]
        for n, s in zip(names, sd)
    }
    return interval, {n: float(s) for n, s in zip(names, sd)}


def correlation_warnings(names, covariance) -> list[str]:
    """Return a warning for each pair of ``names`` whose estimates correlate beyond 0.99."""
    p = len(names)
    c = covariance[:p, :p]
    sd = np.sqrt(np.maximum(np.diag(c), 1e-300))
    rho = c / np.outer(sd, sd)
    out = []
    for i in range(p):
        for j in range(i + 1, p):
            if abs(rho[i, j]) > 0.99:
                out.append(
                    f'{names[i]} and {names[j]} can hardly be told apart from these channels '
                    f'(correlation {rho[i, j]:+.3f}): fix one of them'
                )
    return out
