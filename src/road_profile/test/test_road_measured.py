"""Measured profiles: the shipped road and its attribution, the file formats, the ISO 8608
pre-processing against closed forms, and the front-wheel sampler."""

from pathlib import Path

import numpy as np
import pytest

from road_profile.measured import (
    Profile,
    default_measured_road,
    implausibility,
    load_measured_road,
    process_profile,
    read_profile,
    write_profile,
)
from road_profile.wheel_inputs import front_wheel_input

SHARED = Path('/work/shared/data')


def test_the_shipped_road_is_the_reference_file_with_its_attribution():
    path = default_measured_road()
    assert path.is_file()
    x, z = np.loadtxt(path).T
    assert x.size == 2177 and x[0] == 478.0 and z[0] == 583.137
    assert np.allclose(np.diff(x), 0.25)
    note = (path.parent / 'measured_road_profile_1.README.md').read_text(encoding='utf-8')
    for line in ('F. Sroubek, M. Sorel, J. Zak, "Precise International Roughness Index Calculation",',
                 'Int. J. Pavement Res. Technol. (2021), doi:10.1007/s42947-021-00097-z.',
                 'Distributed under the MIT License, Copyright (c) 2023 Michal Šorel, Filip Šroubek.'):
        assert line in note
    if (SHARED / 'measured_road_profile_1.txt').is_file():
        assert path.read_bytes() == (SHARED / 'measured_road_profile_1.txt').read_bytes()
        section = (SHARED / 'README.md').read_text(encoding='utf-8').split('## measured_road_profile_1.txt')[1]
        assert section.strip() in note


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text, encoding='utf-8')
    return p


def test_header_units_and_headerless_text_read_alike(tmp_path):
    x = np.arange(6) * 0.25
    z = np.array([0.0, 1.0, -2.0, 0.5, 0.25, 3.0]) * 1e-3
    m = write(tmp_path, 'm.csv', 'distance_m,elevation_m\n' + ''.join(f'{a},{b}\n' for a, b in zip(x, z)))
    mm = write(tmp_path, 'mm.csv', '# a comment\n\nelevation_mm, distance_mm ,note\n'
               + ''.join(f'{b * 1e3},{a * 1e3},x\n' for a, b in zip(x, z)))
    txt = write(tmp_path, 'p.txt', ''.join(f'{a:.4f}\t {b:.6f}\n' for a, b in zip(x, z)) + '\n')
    txt_mm = write(tmp_path, 'p_mm.txt', ''.join(f'{a:.4f} {b * 1e3:.3f}\n' for a, b in zip(x, z)))
    for p, unit in ((m, None), (mm, None), (txt, None), (txt_mm, 'mm')):
        prof = read_profile(p, elevation_unit=unit)
        np.testing.assert_allclose(prof.distance, x, atol=1e-12)
        np.testing.assert_allclose(prof.elevation, z, atol=1e-12)
    assert read_profile(mm).units == {'distance': 'mm', 'elevation': 'mm'} and read_profile(mm).header
    with pytest.raises(ValueError, match='header gives the elevation in m'):
        read_profile(m, elevation_unit='mm')


@pytest.mark.parametrize('text, message', [
    ('', r'empty file'),
    ('# only a comment\n\n', r'empty file'),
    ('distance_m,elevation_m\n', r'a header \(line 1\) but no data'),
    ('0 0\n1\n2 0\n', r'line 2: expected 2 columns'),
    ('0 0\n1 0 5\n', r'line 2: expected 2 columns'),
    ('0 0\n0.25 abc\n', r"line 2: elevation 'abc' is not a number"),
    ('0,0\nx,1\n', r"line 2: distance 'x' is not a number"),
    ('0 0\n0.25 nan\n', r'line 2: elevation is nan, not a finite number'),
    ('0 0\n\n# c\n0.25 inf\n', r'line 4: elevation is inf, not a finite number'),
    ('0 0\n0.5 0\n0.25 0\n', r'line 3: distance 0.25 m is less than 0.5 m on line 2'),
    ('0 0\n0.25 0\n0.25 1\n', r'line 3: duplicate distance 0.25 m \(line 2 has it too\)'),
    ('x,y\n0,0\n', r'line 1: the header needs a distance_m'),
    ('0 0\n', r'only 1 sample'),
])
def test_bad_files_name_the_file_and_line(tmp_path, text, message):
    p = write(tmp_path, 'bad.txt', text)
    with pytest.raises(ValueError, match=message) as info:
        read_profile(p)
    assert str(p) in str(info.value) and '\n' not in str(info.value)


def test_detrending_removes_exactly_the_mean_and_the_grade():
    x = 100.0 + np.arange(4001) * 0.25
    s = np.sin(2 * np.pi * x / 7.3) * 2e-3 + np.cos(2 * np.pi * x / 31.0) * 5e-3
    # remove from s its own least-squares line, so that s is what detrending must return
    s -= np.polyval(np.polyfit(x, s, 1), x)
    prof = Profile(distance=x, elevation=s + 583.0 + 0.031 * (x - 100.0), source='t', units={}, header=False)
    road = process_profile(prof)
    np.testing.assert_allclose(road.elevation, s, atol=1e-10)
    assert road.info['grade_percent'] == pytest.approx(3.1, rel=1e-9)
    assert road.info['resampled'] is None and road.dx == 0.25
    np.testing.assert_allclose(road.distance, x)


def test_non_uniform_spacing_is_resampled_and_reported():
    rng = np.random.default_rng(5)
    x = np.cumsum(0.1 + rng.uniform(-0.03, 0.03, 3000))
    f = lambda t: 1e-2 * np.sin(2 * np.pi * t / 20.0)            # noqa: E731
    road = process_profile(Profile(distance=x, elevation=f(x), source='t', units={}, header=False), dx=0.1)
    info = road.info['resampled']
    assert info['from_samples'] == 3000 and info['to_samples'] == road.elevation.size
    assert road.distance[-1] <= x[-1] and x[-1] - road.distance[-1] < 0.1
    assert info['end_not_covered_m'] == pytest.approx(x[-1] - road.distance[-1])
    expected = f(road.distance)
    expected -= np.polyval(np.polyfit(road.distance, expected, 1), road.distance)
    # linear interpolation error bound h^2/8 max|f''|
    bound = 0.13 ** 2 / 8 * 1e-2 * (2 * np.pi / 20.0) ** 2
    assert np.abs(road.elevation - expected).max() < 2 * bound


def test_highpass_removes_the_long_waves_only():
    x = np.arange(40001) * 0.1
    long_wave, short_wave = np.sin(2 * np.pi * x / 1000.0), np.sin(2 * np.pi * x / 10.0)
    road = process_profile(Profile(distance=x, elevation=long_wave + short_wave, source='t', units={},
                                   header=False), highpass_m=91.0)
    inner = slice(5000, -5000)
    # Butterworth order 2 forward and backward: |H|^2 = r^4 / (1 + r^4), r = n / n_c (bilinear)
    warp = lambda n: np.tan(np.pi * n * 0.1)                       # noqa: E731
    gain = lambda n: (warp(n) / warp(1 / 91.0)) ** 4 / (1 + (warp(n) / warp(1 / 91.0)) ** 4)  # noqa: E731
    got = road.elevation
    # project on the two waves in the interior
    A = np.column_stack([long_wave, short_wave])[inner]
    coef = np.linalg.lstsq(A, got[inner] - got[inner].mean(), rcond=None)[0]
    assert coef[1] == pytest.approx(gain(0.1), abs=1e-3)
    assert abs(coef[0]) < 0.05 and gain(1 / 1000.0) < 1e-4
    assert np.abs(got[inner] - got[inner].mean() - A @ coef).max() < 0.02
    with pytest.raises(ValueError, match='high-pass wavelength'):
        process_profile(Profile(distance=x, elevation=long_wave, source='t', units={}, header=False), highpass_m=0.1)


def test_mm_read_as_m_is_implausible_and_the_shipped_road_is_not(tmp_path):
    road = load_measured_road()
    assert implausibility(road, 4e-5) is None
    x, z = np.loadtxt(default_measured_road()).T
    p = write(tmp_path, 'mm.txt', ''.join(f'{a} {b * 1000}\n' for a, b in zip(x, z)))
    bad = load_measured_road(p)
    why = implausibility(bad, 40.0)
    assert why and 'implausible' in why and 'mm' in why and str(p) in why
    assert load_measured_road(p, elevation_unit='mm').range_m == pytest.approx(road.range_m)


def test_write_then_read_round_trip(tmp_path):
    x = np.arange(1001) * 0.01
    z = np.random.default_rng(1).normal(size=x.size) * 1e-3
    write_profile(tmp_path / 'r.csv', x, z)
    assert (tmp_path / 'r.csv').read_text().splitlines()[0] == 'distance_m,elevation_m'
    prof = read_profile(tmp_path / 'r.csv')
    np.testing.assert_allclose(prof.distance, x, atol=1e-6)
    np.testing.assert_allclose(prof.elevation, z, rtol=1e-9)


def test_front_wheel_reads_the_piecewise_linear_road():
    distance = np.array([0.0, 10.0, 20.0, 30.0])
    elevation = np.array([0.0, 1.0, -1.0, 0.0])
    q = front_wheel_input(distance, elevation, speed=4.0, fs=1.0)
    # x_k = 4 k: 0, 4, 8 on the first leg (slope 0.1), 12, 16, 20 on the second (slope -0.2), 24, 28
    np.testing.assert_allclose(q, [0.0, 0.4, 0.8, 0.6, -0.2, -1.0, -0.6, -0.2], atol=1e-15)
    a = front_wheel_input(distance, elevation, 4.0, 1.0, n_samples=3)
    b = front_wheel_input(distance, elevation, 4.0, 1.0, n_samples=5, first_sample=3)
    np.testing.assert_array_equal(np.concatenate([a, b]), q)
    np.testing.assert_allclose(front_wheel_input(distance, elevation, 4.0, 1.0, n_samples=2, start_m=5.0),
                               [0.5, 0.9])
    with pytest.raises(ValueError, match='the road ends at 30 m'):
        front_wheel_input(distance, elevation, 4.0, 1.0, n_samples=9)
    for speed, fs in ((0.0, 1.0), (-3.0, 1.0), (4.0, 0.0)):
        with pytest.raises(ValueError, match='must be > 0'):
            front_wheel_input(distance, elevation, speed, fs)
