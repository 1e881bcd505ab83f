"""Records at 17-50 Hz (a phone, a slow logger): MTVV and VDV on a band-limited interpolation of
the weighted signal. References independent of the digital filter: the analog Annex A weighting
applied in the frequency domain to a finely sampled twin of the record, and the closed-form VDV
of a weighted sinusoid; and the invariance a continuous signal has (a shift of the sampling
instants does not change it)."""

import math

import numpy as np
import pytest

from comfort_eval.evaluator import StreamingAxesEvaluator, StreamingEvaluator, evaluate, evaluate_axes
from comfort_eval.weighting import design_weighting, frequency_response

SECONDS = 60.0
RAMP = 3.0                          # s of Hann taper at each end: the record starts and ends at rest
FINE = 2000.0                       # Hz of the continuous-time twin


def taper(t):
    w = np.ones_like(t)
    rise = t < RAMP
    w[rise] = 0.5 - 0.5 * np.cos(np.pi * t[rise] / RAMP)
    fall = t > SECONDS - RAMP
    w[fall] = 0.5 - 0.5 * np.cos(np.pi * (SECONDS - t[fall]) / RAMP)
    return w


def record(t, fs):
    """A broadband ride record within the band the digital filter is trusted at ``fs`` (0.8 Hz to
    0.4 fs): 40 sinusoids with fixed random phases, tapered; m/s^2."""
    top = min(0.4 * fs, design_weighting('Wk', fs).band_hz[1])
    f = np.geomspace(0.8, top, 40)
    phase = np.random.default_rng(11).uniform(0, 2 * np.pi, f.size)
    return taper(t) * (0.25 * np.sin(2 * np.pi * f[:, None] * t[None, :] + phase[:, None])).sum(axis=0)


def analog_vdv(fs, weighting='Wk'):
    """VDV (m/s^1.75) of the record's continuous-time twin: sampled at FINE Hz, padded with rest on
    both sides, weighted by the analog Annex A response in the frequency domain."""
    pad = 20.0
    t = np.arange(int((SECONDS + 2 * pad) * FINE)) / FINE - pad
    x = np.where((t >= 0) & (t <= SECONDS), record(np.clip(t, 0, SECONDS), fs), 0.0)
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1 / FINE)
    y = np.fft.irfft(X * frequency_response(weighting, f), x.size)
    return float((np.sum(y ** 4) / FINE) ** 0.25)


@pytest.mark.parametrize('fs', [20.0, 25.0, 30.0, 40.0, 50.0])
def test_vdv_of_20_to_50_hz_records_against_the_continuous_time_reference(fs):
    reference = analog_vdv(fs)
    t = np.arange(int(SECONDS * fs)) / fs
    got = evaluate(9.80665 + record(t, fs), fs)
    assert got.interpolation == 4
    assert got.vdv == pytest.approx(reference, rel=0.01)
    # the samples' own fourth powers are off by more (the issue's effect), the interpolation is not
    plain = StreamingEvaluator(fs, interpolate=False)
    plain.update(9.80665 + record(t, fs))
    assert abs(got.vdv / reference - 1) <= abs(plain.result().vdv / reference - 1) + 1e-3


@pytest.mark.parametrize('f0', [3.0, 5.0, 6.3])
def test_vdv_of_a_weighted_sinusoid_at_20_hz_equals_the_closed_form(f0):
    """A sinusoid of amplitude A through W_k: VDV^4 = |W(f0)|^4 A^4 (3/8) int w^4 dt (w the slow
    taper), whatever its phase: at 20 Hz, 5 Hz is 4 samples a period, where the samples' fourth
    powers alone swing by +-8 %."""
    fs, A = 20.0, 1.2
    t = np.arange(int(SECONDS * fs)) / fs
    fine = np.arange(int(SECONDS * FINE)) / FINE
    weight4 = float(np.sum(taper(fine) ** 4) / FINE)
    closed = abs(frequency_response('Wk', f0)) * A * (3 / 8 * weight4) ** 0.25
    for phase in np.linspace(0, np.pi / 2, 5):
        got = evaluate(A * taper(t) * np.sin(2 * np.pi * f0 * t + phase), fs)
        assert got.vdv == pytest.approx(closed, rel=0.01), phase


def shocks(t):
    """Bumps: 5 Hz bursts of 0.2 s (Gaussian), every 4.7 s (what VDV is for); band-limited below
    7.5 Hz, as an accelerometer's anti-aliasing filter leaves a record."""
    out = np.zeros_like(t)
    for centre in np.arange(3.0, SECONDS - 3.0, 4.7):
        u = t - centre
        out += 2.0 * np.exp(-0.5 * (u / 0.2) ** 2) * np.sin(2 * np.pi * 5.0 * u)
    return out


@pytest.mark.parametrize('fs', [17.0, 20.0, 30.0])
@pytest.mark.parametrize('signal', [record, shocks], ids=['broadband', 'shocks'])
def test_a_sub_sample_shift_changes_vdv_by_less_than_half_a_percent(fs, signal):
    def vdv(shift, interpolate=None):
        t = (np.arange(int(SECONDS * fs)) + shift) / fs
        x = signal(t, fs) if signal is record else signal(t)
        ev = StreamingEvaluator(fs, 'Wk', interpolate=interpolate)
        ev.update(9.80665 + x)
        return ev.result().vdv, ev.result().mtvv
    shifts = np.linspace(0, 1, 8, endpoint=False)
    values = np.array([vdv(s) for s in shifts])
    assert values[:, 0].max() / values[:, 0].min() - 1 < 0.005
    assert values[:, 1].max() / values[:, 1].min() - 1 < 0.005
    if signal is shocks and fs == 20.0:           # the samples alone: the several percent
        plain = np.array([vdv(s, False)[0] for s in shifts])
        assert plain.max() / plain.min() - 1 > 0.02


def test_the_band_warning_says_what_the_result_covers():
    fs = 20.0
    t = np.arange(int(SECONDS * fs)) / fs
    r = evaluate(9.80665 + record(t, fs), fs).as_dict()
    (w,) = r['warnings']
    top = design_weighting('Wk', fs).band_hz[1]
    assert 'too low for the 0.5-80 Hz band' in w and 'up to 10 Hz (fs/2) only' in w
    assert f'over 0.5-{top:.3g} Hz' in w and 'The results cover 0.5-10 Hz' in w
    assert '4x band-limited interpolation' in w and r['interpolation'] == 4
    assert evaluate(9.80665 + record(np.arange(12000) / 200.0, 200.0), 200.0).interpolation == 1


def test_streaming_in_blocks_equals_batch_at_a_low_rate():
    fs = 25.0
    t = np.arange(int(SECONDS * fs)) / fs
    x = 9.80665 + record(t, fs)
    batch = evaluate(x, fs)
    ev = StreamingEvaluator(fs)
    for block in np.array_split(x, [7, 8, 300, 301, 999]):
        ev.update(block)
    got = ev.result()
    for key in ('aw', 'mtvv', 'mtvv_exponential', 'vdv', 'peak'):
        assert getattr(got, key) == pytest.approx(getattr(batch, key), rel=1e-12), key
    axes = {a: x * (0.3 if a != 'z' else 1.0) for a in 'xyz'}
    whole = evaluate_axes(axes, fs)
    blocks = StreamingAxesEvaluator(fs)
    for lo, hi in ((0, 11), (11, 700), (700, t.size)):
        blocks.update({a: v[lo:hi] for a, v in axes.items()})
    assert blocks.result().mtvv == pytest.approx(whole.mtvv, rel=1e-12)
    assert blocks.result().vdv == pytest.approx(whole.vdv, rel=1e-12)
    assert math.isfinite(whole.mtvv) and whole.axes['x'].interpolation == 4
