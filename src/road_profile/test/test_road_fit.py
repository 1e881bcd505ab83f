"""The ISO 8608 fit against closed forms (an exact power law, the reference class table) and
against a second, numpy-only implementation of the whole analysis on the shipped measured road."""

import numpy as np
import pytest
import scipy.signal
from test_road_synthesis import CLASSES

from road_profile.fit import fit_bands, fit_line, fit_profile
from road_profile.iso8608 import RoadSpectrum, classify
from road_profile.measured import load_measured_road
from road_profile.psd import (
    SpatialPSD,
    band_average,
    fractional_octave_bands,
    spatial_to_temporal,
    welch_psd,
    welch_segment,
)


@pytest.mark.parametrize('gd, w', [(256e-6, 2.0), (3.3e-5, 2.7), (1e-3, 1.4)])
def test_an_exact_power_law_is_recovered_exactly(gd, w):
    """Band means of an exact n^-w spectrum on a coarse bin grid (1 to 3 bins in the lowest
    bands): the effective-frequency fit returns G_d(n0) and w to rounding."""
    n = np.arange(0, 2001) * 0.0025
    G = np.zeros_like(n)
    G[1:] = gd * (n[1:] / 0.1) ** -w
    psd = SpatialPSD(n=n, G=G, dx=0.1, segment_m=400.0, segments=10)
    bands = band_average(psd, 0.011, 2.83)
    assert bands.bins.min() <= 2
    fit = fit_bands(psd, bands)
    assert fit.gd_n0 == pytest.approx(gd, rel=1e-9)
    assert fit.w == pytest.approx(w, abs=1e-9)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)
    if w == 2.0:
        assert fit.gd_n0_w2 == pytest.approx(gd, rel=1e-9) and fit.r2_w2 == pytest.approx(1.0)


def test_fit_line_closed_form_and_r2():
    n = np.array([0.02, 0.05, 0.1, 0.4, 1.0, 2.0])
    noise = np.array([0.1, -0.05, 0.0, 0.07, -0.12, 0.03])
    G = 64e-6 * (n / 0.1) ** -2.3 * 10 ** noise
    fit = fit_line(n, G)
    x, y = np.log10(n / 0.1), np.log10(G)
    slope, a = np.polyfit(x, y, 1)
    r2 = 1 - np.sum((y - a - slope * x) ** 2) / np.sum((y - y.mean()) ** 2)
    assert fit.w == pytest.approx(-slope) and fit.gd_n0 == pytest.approx(10 ** a)
    assert fit.r2 == pytest.approx(r2)
    assert fit.gd_n0_w2 == pytest.approx(10 ** np.mean(y + 2 * x))


def test_classes_follow_the_reference_table():
    for name, (lower, mean, upper) in CLASSES.items():
        assert classify(mean) == name
        assert classify(lower if lower > 0 else 1e-12) == name
        if np.isfinite(upper):
            assert classify(upper * (1 - 1e-12)) == name
            assert classify(upper) != name
        assert RoadSpectrum.from_class(name).gd_n0 == pytest.approx(mean)


def test_classification_band_is_the_iso_octaves():
    center, lower, upper = fractional_octave_bands(0.011, 2.83, 1)
    np.testing.assert_allclose(center, [0.015625, 0.03125, 0.0625, 0.125, 0.25, 0.5, 1.0, 2.0])
    assert lower[0] == pytest.approx(0.01105, abs=1e-5) and upper[-1] == pytest.approx(2.828, abs=1e-3)
    assert fractional_octave_bands(0.011, 2.83, 3)[0].size == 24


def test_spatial_to_temporal_is_the_iso_law():
    spectrum, v = RoadSpectrum(256e-6, 2.3), 25.0
    n = np.array([0.05, 0.3, 2.0])
    f, Gq = spatial_to_temporal(n, spectrum.spatial(n), v)
    np.testing.assert_allclose(f, n * v)
    np.testing.assert_allclose(Gq, spectrum.temporal(f, v), rtol=1e-12)
    with pytest.raises(ValueError, match='speed must be > 0'):
        spatial_to_temporal(n, n, 0.0)


@pytest.mark.parametrize('size, nperseg', [(10_000, 1000), (10_001, 999), (2177, 1088), (64, 64)])
def test_welch_equals_scipy(size, nperseg):
    z = np.cumsum(np.random.default_rng(size).normal(size=size)) * 1e-3
    psd = welch_psd(z, 0.25, segment_m=nperseg * 0.25)
    n, G = scipy.signal.welch(z, fs=4.0, nperseg=nperseg)
    np.testing.assert_allclose(psd.n, n)
    np.testing.assert_allclose(psd.G, G, rtol=1e-10, atol=1e-14 * G.max())
    assert psd.segments == max(1, (size - nperseg // 2) // (nperseg - nperseg // 2))


def independent_analysis(z, dx, nperseg):
    """The same analysis written out on scipy's Welch estimate: one-third-octave band means;
    the line by np.polyfit at the bins' effective frequency (iterated); the raw-bin line;
    w = 2 levels."""
    n, P = scipy.signal.welch(z, fs=1 / dx, nperseg=nperseg)
    lo = max(0.011, 4 / (nperseg * dx))
    hi = min(2.83, 0.5 / dx)
    k = np.arange(np.ceil(3 * np.log2(lo) + 0.5 - 1e-9), np.floor(3 * np.log2(hi) - 0.5 + 1e-9) + 1)
    c = 2.0 ** (k / 3)
    bands = [(n >= a) & (n < b) for a, b in zip(c * 2 ** (-1 / 6), c * 2 ** (1 / 6))]
    bands = [m for m in bands if m.any()]
    G = np.array([P[m].mean() for m in bands])
    y = np.log10(G)
    w = 2.0
    for _ in range(100):
        x = np.log10(np.array([np.mean(n[m] ** -w) ** (-1 / w) for m in bands]) / 0.1)
        slope, a = np.polyfit(x, y, 1)
        if abs(-slope - w) < 1e-12:
            break
        w = -slope
    x2 = np.log10(np.array([np.mean(n[m] ** -2.0) ** -0.5 for m in bands]) / 0.1)
    raw = (n >= c[0] * 2 ** (-1 / 6)) & (n < c[-1] * 2 ** (1 / 6))
    xr, yr = np.log10(n[raw] / 0.1), np.log10(P[raw])
    sr, ar = np.polyfit(xr, yr, 1)
    r2 = 1 - np.sum((y - a - slope * x) ** 2) / np.sum((y - y.mean()) ** 2)
    return {'Gd_n0': 10 ** a, 'w': -slope, 'r2': r2, 'Gd_n0_w2': 10 ** np.mean(y + 2 * x2),
            'raw_Gd_n0': 10 ** ar, 'raw_w': -sr, 'raw_Gd_n0_w2': 10 ** np.mean(yr + 2 * xr),
            'n_range': (c[0] * 2 ** (-1 / 6), c[-1] * 2 ** (1 / 6)), 'G': G}


def test_measured_road_fit_equals_a_second_implementation():
    road = load_measured_road()
    x, z0 = np.loadtxt(road.source).T
    z = z0 - np.polyval(np.polyfit(x, z0, 1), x)               # de-averaged and detrended
    np.testing.assert_allclose(road.elevation, z, atol=1e-9)
    result = fit_profile(road.elevation, road.dx)
    ref = independent_analysis(z, 0.25, welch_segment(z.size, 0.25, 0.011))
    fit, raw = result.fit, result.raw
    assert fit.gd_n0 == pytest.approx(ref['Gd_n0'], rel=1e-6)
    assert fit.w == pytest.approx(ref['w'], abs=1e-6)
    assert fit.r2 == pytest.approx(ref['r2'], abs=1e-6)
    assert fit.gd_n0_w2 == pytest.approx(ref['Gd_n0_w2'], rel=1e-6)
    np.testing.assert_allclose(result.bands.G, ref['G'], rtol=1e-6)
    np.testing.assert_allclose(fit.n_range, ref['n_range'])
    assert raw.gd_n0 == pytest.approx(ref['raw_Gd_n0'], rel=1e-6)
    assert raw.w == pytest.approx(ref['raw_w'], abs=1e-6)
    # the figures docs/iso8608.md quotes: band fit class B, raw-bin fit a class lower (A)
    assert classify(ref['Gd_n0_w2']) == 'B' and classify(ref['raw_Gd_n0_w2']) == 'A'
    assert 2.3 < ref['w'] < 2.7 and ref['r2'] > 0.95
    # the band is limited by the 544 m record (3 segments of 272 m: n >= 4 / 272)
    assert ref['n_range'][0] >= 4 / 272.0 and ref['n_range'][1] <= 2.0


def test_a_record_too_short_for_the_band_says_what_it_needs():
    z = np.random.default_rng(0).normal(size=12) * 1e-3
    with pytest.raises(ValueError, match=r'needs at least .* m, i\.e\. \d+ samples'):
        fit_profile(z, 0.25)
    with pytest.raises(ValueError, match='spacing of at most'):
        fit_profile(np.random.default_rng(0).normal(size=5000), 25.0)
