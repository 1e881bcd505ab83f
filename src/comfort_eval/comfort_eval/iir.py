"""Linear filters of the streaming path in numpy alone: the live evaluation needs no scipy.

``scipy.signal`` takes more than a second of CPU to import (it pulls scipy.stats and
scipy.optimize), which a node would pay before its first evaluation. The streaming filters
are small (a cascade of biquads, a first-order running mean square, an FIR interpolation
kernel) and run on blocks of tens to thousands of samples, so they are computed here:

- :class:`BlockStateSpace`: a recursive filter as a state space (A, B, C, D), a block of N
  samples as sub-blocks of L: with the state x_m at the start of each,
  Y_m = O x_m + T U_m and x_(m+1) = A^L x_m + K U_m (O = [C A^i], T the lower-triangular
  Toeplitz matrix of the impulse response, K = [A^(L-1-j) B], all cached), the sub-blocks'
  start states a group at a time. Matrix products instead of a loop per sample; exact up to
  rounding.
- :class:`SosFilter`: a cascade of biquads section by section, each in the coupled form (its
  powers stay bounded where the poles crowd z = 1); :func:`sosfilt` / :func:`sosfilt_zi` with
  scipy.signal's signatures and state layout; :func:`first_order` (lfilter of one pole) and
  :func:`fir_filter` (an FIR through ``numpy.convolve``) with lfilter's state.

A long block (a whole record: the batch evaluation, bag analysis, the report) goes through
``scipy.signal.sosfilt`` instead, some 7x faster than the sub-block products, where
scipy.signal is already imported (the batch paths import it for their PSDs and resampling) or
the block is long enough to pay for its import (:func:`batch_sosfilt`); the live node's blocks
are far shorter and never import it.

The tests (``test_iir.py``) hold them to scipy.signal within 1e-12 of the output's scale over
random blocks, splits and state carries; where scipy's own rounding is about that large (1 kHz,
Wf's narrow band), to the exact recursion (extended precision) within 3x scipy's error of it.
"""

from __future__ import annotations

import functools
import sys

import numpy as np

#: Longest sub-block: balances the Toeplitz product (L per sample) against the Python step per
#: sub-block (the state recursion).
SUB_BLOCK = 64
#: Sub-blocks per group (the products of a group stay single-threaded in BLAS).
GROUP = 64
#: Shortest block that goes through scipy.signal.sosfilt when scipy.signal is already imported.
BATCH_SAMPLES = 1 << 12
#: Shortest block that imports scipy.signal for it (its import, about a second of CPU, then
#: costs less than the numpy filter's extra time on the block).
IMPORT_SAMPLES = 1 << 24


def batch_sosfilt(n: int):
    """Return ``scipy.signal.sosfilt`` for a block of ``n`` samples where it is the faster, else None.

    See :data:`BATCH_SAMPLES` and :data:`IMPORT_SAMPLES`; None means the numpy filter.
    """
    if n < BATCH_SAMPLES:
        return None
    signal = sys.modules.get('scipy.signal')
    if signal is None and n >= IMPORT_SAMPLES:
        import scipy.signal as signal
    return getattr(signal, 'sosfilt', None)


class BlockStateSpace:
    """A single-input single-output state space applied to blocks.

    x[n+1] = A x[n] + B u[n], y[n] = C x[n] + D u[n] (a single input and output), applied to
    blocks from a given state (real or complex input).

    A block is cut into sub-blocks of L samples (Y_m = O x_m + T U_m), and the sub-blocks into
    groups of G, whose start states follow from the group's start state at once
    (x_m = P^m x_0 + sum_(j<m) P^(m-1-j) W_j, P = A^L, W_j = K U_j): a Python step per G L
    samples, and every matrix product small enough that BLAS runs it on one thread (its threads
    fight for the cores of a loaded machine).
    """

    def __init__(self, A, B, C, D: float, sub_block: int = SUB_BLOCK, group: int = GROUP):
        A = np.atleast_2d(np.asarray(A, dtype=float))
        B = np.asarray(B, dtype=float).reshape(-1)
        C = np.asarray(C, dtype=float).reshape(-1)
        n, L, G = A.shape[0], int(sub_block), int(group)
        powers = np.empty((L + 1, n, n))              # A^0 .. A^L
        powers[0] = np.eye(n)
        for k in range(L):
            powers[k + 1] = A @ powers[k]
        self.order, self.L, self.G = n, L, G
        obs = np.einsum('j,kji->ki', C, powers[:L])                # row i: C A^i
        AkB = powers[:L] @ B                                       # A^k B, k = 0..L-1
        h = np.concatenate(([float(D)], AkB[:L - 1] @ C))          # impulse response h[0..L-1]
        i = np.arange(L)
        lag = i[:, None] - i[None, :]
        T = np.where(lag >= 0, h[np.clip(lag, 0, None)], 0.0)
        K = AkB[::-1].T                                            # column j: A^(L-1-j) B
        # merged, so that a step is few numpy calls: [O T] [x; u] and [A^r K_r] [x; u]
        self._OT = np.hstack((obs, T))                               # (L, n + L)
        self._AK = np.zeros((L + 1, n, n + L))                     # row r: [A^r, A^(r-1-j) B, 0...]
        for r in range(L + 1):
            self._AK[r, :, :n] = powers[r]
            self._AK[r, :, n:n + r] = K[:, L - r:]
        self._OT_t = np.ascontiguousarray(np.vstack((obs.T, T.T)))   # [X U] [O^T; T^T]
        self._K_t = np.ascontiguousarray(K.T)
        # the group level: P^m (m = 0..G-1) and the block-Toeplitz map of the pushes W_j
        P = powers[L]
        Pm = np.empty((G, n, n))
        Pm[0] = np.eye(n)
        for m in range(1, G):
            Pm[m] = P @ Pm[m - 1]
        self._P = P
        T2 = np.zeros((G, n, G, n))
        for m in range(1, G):
            for j in range(m):
                T2[m, :, j, :] = Pm[m - 1 - j]
        # the start states of a group's sub-blocks: [P^m | T2] [x; W]
        self._PT2 = np.hstack((Pm.reshape(G * n, n), T2.reshape(G * n, G * n)))

    def run(self, u: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return the output for the block ``u`` (1-D) from state ``x0``, and the state after it."""
        L, G, n = self.L, self.G, self.order
        N = u.size
        M = N // L
        x = x0
        y = np.empty(N, dtype=np.result_type(u, x0, float))
        for g0 in range(0, M, G):
            Gm = min(G, M - g0)
            U = u[g0 * L:(g0 + Gm) * L].reshape(Gm, L)
            W = U @ self._K_t                                       # (Gm, n): each sub-block's push
            X = (self._PT2[:Gm * n, :(Gm + 1) * n] @ np.concatenate((x, W.reshape(-1)))).reshape(Gm, n)
            y[g0 * L:(g0 + Gm) * L] = (np.hstack((X, U)) @ self._OT_t).reshape(-1)
            x = self._P @ X[-1] + W[-1]
        r = N - M * L
        if r:
            v = np.concatenate((x, u[M * L:]))
            y[M * L:] = self._OT[:r, :n + r] @ v
            x = self._AK[r, :, :n + r] @ v
        return y, x


def _biquad_matrices(section: np.ndarray):
    """Return a well-conditioned state space of one second-order section.

    A well-conditioned state space (A, B, C, D) of one section [b0 b1 b2 a0 a1 a2] and the
    matrix S taking its state to the section's transposed-direct-form-II state (scipy's zi):
    complex poles r e^(+-j theta) in the coupled form A = r [[cos, -sin], [sin, cos]], whose
    powers stay bounded by r^k (the direct form's grow with k where the poles crowd z = 1, and
    the block products would lose digits to them); real poles in the direct form.
    """
    b0, b1, b2, a0, a1, a2 = (float(v) for v in section)
    b0, b1, b2, a1, a2 = b0 / a0, b1 / a0, b2 / a0, a1 / a0, a2 / a0
    beta1, beta2 = b1 - a1 * b0, b2 - a2 * b0          # (beta1 z + beta2) / (z^2 + a1 z + a2)
    A_df = np.array([[-a1, 1.0], [-a2, 0.0]])
    C_df = np.array([1.0, 0.0])
    sigma, omega2 = -0.5 * a1, a2 - 0.25 * a1 * a1
    if omega2 <= 0.0:
        return A_df, np.array([beta1, beta2]), C_df, b0, np.eye(2)
    omega = omega2 ** 0.5
    A = np.array([[sigma, -omega], [omega, sigma]])
    C = np.array([beta1, (beta2 + beta1 * sigma) / omega])
    scale = max(float(np.hypot(*C)), 1e-300) ** 0.5
    B, C = np.array([scale, 0.0]), C / scale
    # equal outputs from equal states: [C; C A] w = [C_df; C_df A_df] z
    S = np.linalg.solve(np.vstack((C_df, C_df @ A_df)), np.vstack((C, C @ A)))
    return A, B, C, b0, S


@functools.lru_cache(maxsize=64)
def _sections(sos_key: bytes, n: int) -> tuple[tuple[BlockStateSpace, np.ndarray, np.ndarray], ...]:
    """Each section's state space, and the matrices from its state to its zi and back."""
    sos = np.frombuffer(sos_key, dtype=float).reshape(n, 6)
    out = []
    for section in sos:
        A, B, C, D, S = _biquad_matrices(section)
        out.append((BlockStateSpace(A, B, C, D), S, np.linalg.inv(S)))
    return tuple(out)


class SosFilter:
    """A cascade of second-order sections filtering consecutive blocks of one signal.

    A cascade of second-order sections (scipy's layout, [b0 b1 b2 a0 a1 a2] rows) filtering
    consecutive blocks of one signal: section by section over the whole block (as
    scipy.signal.sosfilt), each in the coordinates of :func:`_biquad_matrices`, its state kept
    there (converting to the direct form's zi at every block would cost digits where the poles
    crowd z = 1).

    ``start(x0)``: the state of ``x0`` held since t = -inf (as ``sosfilt_zi(sos) * x0``),
    ``process(x)``: the output of the next block; ``zi``: the state as scipy's zi.

    After ``start(x0)`` the filter runs on x - x0 from rest and adds x0 times the DC gain: the
    same in exact arithmetic, and more precise than carrying the offset (gravity) in the state,
    whose steady state is ill-conditioned where the poles crowd z = 1 (a 0.4 Hz high-pass at
    1 kHz; scipy's sosfilt_zi loses digits to it).
    """

    def __init__(self, sos):
        self.sos = np.array(sos, dtype=float)
        if self.sos.ndim != 2 or self.sos.shape[1] != 6:
            raise ValueError(f'second-order sections are an (n, 6) array, got shape {self.sos.shape}')
        # the matrices are shared by every filter of these sections (not state): looked up by key
        self._key = (np.ascontiguousarray(self.sos).tobytes(), self.sos.shape[0])
        self.n_sections = self.sos.shape[0]
        self._states = [np.zeros(2) for _ in range(self.n_sections)]
        self._offset = 0.0
        b, a = self.sos[:, :3].sum(axis=1), self.sos[:, 3:].sum(axis=1)
        self._dc_gain = float(np.prod(b / a))

    def start(self, x0: float):
        """Start at rest at the level ``x0`` (the state of a signal constant at x0 before)."""
        self._states = [np.zeros(2) for _ in range(self.n_sections)]
        self._offset = float(x0)

    def set_zi(self, zi):
        """Set the state from scipy's ``zi`` (n_sections, 2)."""
        zi = np.asarray(zi, dtype=float)
        if zi.shape != (self.n_sections, 2):
            raise ValueError(f'the state of {self.n_sections} sections has shape ({self.n_sections}, 2), '
                             f'got {zi.shape}')
        self._states = [from_zi @ z for (_, _, from_zi), z in zip(_sections(*self._key), zi)]
        self._offset = 0.0

    @property
    def zi(self) -> np.ndarray:
        """The state as scipy's ``zi`` (n_sections, 2)."""
        z = np.array([to_zi @ w for (_, to_zi, _), w in zip(_sections(*self._key), self._states)])
        return z + sosfilt_zi(self.sos) * self._offset if self._offset else z

    def process(self, x) -> np.ndarray:
        """Filter the next block, carrying the state on."""
        y = np.asarray(x, dtype=float).reshape(-1)
        if self._offset:
            y = y - self._offset
        sections = _sections(*self._key)
        batch = batch_sosfilt(y.size)
        if batch is not None:                          # the same recursion, compiled
            zi = np.array([to_zi @ w for (_, to_zi, _), w in zip(sections, self._states)])
            y, zf = batch(self.sos, y, zi=zi)
            self._states = [from_zi @ z for (_, _, from_zi), z in zip(sections, zf)]
        else:
            for k, (system, _, _) in enumerate(sections):
                y, self._states[k] = system.run(y, self._states[k])
        if self._offset and self._dc_gain:
            y = y + self._offset * self._dc_gain
        return y


def sosfilt(sos, x, zi) -> tuple[np.ndarray, np.ndarray]:
    """Filter like ``scipy.signal.sosfilt`` with ``zi`` for a 1-D signal.

    As ``scipy.signal.sosfilt(sos, x, zi=zi)`` for a 1-D ``x``: the output and the final
    state, ``zi`` of shape (n_sections, 2).
    """
    f = SosFilter(sos)
    f.set_zi(zi)
    return f.process(x), f.zi


def lfilter_zi(b, a) -> np.ndarray:
    """As ``scipy.signal.lfilter_zi``: the state of a unit step held since t = -inf."""
    b, a = np.atleast_1d(np.asarray(b, dtype=float)), np.atleast_1d(np.asarray(a, dtype=float))
    n = max(b.size, a.size)
    b = np.pad(b, (0, n - b.size)) / a[0]
    a = np.pad(a, (0, n - a.size)) / a[0]
    if n == 1:
        return np.empty(0)
    companion = np.zeros((n - 1, n - 1))
    companion[0] = -a[1:]
    companion[1:, :-1] += np.eye(n - 2)
    return np.linalg.solve(np.eye(n - 1) - companion.T, b[1:] - a[1:] * b[0])


def sosfilt_zi(sos) -> np.ndarray:
    """As ``scipy.signal.sosfilt_zi``: the sections' states of a unit step held since -inf."""
    sos = np.asarray(sos, dtype=float)
    zi = np.empty((sos.shape[0], 2))
    scale = 1.0
    for k, section in enumerate(sos):
        b, a = section[:3], section[3:]
        zi[k] = scale * lfilter_zi(b, a)
        scale *= b.sum() / a.sum()
    return zi


@functools.lru_cache(maxsize=64)
def _first_order(beta: float, gain: float) -> BlockStateSpace:
    # y[n] = gain u[n] + beta y[n-1]: state z = beta y[n-1] (lfilter's zi)
    return BlockStateSpace([[beta]], [beta * gain], [1.0], gain)


def first_order(gain: float, beta: float, x, zi):
    """Filter like ``scipy.signal.lfilter`` with a first-order low-pass.

    As ``scipy.signal.lfilter([gain], [1, -beta], x, zi=[zi])``: y[n] = gain x[n] + beta y[n-1]
    with z = beta y[-1]; returns (y, the final state).
    """
    x = np.asarray(x).reshape(-1)
    y, z = _first_order(float(beta), float(gain)).run(x, np.asarray(zi).reshape(1))
    return y, z


def fir_filter(taps: np.ndarray, x: np.ndarray, zi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """As ``scipy.signal.lfilter(taps, [1.0], x, zi=zi)`` (1-D; ``zi`` of len(taps) - 1).

    The full convolution with the state added to its first outputs; the outputs past the block are the
    state after it.
    """
    n = x.size
    if not n:
        return np.empty(0), zi.copy()
    full = np.convolve(x, taps)
    full[:zi.size] += zi
    return full[:n], full[n:n + zi.size].copy()
