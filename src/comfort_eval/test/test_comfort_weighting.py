"""ISO 2631-1 frequency weightings against the standard's Table 3, closed forms derived by hand
from the Annex A formulas, and (for the digital filters) sines measured in the time domain."""

import csv
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from comfort_eval import weighting
from comfort_eval.weighting import WeightingFilter, basic_weighting, frequency_response, weighting_sos

REFERENCE = Path(__file__).resolve().parent / 'reference'
Q = 1 / math.sqrt(2)


def table3():
    """ISO 2631-1 Table 3: frequency (Hz), Wk, Wd (factors, not x 1000)."""
    with open(REFERENCE / 'iso2631_1_weighting_factors.csv') as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith('#')))
    f = np.array([float(r['frequency_hz']) for r in rows])
    return f, {'Wk': np.array([float(r['wk_x1000']) for r in rows]) / 1000,
               'Wd': np.array([float(r['wd_x1000']) for r in rows]) / 1000}


def annex_a_magnitude(f, f1, f2, f3, f4, q4, f5=None, q5=None, f6=None, q6=None):
    """|W(f)| written out in real arithmetic (second-order terms |1 - r^2 + j r/Q|), by hand."""
    f = np.asarray(f, dtype=float)
    r1, r2, r4 = f / f1, f / f2, f / f4
    hh = r1 ** 2 / np.sqrt((1 - r1 ** 2) ** 2 + (r1 / Q) ** 2)
    hl = 1 / np.sqrt((1 - r2 ** 2) ** 2 + (r2 / Q) ** 2)
    num_t = 1.0 if f3 is None else np.sqrt(1 + (f / f3) ** 2)
    ht = num_t / np.sqrt((1 - r4 ** 2) ** 2 + (r4 / q4) ** 2)
    hs = 1.0
    if f5 is not None:
        hs = (np.sqrt((f5 ** 2 - f ** 2) ** 2 + (f * f5 / q5) ** 2)
              / np.sqrt((f6 ** 2 - f ** 2) ** 2 + (f * f6 / q6) ** 2))
    return hh * hl * ht * hs


@pytest.mark.parametrize('name', ['Wk', 'Wd'])
def test_analog_weighting_reproduces_table_3(name):
    f, table = table3()
    inside = (f >= 0.5) & (f <= 80)
    W = np.abs(frequency_response(name, f[inside]))
    np.testing.assert_allclose(W, table[name][inside], rtol=0.01)


def test_upward_step_normalization():
    """The two values the issue quotes, and the low-frequency plateau (f5/f6)^2 of Wk."""
    assert abs(frequency_response('Wk', 1.0)) == pytest.approx(0.482, rel=0.005)
    assert abs(frequency_response('Wk', 5.0)) == pytest.approx(1.039, rel=0.005)
    # between the high-pass (0.4 Hz) and the step (2.4 Hz) Wk sits near (2.37/3.35)^2 = 0.50
    assert abs(frequency_response('Wk', 1.2)) == pytest.approx((2.37 / 3.35) ** 2, rel=0.04)


@pytest.mark.parametrize('name, params', [
    ('We', dict(f1=0.4, f2=100, f3=1.0, f4=1.0, q4=0.63)),
    ('Wf', dict(f1=0.08, f2=0.63, f3=None, f4=0.25, q4=0.86, f5=0.0625, q5=0.80, f6=0.1, q6=0.80)),
    ('Wk', dict(f1=0.4, f2=100, f3=12.5, f4=12.5, q4=0.63, f5=2.37, q5=0.91, f6=3.35, q6=0.91)),
])
def test_weighting_matches_hand_derived_closed_form(name, params):
    f = np.geomspace(0.02, 200, 301)
    np.testing.assert_allclose(np.abs(frequency_response(name, f)), annex_a_magnitude(f, **params), rtol=1e-10)


def test_hand_computed_values_we_wf():
    # We(1 Hz): H_h = 6.25/sqrt(5.25^2 + 12.5) = 0.98744; H_t = sqrt(2) * 0.63 = 0.89095; H_l = 1.0000
    assert abs(frequency_response('We', 1.0)) == pytest.approx(0.98744 * 0.89095, rel=2e-4)
    # Wf(0.16 Hz): H_h 0.97014, H_l 0.99792, H_t 1.05270, H_s 0.025037/0.025365 = 0.98708
    assert abs(frequency_response('Wf', 0.16)) == pytest.approx(0.97014 * 0.99792 * 1.05270 * 0.98708, rel=2e-4)


def test_band_limiting_removes_dc():
    for name in weighting.WEIGHTINGS:
        assert abs(frequency_response(name, 0.0)) == 0.0


def test_basic_weighting_of_the_paper():
    f = np.array([0.3, 0.5, 1.0, 1.99, 2.0, 3.0, 4.0, 8.0, 12.5, 25.0, 80.0, 80.1, 200.0])
    expected = [0, 0.5, 0.5, 0.5, 0.5, 0.75, 1.0, 1.0, 1.0, 0.5, 12.5 / 80, 0, 0]
    np.testing.assert_allclose(basic_weighting(f), expected, rtol=1e-12)


def test_unknown_weighting_is_one_line_value_error():
    with pytest.raises(ValueError, match='unknown frequency weighting'):
        frequency_response('Wz', 1.0)


# -- digital filters -------------------------------------------------------------------------

def sine_weighted_rms(name, fs, f0, amplitude=1.0, settle=4.0, measure=None):
    """Weighted RMS of a sine measured after the start-up transient, over whole periods."""
    measure = measure or max(2.0, 20.0 / f0)
    n_settle, n_meas = int(settle * fs), int(round(round(measure * f0) / f0 * fs))
    t = np.arange(n_settle + n_meas) / fs
    y = WeightingFilter(name, fs).process(amplitude * np.sin(2 * np.pi * f0 * t))
    return float(np.sqrt(np.mean(y[n_settle:] ** 2)))


@pytest.mark.parametrize('fs', [500.0, 1000.0])
@pytest.mark.parametrize('name', ['Wk', 'Wd'])
def test_digital_sines_match_table_3(name, fs):
    """At fs >= 500 Hz every table frequency up to fs/6: weighted RMS within 2 % of
    table x amplitude / sqrt(2)."""
    f, table = table3()
    A = 2.0
    for f0, w in zip(f, table[name]):
        if 0.5 <= f0 <= fs / 6:
            rms = sine_weighted_rms(name, fs, f0, A)
            assert rms == pytest.approx(w * A / math.sqrt(2), rel=0.02), f'{name} {f0} Hz at {fs} Hz'


@pytest.mark.parametrize('name', ['Wk', 'Wd'])
def test_digital_sines_at_200_hz_up_to_80_hz(name):
    """The suite's default rate: the matched design holds Table 3 to 1 % over the whole band."""
    f, table = table3()
    for f0, w in zip(f, table[name]):
        if 0.5 <= f0 <= 80:
            assert sine_weighted_rms(name, 200.0, f0) == pytest.approx(w / math.sqrt(2), rel=0.01), f0


@pytest.mark.parametrize('fs', [200.0, 500.0, 1000.0])
@pytest.mark.parametrize('name', ['Wk', 'Wd', 'We'])
def test_digital_magnitude_within_half_percent_of_annex_a(name, fs):
    f = np.geomspace(0.5, 80, 400)
    _, h = scipy.signal.sosfreqz(weighting_sos(name, fs), worN=f, fs=fs)
    np.testing.assert_allclose(np.abs(h), np.abs(frequency_response(name, f)), rtol=0.005)
    d = weighting.design_weighting(name, fs)
    assert d.full_band and d.band_hz == (0.5, 80.0) and d.max_error < 0.005


def test_motion_sickness_filter():
    for fs in (50.0, 200.0):
        for f0 in (0.1, 0.16, 0.25, 0.4):
            expected = annex_a_magnitude(f0, 0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.1, 0.80)
            rms = sine_weighted_rms('Wf', fs, f0, settle=60.0, measure=round(40 * f0) / f0)
            assert rms == pytest.approx(expected / math.sqrt(2), rel=0.01)


@pytest.mark.parametrize('fs', [100.0, 160.0])
def test_low_sample_rate_narrows_the_trusted_band(fs):
    d = weighting.design_weighting('Wk', fs)
    assert not d.full_band
    assert 0.4 * fs < d.band_hz[1] < 0.5 * fs
    f = np.geomspace(0.5, d.band_hz[1], 300)
    ratio = np.abs(d.response(f)) / np.abs(frequency_response('Wk', f))
    assert np.abs(ratio - 1).max() <= weighting.TRUST_TOLERANCE


def test_sample_rate_far_too_low_is_refused():
    with pytest.raises(ValueError, match='too low'):
        weighting.design_weighting('Wk', 1.0)


def test_filters_are_stable_and_minimum_phase():
    for name in weighting.WEIGHTINGS:
        for fs in (50.0, 200.0, 1000.0, 10000.0):
            sos = weighting_sos(name, fs)
            for row in sos:
                assert np.all(np.abs(np.roots(row[3:])) < 1)
                assert np.all(np.abs(np.roots(np.trim_zeros(row[:3], 'f'))) <= 1 + 1e-12)


def test_gravity_gives_no_transient_and_no_output():
    """Steady-state start for the first sample: a constant 9.80665 m/s^2 weighs to zero from
    the very first sample, and a sine on top of gravity weighs exactly as the bare sine."""
    fs = 200.0
    t = np.arange(int(30 * fs)) / fs
    g = np.full(t.size, 9.80665)
    assert np.abs(WeightingFilter('Wk', fs).process(g)).max() < 1e-9
    s = 0.3 * np.sin(2 * np.pi * 3.0 * t)
    np.testing.assert_allclose(WeightingFilter('Wk', fs).process(g + s), WeightingFilter('Wk', fs).process(s),
                               atol=1e-9)


def test_blocks_equal_one_call():
    fs = 200.0
    x = 9.81 + np.random.default_rng(4).normal(size=5000)
    one = WeightingFilter('Wd', fs).process(x)
    filt = WeightingFilter('Wd', fs)
    cuts = [0, 1, 2, 17, 400, 401, 3333, 5000]
    parts = [filt.process(x[a:b]) for a, b in zip(cuts[:-1], cuts[1:])]
    np.testing.assert_allclose(np.concatenate(parts), one, rtol=0, atol=1e-12)


def test_sos_layout_and_copy():
    sos = weighting_sos('Wk', 200.0)
    assert sos.shape == (4, 6) and np.all(sos[:, 3] == 1.0)
    sos[0, 0] = 99.0                                     # a copy: the cached design is untouched
    assert weighting_sos('Wk', 200.0)[0, 0] != 99.0
