"""The streaming path's filters in numpy (comfort_eval.iir) against scipy.signal, the
independent reference, and against the textbook recursion in extended precision where scipy's
own rounding is the larger (a 9.81 m/s^2 offset through a high-pass whose poles crowd z = 1)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from comfort_eval import iir
from comfort_eval.weighting import WEIGHTINGS, weighting_sos

RATES = (100.0, 200.0, 400.0, 500.0, 1000.0)


def designs():
    for name in WEIGHTINGS:
        for fs in RATES:
            if name == 'Wf' and fs > 200.0:
                continue                       # Wf's 0.1-0.5 Hz band: designed at low rates only
            yield name, fs


def split(x, rng):
    """``x`` in random blocks of 1 to 3000 samples (some empty)."""
    cuts = np.sort(rng.integers(0, x.size + 1, size=max(2, x.size // 700)))
    return np.split(x, cuts)


def exact_sosfilt(sos, x):
    """The transposed direct form II from rest, sample by sample, in np.longdouble."""
    sos = sos.astype(np.longdouble)
    y = x.astype(np.longdouble)
    for b0, b1, b2, _, a1, a2 in sos:
        out = np.empty_like(y)
        z0 = z1 = np.longdouble(0)
        for n, u in enumerate(y):
            v = b0 * u + z0
            z0, z1 = b1 * u - a1 * v + z1, b2 * u - a2 * v
            out[n] = v
        y = out
    return y


def rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a, dtype=complex) - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize('name,fs', list(designs()))
def test_the_weighting_cascade_streamed_equals_scipy(name, fs):
    """Vibration in random blocks, the state carried from block to block: equal to one
    scipy.signal.sosfilt call within 1e-12 of the output's scale. Where scipy's own rounding is
    about that (poles crowding z = 1: 1 kHz; Wf's narrow band), both are held to the exact
    recursion instead: ours within 3x scipy's error of it."""
    rng = np.random.default_rng(int(fs) + len(name))
    sos = weighting_sos(name, fs)
    x = rng.normal(size=3000)
    f = iir.SosFilter(sos)
    y = np.concatenate([f.process(b) for b in split(x, rng)])
    ref, zf = scipy.signal.sosfilt(sos, x, zi=np.zeros((sos.shape[0], 2)))
    assert np.max(np.abs(f.zi - zf)) < 1e-9 * np.max(np.abs(zf))
    if rel(y, ref) >= 1e-12:
        exact = exact_sosfilt(sos, x).astype(float)
        assert rel(y, exact) < 3 * rel(ref, exact)


@pytest.mark.parametrize('name,fs', [('Wk', 200.0), ('Wd', 400.0), ('Wk', 1000.0), ('Wd', 1000.0)])
def test_a_signal_on_gravity_is_filtered_from_its_steady_state(name, fs):
    """start(x0): the state of x0 held since -inf, as sosfilt_zi * x0 (scipy's start), from the
    first sample of a record on 9.81 m/s^2: against the exact recursion of x - x0 from rest
    (the same in exact arithmetic; the weighting's DC gain is exactly 0) within 1e-12 or 3x
    scipy's own error (1 kHz: both about 1e-11 of the output), and within 1e-12 of scipy where
    scipy's own error is below 1e-13."""
    rng = np.random.default_rng(7)
    sos = weighting_sos(name, fs)
    x = 9.80665 + 0.5 * rng.normal(size=3000)
    f = iir.SosFilter(sos)
    f.start(x[0])
    y = np.concatenate([f.process(b) for b in split(x, rng)])
    exact = exact_sosfilt(sos, x - x[0]).astype(float)
    ref, _ = scipy.signal.sosfilt(sos, x, zi=scipy.signal.sosfilt_zi(sos) * x[0])
    assert rel(y, exact) < max(3 * rel(ref, exact), 1e-12)
    if rel(ref, exact) < 1e-13:
        assert rel(y, ref) < 1e-12


@pytest.mark.parametrize('name,fs', [('Wk', 200.0), ('Wd', 100.0), ('Wf', 100.0)])
def test_sosfilt_and_its_zi_are_scipys(name, fs):
    """The function form, scipy's zi handed back and forth (each call converts it: a few digits
    more at high rates, which the streaming filter, keeping its own state, does not pay)."""
    rng = np.random.default_rng(3)
    sos = weighting_sos(name, fs)
    assert np.max(np.abs(iir.sosfilt_zi(sos) - scipy.signal.sosfilt_zi(sos))) < 1e-10
    x = rng.normal(size=5000)
    zi = 0.1 * rng.normal(size=(sos.shape[0], 2))
    z_mine, z_ref, ys, refs = zi, zi, [], []
    for block in split(x, rng):                # the state handed back and forth, as scipy's zi
        y, z_mine = iir.sosfilt(sos, block, z_mine)
        r, z_ref = scipy.signal.sosfilt(sos, block, zi=z_ref)
        ys.append(y)
        refs.append(r)
    assert rel(np.concatenate(ys), np.concatenate(refs)) < 1e-12


@pytest.mark.parametrize('fs', [100.0, 200.0, 1000.0])
@pytest.mark.parametrize('complex_input', [False, True])
def test_first_order_equals_lfilter(fs, complex_input):
    """The exponential running mean square's and the stamp phase's first-order recursion, over
    a long block (the grouped path) and random splits."""
    rng = np.random.default_rng(int(fs))
    beta = np.exp(-1.0 / fs)
    x = rng.random(70000) + (1j * rng.normal(size=70000) if complex_input else 0.0)
    z0 = beta * (0.3 + (0.2j if complex_input else 0.0))
    ref, zf = scipy.signal.lfilter([1.0 - beta], [1.0, -beta], x, zi=[z0])
    y, z = iir.first_order(1.0 - beta, beta, x, z0)
    assert rel(y, ref) < 1e-12 and abs(z[0] - zf[0]) < 1e-12 * abs(zf[0])
    ys, z = [], z0
    for block in split(x[:9000], rng):
        y, z = iir.first_order(1.0 - beta, beta, block, z)
        ys.append(y)
    assert rel(np.concatenate(ys), ref[:9000]) < 1e-12


def test_fir_filter_equals_lfilter():
    """The interpolation kernel's FIR with its state, blocks shorter and longer than the taps."""
    rng = np.random.default_rng(5)
    taps = rng.normal(size=129)
    x = rng.normal(size=4000)
    zi = rng.normal(size=128)
    ref, zf = scipy.signal.lfilter(taps, [1.0], x, zi=zi)
    ys, z = [], zi
    for block in np.split(x, [1, 3, 60, 200, 1500, 1510]):
        y, z = iir.fir_filter(taps, block, z)
        ys.append(y)
    assert rel(np.concatenate(ys), ref) < 1e-12
    assert np.max(np.abs(z - zf)) < 1e-12 * np.max(np.abs(zf))


@pytest.mark.parametrize('name,fs', [('Wk', 200.0), ('Wd', 400.0), ('We', 500.0), ('Wk', 1000.0)])
def test_a_long_block_through_scipy_equals_the_numpy_filter(name, fs, monkeypatch):
    """A whole record (the batch path: scipy.signal.sosfilt, scipy.signal imported here) on
    gravity, then a second long block and a short one from the carried state: equal to the
    numpy filter's sub-block products (BATCH_SAMPLES out of reach) within 1e-12 of the output's
    scale, or, where both round more than that (poles crowding z = 1), as close to the exact
    recursion as the numpy filter within 3x."""
    rng = np.random.default_rng(11)
    sos = weighting_sos(name, fs)
    x = 9.80665 + rng.normal(size=3 * iir.BATCH_SAMPLES)
    blocks = np.split(x, [2 * iir.BATCH_SAMPLES - 1, 3 * iir.BATCH_SAMPLES - 5])
    assert iir.batch_sosfilt(blocks[0].size) is scipy.signal.sosfilt

    def run():
        f = iir.SosFilter(sos)
        f.start(x[0])
        return np.concatenate([f.process(b) for b in blocks]), f.zi

    batch, zi_batch = run()
    monkeypatch.setattr(iir, 'BATCH_SAMPLES', 1 << 62)
    assert iir.batch_sosfilt(blocks[0].size) is None
    numpy_only, zi_numpy = run()
    assert np.max(np.abs(zi_batch - zi_numpy)) < 1e-9 * np.max(np.abs(zi_numpy))
    if rel(batch, numpy_only) >= 1e-12:
        exact = exact_sosfilt(sos, x - x[0]).astype(float)
        assert rel(batch, exact) < 3 * max(rel(numpy_only, exact), 1e-13)
