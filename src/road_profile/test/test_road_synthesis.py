"""Synthetic ISO 8608 roads against independent references: the class table in
``reference/`` (a copy of the ISO 8608 table), scipy's Welch estimate of the generated profile, the direct harmonic sum,
the FFT periodogram of a harmonic record, and a direct convolution of the stream's noise."""

import csv
from pathlib import Path

import numpy as np
import pytest
import scipy.signal

from road_profile.fit import fit_profile
from road_profile.iso8608 import RoadSpectrum
from road_profile.synthesis import (
    METHODS,
    HarmonicRoad,
    RoadStream,
    fir_kernel,
    generate,
    moving_average_response,
    simulation_band,
)

REFERENCE = Path(__file__).resolve().parent / 'reference'


def reference_classes():
    """{class: (lower, geometric mean, upper)} in m^3 from the reference table (w = 2)."""
    with open(REFERENCE / 'iso8608_road_classes.csv') as f:
        rows = csv.DictReader(line for line in f if not line.startswith('#'))
        return {r['class']: tuple(float(r[k]) * 1e-6 if r[k] else (0.0 if k == 'lower_limit' else np.inf)
                                  for k in ('lower_limit', 'geometric_mean', 'upper_limit')) for r in rows}


CLASSES = reference_classes()


def class_of(gd):
    return next(name for name, (lo, _, hi) in CLASSES.items() if lo <= gd < hi)


def welch_db_error(z, dx, spectrum, band, segment_m=400.0):
    """10 log10(G_welch / G_d) at the scipy Welch bins (Hann, 50 %) inside ``band``."""
    n, G = scipy.signal.welch(z, fs=1 / dx, nperseg=int(segment_m / dx))
    inside = (n >= max(band[0], 4 / segment_m)) & (n <= band[1])
    return n[inside], 10 * np.log10(G[inside] / spectrum.spatial(n[inside]))


def gd_w(name_or_gd, w):
    return CLASSES[name_or_gd][1] if isinstance(name_or_gd, str) else name_or_gd


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('band', [None, (0.011, 2.83), (0.05, 5.0)])
def test_welch_psd_of_the_road_matches_the_target(method, band):
    spectrum = RoadSpectrum(CLASSES['C'][1], 2.0)
    road = generate(spectrum, 10_000.0, 0.05, method=method, band=band, seed=3)
    n, err = welch_db_error(road.elevation, road.dx, spectrum, road.band)
    assert abs(np.median(err)) <= 1.0
    # and octave by octave, not just where the linearly spaced bins crowd
    edges = road.band[0] * 2.0 ** np.arange(0, np.log2(road.band[1] / road.band[0]))
    for lo, hi in zip(edges[1:-1], edges[2:]):
        octave = (n >= lo) & (n < hi)
        assert abs(np.median(err[octave])) <= 1.0, (lo, hi)


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('level, w', [('A', 2.0), ('C', 2.0), ('E', 2.0), ('H', 2.0),
                                      ('B', 2.5), ('D', 1.5), ('C', 3.0)])
def test_fit_recovers_class_and_waviness(method, level, w):
    gd = CLASSES[level][1]
    road = generate(RoadSpectrum(gd, w), 10_000.0, 0.05, method=method, seed=11)
    fit = fit_profile(road.elevation, road.dx).fit
    assert fit.w == pytest.approx(w, abs=0.1)
    assert fit.iso_class == class_of(gd) == level
    if w == 2.0:
        assert fit.iso_class_w2 == level
    assert fit.n_range[0] == pytest.approx(2 ** -6.5) and fit.n_range[1] == pytest.approx(2 ** 1.5)


def test_default_band_runs_to_what_the_spacing_carries():
    assert simulation_band(0.01) == (0.011, 50.0)
    assert simulation_band(0.25, (0.011, None)) == (0.011, 2.0)
    with pytest.raises(ValueError, match='carries at most 2 cycles/m'):
        simulation_band(0.25, (0.011, 2.83))
    with pytest.raises(ValueError, match='spacing must be > 0'):
        simulation_band(0.0)
    road = generate(RoadSpectrum.from_class('C'), 2000.0, 0.01, method='harmonic', seed=1)
    assert road.band == (0.011, 50.0)
    spectrum = RoadSpectrum.from_class('C')
    n, err = welch_db_error(generate(spectrum, 3000.0, 0.01, seed=1).elevation, 0.01, spectrum,
                            (10.0, 50.0), segment_m=50.0)
    assert abs(np.median(err)) <= 0.5               # the w law carried up to Nyquist


def test_harmonic_fft_equals_the_direct_sum():
    road = HarmonicRoad(RoadSpectrum.from_class('D', 2.4), 3001, 0.1, band=(0.011, 2.83), seed=4)
    x = np.arange(road.samples) * road.dx
    direct = road.elevation(x)
    np.testing.assert_allclose(road.elevation_samples(), direct, rtol=0, atol=1e-12 * np.abs(direct).max())
    # periodic with the record length: z(x + N dx) = z(x)
    np.testing.assert_allclose(road.elevation(x[:50] + road.period_m), direct[:50], atol=1e-9 * np.abs(direct).max())


def test_harmonic_periodogram_is_exactly_the_target_on_its_lines():
    """A record of N samples with lines on its FFT bins: the one-sided periodogram
    2 dx |Z_i|^2 / N equals G_d(n_i) in the band and is zero outside it."""
    spectrum = RoadSpectrum(CLASSES['B'][1], 2.0)
    N, dx, band = 20_000, 0.05, (0.02, 2.83)
    z = generate(spectrum, (N - 1) * dx, dx, method='harmonic', band=band, seed=2).elevation
    n = np.fft.rfftfreq(N, dx)
    P = 2 * dx * np.abs(np.fft.rfft(z)) ** 2 / N
    inside = (n >= band[0]) & (n <= band[1])
    np.testing.assert_allclose(P[inside], spectrum.spatial(n[inside]), rtol=1e-9)
    assert P[~inside].max() < 1e-20


def test_harmonic_short_road_warns_and_a_road_without_lines_is_an_error():
    road = generate(RoadSpectrum.from_class('C'), 50.0, 0.1, method='harmonic')
    assert road.warnings and 'shorter than the longest wave' in road.warnings[0]
    with pytest.raises(ValueError, match='no harmonic'):
        generate(RoadSpectrum.from_class('C'), 0.5, 0.1, method='harmonic', band=(0.011, 1.0))


@pytest.mark.parametrize('w', [1.5, 2.0, 3.0])
def test_fir_kernel_response_is_the_target_over_the_band(w):
    """|H|^2 of the windowed kernel between its design points (zero-padded 4x)."""
    spectrum, dx = RoadSpectrum(1e-4, w), 0.05
    h = fir_kernel(spectrum, dx)
    n = np.fft.rfftfreq(4 * h.size, dx)
    G = 2 * dx * np.abs(np.fft.rfft(h, 4 * h.size)) ** 2
    inside = (n >= 0.011) & (n <= 10.0)
    err = 10 * np.log10(G[inside] / spectrum.spatial(n[inside]))
    assert np.abs(err).max() < 0.05


def test_stream_chunks_equal_one_long_generation():
    spectrum = RoadSpectrum.from_class('C')
    whole = RoadStream(spectrum, 0.05, seed=5)
    N = 3 * whole.block + 1234
    one = whole.next(N)
    stream = RoadStream(spectrum, 0.05, seed=5)
    b = stream.block
    sizes = [1, 2, 0, 997, b - 1000, b, 1, b + 7]
    sizes.append(N - sum(sizes))
    chunks = np.concatenate([stream.next(s) for s in sizes])
    np.testing.assert_array_equal(chunks, one)
    np.testing.assert_array_equal(generate(spectrum, (N - 1) * 0.05, 0.05, seed=5).elevation, one)
    assert stream.samples_out == N and stream.position_m == pytest.approx(N * 0.05)


def test_stream_is_its_noise_through_its_kernel():
    """Second method: numpy's direct 'valid' convolution of the same noise with the kernel."""
    stream = RoadStream(RoadSpectrum.from_class('B'), 0.2, band=(0.05, 2.5), seed=9)
    K, N = stream.kernel.size, 2 * stream.block + 500
    blocks = int(np.ceil((N + K - 1) / stream.block))
    noise = np.concatenate([stream.noise(b) for b in range(blocks)])[:N + K - 1]
    direct = np.convolve(noise, stream.kernel, mode='valid')
    got = stream.next(N)
    np.testing.assert_allclose(got, direct, rtol=0, atol=1e-10 * np.abs(direct).max())


def test_stream_psd_is_right_across_block_joints():
    """Periodograms of windows centred on the internal block joints agree with the target as
    well as windows centred mid-block: no seam."""
    spectrum, dx = RoadSpectrum.from_class('C'), 0.1
    stream = RoadStream(spectrum, dx, band=(0.05, 5.0), seed=21)
    joints = 24
    z = np.concatenate([stream.next(stream.block) for _ in range(joints + 1)])
    W = int(100.0 / dx)
    win = np.hanning(W)
    scale = 2 * dx / np.sum(win ** 2)
    n = np.fft.rfftfreq(W, dx)
    inside = (n >= 0.1) & (n <= 5.0)
    for centers in (np.arange(1, joints + 1) * stream.block,
                    np.arange(1, joints + 1) * stream.block - stream.block // 2):
        segs = np.stack([z[c - W // 2: c + W // 2] for c in centers])
        segs = segs - segs.mean(axis=1, keepdims=True)
        G = scale * np.mean(np.abs(np.fft.rfft(segs * win, axis=1)) ** 2, axis=0)
        err = 10 * np.log10(G[inside] / spectrum.spatial(n[inside]))
        assert abs(np.median(err)) <= 1.0
    # the increments at the joints are drawn from the same distribution as everywhere
    dz = np.diff(z)
    at_joints = dz[np.arange(1, joints + 1) * stream.block - 1]
    assert np.std(at_joints) == pytest.approx(np.std(dz), rel=0.5)


def test_stream_memory_is_constant():
    stream = RoadStream(RoadSpectrum.from_class('C'), 0.05, seed=1)
    bound = stream.kernel.nbytes + stream._H.nbytes + 2 * stream.block * 8
    sizes = []
    for k in range(40):
        stream.next(3 * stream.block // 2 if k % 3 == 0 else 1000)
        sizes.append(stream.nbytes)
    assert max(sizes) <= bound


@pytest.mark.parametrize('method', METHODS)
def test_generation_is_seeded_and_reproducible(method):
    spectrum = RoadSpectrum.from_class('C')
    a = generate(spectrum, 300.0, 0.05, method=method, seed=42).elevation
    b = generate(spectrum, 300.0, 0.05, method=method, seed=42).elevation
    c = generate(spectrum, 300.0, 0.05, method=method, seed=43).elevation
    np.testing.assert_array_equal(a, b)
    assert np.corrcoef(a, c)[0, 1] < 0.5


def test_moving_average_response_is_the_dft_of_the_box():
    m, dx = 25, 0.01
    n = np.fft.rfftfreq(4000, dx)
    box = np.zeros(4000)
    box[np.r_[0:m // 2 + 1, 4000 - m // 2:4000]] = 1.0 / m          # centred, circular
    np.testing.assert_allclose(moving_average_response(n, m, dx), np.fft.rfft(box).real, atol=1e-12)


def test_harmonic_envelope_is_the_circular_moving_average():
    spectrum = RoadSpectrum.from_class('D')
    plain = generate(spectrum, 200.0, 0.01, method='harmonic', seed=3).elevation
    env = generate(spectrum, 200.0, 0.01, method='harmonic', seed=3, envelope_m=0.25).elevation
    m = 25
    padded = np.concatenate([plain[-(m // 2):], plain, plain[:m // 2]])
    ref = np.convolve(padded, np.ones(m) / m, mode='valid')
    np.testing.assert_allclose(env, ref, atol=1e-12 * np.abs(plain).max())


def test_stream_envelope_is_the_moving_average_of_the_plain_road():
    spectrum = RoadSpectrum.from_class('D')
    plain = RoadStream(spectrum, 0.01, seed=8).next(200_000)
    env = RoadStream(spectrum, 0.01, seed=8, envelope_m=0.25).next(200_000)
    ref = np.convolve(plain, np.ones(25) / 25, mode='same')
    inner = slice(100, -100)
    assert np.abs(env[inner] - ref[inner]).max() < 1e-3 * np.std(plain)
    assert np.std(env) < np.std(plain)


def test_fast_length_is_scipys_next_fast_len():
    """The FFT lengths of the road filter (numpy's FFT here) are the ones scipy.fft chose."""
    import scipy.fft

    from road_profile.synthesis import fast_length
    lengths = [*range(1, 5000), *range(999_000, 1_001_000, 7), 2 ** 31 - 1, 3 ** 19 + 1, 10 ** 12 + 39]
    assert [fast_length(n) for n in lengths] == [scipy.fft.next_fast_len(n, real=True) for n in lengths]
