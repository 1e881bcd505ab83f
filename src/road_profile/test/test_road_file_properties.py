"""Property tests of the profile-file chain: any text is a profile or one ValueError line naming
the file; a profile that is read holds exactly the numbers written (against Python's own float
parsing of the rows); what is processed, fitted and driven is finite or refused.
"""

from __future__ import annotations

import math
import warnings

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from road_profile import measured, roads
from road_profile.analysis import analyze_road
from road_profile.fit import fit_profile
from road_profile.limits import MAX_ROAD_SAMPLES
from road_profile.measured import load_measured_road, process_profile, read_profile
from road_profile.roads import profile_road

FAST = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])
SLOW = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                       HealthCheck.function_scoped_fixture])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr),
                    st.integers(-10 ** 6, 10 ** 6).map(str),
                    st.sampled_from(['nan', 'inf', '-inf', '1e308', '1e309', '-1e308', '1e-320', '0x10', '1,5', '',
                                     'abc', '1e', '1_0', '٣', '0.25', '1.0', '2.0', '#', '1 2']))
header = st.sampled_from(['', 'distance_m,elevation_m', 'distance_mm,elevation_mm', 'distance_m,elevation_mm',
                          'elevation_m,distance_m', 'distance_m,distance_m', 'x,y', 'distance_m',
                          'distance_m elevation_m', '# comment', 'distance_m,elevation_m,extra'])
separator = st.sampled_from([',', ' ', '\t', ', ', ';'])
rows = st.lists(st.tuples(numbers, numbers), max_size=12)


def _text(head, sep, body):
    return '\n'.join(([head] if head else []) + [f'{a}{sep}{b}' for a, b in body]) + '\n'


def _write(tmp_path_factory, text: str):
    path = tmp_path_factory.mktemp('p') / 'road.csv'
    path.write_text(text, encoding='utf-8')
    return path


def _one_line(exc, path):
    message = str(exc)
    assert '\n' not in message and str(path) in message and len(message) < 800, message


@FAST
@given(header, separator, rows)
def test_any_profile_text_is_a_profile_or_one_line(tmp_path_factory, head, sep, body):
    path = _write(tmp_path_factory, _text(head, sep, body))
    try:
        profile = read_profile(path)
    except ValueError as exc:
        _one_line(exc, path)
        return
    assert np.all(np.isfinite(profile.distance)) and np.all(np.isfinite(profile.elevation))
    assert profile.distance.size >= 2 and np.all(np.diff(profile.distance) > 0)


@FAST
@given(st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e3, 1e3)), min_size=2, max_size=30),
       st.sampled_from(['m', 'mm']), st.sampled_from([',', ' ']))
def test_profile_holds_the_numbers_written(tmp_path_factory, samples, unit, sep):
    """The reference: Python's float() of each written number, in the header's unit."""
    samples = sorted(dict(samples).items())
    assume(len(samples) >= 2)
    head = f'distance_{unit}{sep}elevation_{unit}' if sep == ',' else ''
    path = _write(tmp_path_factory, _text(head, sep, [(repr(x), repr(z)) for x, z in samples]))
    profile = read_profile(path, None if head else unit)
    scale = {'m': 1.0, 'mm': 1e-3}
    x = [float(repr(a)) * (scale[unit] if head else 1.0) for a, _ in samples]
    z = [float(repr(b)) * scale[unit] for _, b in samples]
    assert profile.distance.tolist() == x and profile.elevation.tolist() == z


profile_values = st.lists(st.floats(-1e300, 1e300, allow_subnormal=True), min_size=2, max_size=400)


@SLOW
@given(profile_values, st.sampled_from([1e-9, 1e-3, 0.25, 1.0, 1000.0, 1e6]),
       st.one_of(st.none(), st.sampled_from([1e-12, 1e-3, 0.05, 0.3, 10.0, 1e5])),
       st.one_of(st.none(), st.sampled_from([1e-3, 0.5, 91.0, 1e6])))
def test_processed_and_fitted_profile_is_finite_or_refused(tmp_path_factory, z, dx, resample, highpass):
    # a resampled road of more than a million samples is legitimate, but slow for a unit test
    assume(resample is None or len(z) * dx / resample < 1e6)
    path = _write(tmp_path_factory, 'distance_m,elevation_m\n' + ''.join(
        f'{i * dx!r},{v!r}\n' for i, v in enumerate(z)))
    try:
        road = load_measured_road(path, dx=resample, highpass_m=highpass)
    except ValueError as exc:
        _one_line(exc, path) if str(path) in str(exc) else None
        assert '\n' not in str(exc)
        return
    assert road.elevation.size <= MAX_ROAD_SAMPLES
    assert np.all(np.isfinite(road.elevation)) and math.isfinite(road.dx) and road.dx > 0
    for key, value in road.info.items():
        if isinstance(value, float):
            assert math.isfinite(value), (key, value)
    try:
        result = analyze_road(road)
    except ValueError as exc:
        assert '\n' not in str(exc)
        return
    _assert_finite(result)


def _assert_finite(value, where='result'):
    if isinstance(value, dict):
        for k, v in value.items():
            _assert_finite(v, f'{where}.{k}')
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _assert_finite(v, f'{where}[{i}]')
    elif isinstance(value, float):
        assert math.isfinite(value), where
    else:
        assert value is None or isinstance(value, (str, int, bool)), (where, value)


@SLOW
@given(st.lists(st.floats(-1e200, 1e200), min_size=0, max_size=3000), st.floats(1e-6, 1e4),
       st.sampled_from(['third-octave', 'octave']))
def test_fit_of_any_finite_profile_is_finite_or_refused(z, dx, bands):
    z = np.asarray(z, dtype=float)
    try:
        fit = fit_profile(z, dx, bands=bands)
    except ValueError as exc:
        assert '\n' not in str(exc)
        return
    _assert_finite(fit.as_dict())
    assert fit.fit.gd_n0 > 0 and fit.fit.gd_n0_w2 > 0


def test_resampling_is_refused_before_it_allocates(tmp_path):
    path = tmp_path / 'road.csv'
    path.write_text('distance_m,elevation_m\n0,0\n1000,0.01\n2000,0\n', encoding='utf-8')
    with pytest.raises(ValueError, match='more than the'):
        process_profile(read_profile(path), dx=1e-9)
    with pytest.raises(ValueError, match='spacing must be > 0'):
        process_profile(read_profile(path), dx=float('nan'))


def test_huge_and_binary_profile_files_are_refused(tmp_path):
    huge = tmp_path / 'huge.csv'
    with open(huge, 'wb') as f:
        f.truncate(measured.MAX_FILE_BYTES + 1)
    with pytest.raises(ValueError, match='more than the'):
        read_profile(huge)
    binary = tmp_path / 'bin.csv'
    binary.write_bytes(b'\xff\xfe\x00\x01' * 8)
    with pytest.raises(ValueError, match='not a text file'):
        read_profile(binary)
    with pytest.raises(OSError):
        read_profile(tmp_path / 'missing.csv')


def test_millimeters_read_as_meters_are_refused_quickly(tmp_path):
    """The shipped road's distances in mm under a distance_m header: 544 km at 250 m spacing."""
    shipped = read_profile(measured.default_measured_road())
    path = tmp_path / 'mm.csv'
    measured.write_profile(path, shipped.distance * 1000.0, shipped.elevation * 1000.0)
    with pytest.raises(ValueError) as info:
        profile_road(path)
    assert '\n' not in str(info.value)


def test_parse_road_spellings():
    for text in ('iso:', 'iso:Z', 'ISO:cc', 'iso:C ', ''):
        try:
            source = roads.parse_road(text)
        except ValueError as exc:
            assert '\n' not in str(exc)
        else:
            assert source.kind == 'iso' and source.what in 'ABCDEFGH'


def test_no_runtime_warning_escapes_profile_reading(tmp_path):
    """Numbers at the edge of the doubles: refused or read, without an overflow warning."""
    path = tmp_path / 'edge.csv'
    path.write_text('distance_m,elevation_m\n-1.7e308,1e308\n1.7e308,-1e308\n', encoding='utf-8')
    with warnings.catch_warnings():
        warnings.simplefilter('error', RuntimeWarning)
        try:
            load_measured_road(path)
        except ValueError as exc:
            assert '\n' not in str(exc)
