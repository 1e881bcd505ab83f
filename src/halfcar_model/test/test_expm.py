"""The discretisation's matrix exponential (numpy, halfcar_model.simulate.expm) against
scipy.linalg.expm and closed forms."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from halfcar_model.simulate import discretize_foh, expm
from halfcar_model.state_space import state_space
from halfcar_model.vehicle import load_vehicle


def rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize('fs', [10.0, 50.0, 200.0, 1000.0, 5000.0])
def test_the_vehicles_foh_block_equals_scipy(fs):
    """The first-order-hold block of the default vehicle at rates from 10 Hz (1-norm ~400:
    squarings) to 5 kHz (a low-degree approximant): within 1e-12 of scipy's."""
    ss = state_space(load_vehicle())
    n, m = ss.B.shape
    blk = np.zeros((n + 2 * m, n + 2 * m))
    blk[:n, :n] = ss.A / fs
    blk[:n, n:n + m] = ss.B / fs
    blk[n:n + m, n + m:] = np.eye(m)
    assert rel(expm(blk), scipy.linalg.expm(blk)) < 1e-12
    E = scipy.linalg.expm(blk)
    for mine, ref in zip(discretize_foh(ss.A, ss.B, 1.0 / fs), (E[:n, :n], E[:n, n:n + m], E[:n, n + m:])):
        assert rel(mine, ref) < 1e-12


def test_random_matrices_over_every_approximant_equal_scipy():
    """Norms from 1e-4 to ~200 (every Pade degree, up to eight squarings)."""
    rng = np.random.default_rng(0)
    for scale in np.geomspace(1e-4, 25, 40):
        M = scale * rng.normal(size=(8, 8))
        assert rel(expm(M), scipy.linalg.expm(M)) < 1e-12


@pytest.mark.parametrize('w', [0.01, 1.0, 30.0])
def test_closed_forms(w):
    """A rotation generator (exp = the rotation), a nilpotent block (exp = I + N), a diagonal."""
    R = expm(np.array([[0.0, -w], [w, 0.0]]))
    assert np.max(np.abs(R - [[np.cos(w), -np.sin(w)], [np.sin(w), np.cos(w)]])) < 1e-13 * max(1.0, w)
    N = np.array([[0.0, w, 0.0], [0.0, 0.0, w], [0.0, 0.0, 0.0]])
    assert rel(expm(N), np.eye(3) + N + N @ N / 2) < 1e-14
    d = np.array([-w, 0.5, w / 3])
    assert rel(expm(np.diag(d)), np.diag(np.exp(d))) < 1e-13
