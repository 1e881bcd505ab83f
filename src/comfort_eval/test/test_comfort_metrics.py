"""ISO 2631-1 metrics against closed forms (sines, Gaussian noise, flat spectra), the standard's
Table 3, brute-force evaluations of the definitions, and the frequency domain against the
time domain."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from comfort_eval import metrics
from comfort_eval.evaluator import evaluate, evaluate_axes
from comfort_eval.metrics import aw_from_psd, running_rms

REFERENCE = Path(__file__).resolve().parent / 'reference'
G = 9.80665


def table3(name):
    with open(REFERENCE / 'iso2631_1_weighting_factors.csv') as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith('#')))
    col = {'Wk': 'wk_x1000', 'Wd': 'wd_x1000'}[name]
    return {float(r['frequency_hz']): float(r[col]) / 1000 for r in rows}


def faded_sine(f0, amplitude, fs, duration, fade=2.0):
    """A sine with a raised-cosine fade-in (no onset transient in the weighting) and its envelope."""
    t = np.arange(int(round(duration * fs))) / fs
    env = 0.5 * (1 - np.cos(np.pi * np.minimum(t / fade, 1.0))) if fade > 0 else np.ones_like(t)
    return amplitude * env * np.sin(2 * np.pi * f0 * t), env


# -- frequency domain ------------------------------------------------------------------------

@pytest.mark.parametrize('f0', [1.0, 2.5, 5.0, 16.0, 63.0])
def test_aw_from_narrow_band_psd_equals_table_3(f0):
    """All the power P = A^2/2 in a narrow band at f0: a_w = W(f0) A / sqrt(2)."""
    f = np.geomspace(0.5, 80, 20000)
    sigma, P = 0.01, 0.5 * 1.3 ** 2
    psd = P / (f * sigma * math.sqrt(2 * math.pi)) * np.exp(-np.log(f / f0) ** 2 / (2 * sigma ** 2))
    assert aw_from_psd(f, psd) == pytest.approx(table3('Wk')[f0] * 1.3 / math.sqrt(2), rel=0.01)
    assert aw_from_psd(f, psd, 'Wd') == pytest.approx(table3('Wd')[f0] * 1.3 / math.sqrt(2), rel=0.01)


def test_paper_method_on_flat_psd_closed_form():
    """G0 flat over 0.5-80 Hz: a_w^2 / G0 = 0.25*1.5 + (4^3 - 2^3)/48 + 8.5 + 12.5^2 (1/12.5 - 1/80)."""
    G0 = 0.02
    f = np.geomspace(0.5, 80, 4096)
    expected = math.sqrt(G0 * (0.375 + 56 / 48 + 8.5 + 156.25 * (1 / 12.5 - 1 / 80)))
    assert aw_from_psd(f, np.full(f.size, G0), method='paper') == pytest.approx(expected, rel=1e-4)


def test_integration_is_the_trapezoid_in_ln_f():
    """The suite's convention (halfcar_model.frequency.integrate_psd), on a coarse grid."""
    f = np.geomspace(0.5, 80, 16)
    psd = 1.0 / (1 + f)
    w2 = metrics._w.basic_weighting(f) ** 2
    expected = math.sqrt(np.trapezoid(psd * w2 * f, np.log(f)))
    assert aw_from_psd(f, psd, method='paper') == pytest.approx(expected, rel=1e-12)


def test_band_restricts_the_lines():
    f = np.geomspace(0.1, 100, 600)
    psd = np.ones_like(f)
    inside = (f >= 1) & (f <= 10)
    expected = math.sqrt(np.trapezoid(np.abs(metrics._w.frequency_response('Wk', f[inside])) ** 2 * f[inside],
                                      np.log(f[inside])))
    assert aw_from_psd(f, psd, band=(1, 10)) == pytest.approx(expected, rel=1e-12)


def test_frequency_domain_agrees_with_time_domain():
    """Second method: a random-phase multisine with a known one-sided PSD, weighted by the
    digital filter in the time domain, against aw_from_psd of that PSD."""
    fs, duration = 500.0, 256.0
    n = int(fs * duration)
    f = np.fft.rfftfreq(n, 1 / fs)
    df = f[1]
    inside = (f >= 0.5) & (f <= 80)
    psd = 0.05 / (1 + (f / 4) ** 2)                       # (m/s^2)^2/Hz
    amp = np.where(inside, np.sqrt(2 * psd * df), 0.0)     # line amplitudes
    phase = np.random.default_rng(7).uniform(0, 2 * np.pi, f.size)
    x = np.fft.irfft(amp * np.exp(1j * phase) * n / 2, n)
    td = evaluate(G + x, fs).as_dict()['aw']
    fd = aw_from_psd(f[inside], psd[inside])
    assert td == pytest.approx(float(fd), rel=0.01)


def test_broadcasts_over_designs():
    f = np.geomspace(0.5, 80, 256)
    rng = np.random.default_rng(1)
    psd = rng.uniform(0.5, 2.0, size=(20000, 256)) * 1e-3
    aw = aw_from_psd(f, psd)
    assert aw.shape == (20000,)
    np.testing.assert_allclose(aw[[0, 123, 19999]], [aw_from_psd(f, psd[i]) for i in (0, 123, 19999)], rtol=1e-12)
    assert aw_from_psd(f, psd.reshape(100, 200, 256)).shape == (100, 200)


@pytest.mark.parametrize('kwargs, message', [
    (dict(f=[1.0, 1.0, 2.0]), 'strictly increasing'),
    (dict(f=[0.0, 1.0, 2.0]), '> 0 Hz'),
    (dict(psd=np.ones(4)), 'lines'),
    (dict(method='fancy'), 'method'),
    (dict(method='paper', weighting='Wd'), 'vertical'),
    (dict(band=(90, 100)), 'fewer than 2'),
    (dict(weighting='Wq'), 'unknown frequency weighting'),
])
def test_aw_from_psd_bad_input(kwargs, message):
    args = dict(f=np.geomspace(0.5, 80, 3), psd=np.ones(3))
    args.update(kwargs)
    f, psd = args.pop('f'), args.pop('psd')
    with pytest.raises(ValueError, match=message):
        aw_from_psd(f, psd, **args)


# -- time domain -----------------------------------------------------------------------------

def test_sine_on_gravity_closed_forms():
    """5 Hz sine of amplitude A on gravity, faded in: a_w = W A rms(env)/sqrt(2),
    VDV^4 = (W A)^4 3/8 int env^4 dt, MTVV = W A / sqrt(2), crest factor sqrt(2)/rms(env),
    unweighted statistics of the mean-removed signal."""
    fs, A, W = 1000.0, 1.5, table3('Wk')[5.0]
    s, env = faded_sine(5.0, A, fs, 60.0)
    r = evaluate(G + s, fs).as_dict()
    rms_env = math.sqrt(np.mean(env ** 2))
    assert r['aw'] == pytest.approx(W * A * rms_env / math.sqrt(2), rel=0.01)
    assert r['vdv'] == pytest.approx(W * A * (3 / 8 * np.sum(env ** 4) / fs) ** 0.25, rel=0.01)
    assert r['mtvv'] == pytest.approx(W * A / math.sqrt(2), rel=0.01)
    assert r['crest_factor'] == pytest.approx(math.sqrt(2) / rms_env, rel=0.01)
    assert r['mean'] == pytest.approx(G + np.mean(s), rel=1e-12)
    assert r['unweighted_rms'] == pytest.approx(np.std(s), rel=1e-9)
    assert r['unweighted_peak'] == pytest.approx(np.max(np.abs(s - np.mean(s))), rel=1e-9)
    assert r['duration_s'] == 60.0 and r['fs_hz'] == fs and r['weighting'] == 'Wk'
    assert r['band_hz'] == [0.5, 80.0] and r['warnings'] == []
    assert not r['mtvv_ratio_exceeded'] and not r['vdv_ratio_exceeded'] and r['basic_method_sufficient']


def test_gravity_does_not_pollute_the_weighted_values():
    """Same weighted values with and without 9.80665 m/s^2, including the abrupt start."""
    fs = 200.0
    t = np.arange(int(30 * fs)) / fs
    s = 0.4 * np.sin(2 * np.pi * 2.0 * t) + 0.1 * np.random.default_rng(3).normal(size=t.size)
    with_g, without = evaluate(G + s, fs).as_dict(), evaluate(s, fs).as_dict()
    for key in ('aw', 'mtvv', 'mtvv_exponential', 'vdv', 'peak', 'crest_factor', 'unweighted_rms',
                'unweighted_peak'):
        assert with_g[key] == pytest.approx(without[key], rel=1e-9), key
    assert with_g['mean'] - without['mean'] == pytest.approx(G, rel=1e-12)


def test_exponential_running_rms_of_a_sine_closed_form():
    """y' = (a^2 - y)/tau driven by (W A)^2/2 (1 - cos 2wt): mean (W A)^2/2, ripple
    (W A)^2/2 / sqrt(1 + (2 w tau)^2), so max sqrt(y) = a_w sqrt(1 + 1/sqrt(1 + (2 w tau)^2))."""
    fs, A, W = 500.0, 1.0, table3('Wk')[1.0]
    s, _ = faded_sine(1.0, A, fs, 40.0)
    r = evaluate(s, fs).as_dict()
    ripple = 1 / math.sqrt(1 + (2 * 2 * math.pi * 1.0) ** 2)
    assert r['mtvv_exponential'] == pytest.approx(W * A / math.sqrt(2) * math.sqrt(1 + ripple), rel=0.01)


def test_running_rms_against_brute_force():
    fs, tau = 50.0, 1.0
    a = np.random.default_rng(0).normal(size=400)
    n = int(tau * fs)
    lin = running_rms(a, fs)
    assert np.all(np.isnan(lin[:n - 1]))
    brute = [math.sqrt(np.mean(a[k - n + 1:k + 1] ** 2)) for k in range(n - 1, a.size)]
    np.testing.assert_allclose(lin[n - 1:], brute, rtol=1e-10)
    beta = math.exp(-1 / (tau * fs))
    expo = running_rms(a, fs, method='exponential')
    brute_e = [math.sqrt((1 - beta) * np.sum(a[:k + 1] ** 2 * beta ** (k - np.arange(k + 1))))
               for k in range(a.size)]
    np.testing.assert_allclose(expo, brute_e, rtol=1e-10)


def test_gaussian_noise_vdv_ratio_is_fourth_root_of_3():
    """For a Gaussian a_w, E[a^4] = 3 sigma^4: VDV / (a_w T^(1/4)) = 3^(1/4) = 1.316."""
    fs = 200.0
    x = np.random.default_rng(11).normal(size=int(600 * fs))
    r = evaluate(x, fs).as_dict()
    assert r['vdv_ratio'] == pytest.approx(3 ** 0.25, rel=0.03)
    assert r['mtvv_ratio'] < 1.5 and r['basic_method_sufficient']


def test_shocks_are_flagged():
    """Rare large shocks on a quiet ride: the ratios exceed 1.5 / 1.75 and the crest factor 9."""
    fs = 200.0
    x = 0.02 * np.random.default_rng(2).normal(size=int(120 * fs))
    for k in (20, 70):
        i = int(k * fs)
        x[i:i + 20] += 8.0 * np.sin(np.pi * np.arange(20) / 20)       # 0.1 s half-sine bumps
    r = evaluate(x, fs).as_dict()
    assert r['mtvv_ratio'] > 1.5 and r['mtvv_ratio_exceeded']
    assert r['vdv_ratio'] > 1.75 and r['vdv_ratio_exceeded']
    assert r['crest_factor'] > 9 and r['crest_factor_exceeded']
    assert not r['basic_method_sufficient']


def test_short_record_and_nan_are_refused():
    with pytest.raises(ValueError, match='shorter than the 1 s running-RMS window'):
        evaluate(np.zeros(150), 200.0)
    x = np.zeros(1000)
    x[321] = np.nan
    with pytest.raises(ValueError, match='sample 321 .*not a finite number'):
        evaluate(x, 200.0)
    with pytest.raises(ValueError, match='no samples'):
        evaluate([], 200.0)


def test_low_sample_rate_result_says_so():
    r = evaluate(np.random.default_rng(0).normal(size=2000), 100.0).as_dict()
    assert r['band_hz'][1] < 50 and any('too low for the 0.5-80 Hz band' in w for w in r['warnings'])


def test_multi_axis_vibration_total_value():
    """x: 1.6 Hz, y: 1 Hz, z: 5 Hz sines: a_v = sqrt(sum k^2 (W A)^2 / 2) with Table 3 values
    and k = 1.4, 1.4, 1; VDV_total^4 = sum (k W A)^4 3T/8; MTVV total = a_v (stationary)."""
    fs, T = 500.0, 60.0
    Wd, Wk = table3('Wd'), table3('Wk')
    spec = {'x': (1.6, 0.3, Wd[1.6], 1.4), 'y': (1.0, 0.2, Wd[1.0], 1.4), 'z': (5.0, 0.8, Wk[5.0], 1.0)}
    axes, env = {}, None
    for axis, (f0, A, _, _) in spec.items():
        axes[axis], env = faded_sine(f0, A, fs, T)
    axes['z'] = axes['z'] + G
    r = evaluate_axes(axes, fs).as_dict()
    m2, m4 = np.mean(env ** 2), np.sum(env ** 4) / fs
    expected = math.sqrt(sum((k * W * A) ** 2 / 2 for _, A, W, k in spec.values()) * m2)
    assert r['aw'] == pytest.approx(expected, rel=0.01)
    assert r['vdv'] == pytest.approx(sum((k * W * A) ** 4 * 3 / 8 for _, A, W, k in spec.values()) ** 0.25
                                     * m4 ** 0.25, rel=0.01)
    assert r['mtvv'] == pytest.approx(expected / math.sqrt(m2), rel=0.02)
    assert r['weighting'] == {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}
    assert r['axis_factors'] == {'x': 1.4, 'y': 1.4, 'z': 1.0}
    assert r['axes']['z']['aw'] == pytest.approx(Wk[5.0] * 0.8 * math.sqrt(m2) / math.sqrt(2), rel=0.01)
    assert metrics.vibration_total_value({a: r['axes'][a]['aw'] for a in 'xyz'}) == pytest.approx(r['aw'])
    one = evaluate_axes(axes, fs, factors=metrics.COMFORT_FACTORS).as_dict()
    assert one['aw'] < r['aw']


def test_paper_method_from_a_signal():
    fs = 400.0
    for f0, w in ((5.0, 1.0), (1.0, 0.5), (25.0, 0.5)):
        s, _ = faded_sine(f0, 1.0, fs, 64.0, fade=0.0)
        assert metrics.aw_paper_from_signal(G + s, fs) == pytest.approx(w / math.sqrt(2), rel=0.02)
