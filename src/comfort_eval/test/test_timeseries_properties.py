"""Property tests of acceleration CSVs: any text is a record or one ValueError line naming the
file; a record read holds the numbers written (against Python's float() of each cell); the
evaluation of what is read is finite numbers or a refusal.
"""

from __future__ import annotations

import math

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from comfort_eval import evaluator, metrics, timeseries
from comfort_eval.timeseries import read_csv

FAST = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
SLOW = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])

cells = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10 ** 4, 10 ** 4).map(str),
                  st.sampled_from(['', 'nan', 'inf', '1e308', '-1e308', '1e309', 'x', ' 1 ', '0x1', '1;2', '"1"']))
headers = st.sampled_from(['time_s,accel_m_s2', 'time_s,x,y,z', 'accel_m_s2,time_s', 'time_s', 'time,accel',
                           'time_s,accel_m_s2,accel_m_s2', '# comment\ntime_s,accel_m_s2', '', 'time_s;accel_m_s2'])


def _write(tmp_path_factory, text: str):
    path = tmp_path_factory.mktemp('c') / 'accel.csv'
    path.write_text(text, encoding='utf-8')
    return path


@FAST
@given(headers, st.lists(st.lists(cells, min_size=1, max_size=4), max_size=10))
def test_any_csv_text_is_a_record_or_one_line(tmp_path_factory, head, body):
    path = _write(tmp_path_factory, head + '\n' + '\n'.join(','.join(r) for r in body) + '\n')
    try:
        record = read_csv(path)
    except ValueError as exc:
        assert '\n' not in str(exc) and str(path) in str(exc), str(exc)
        return
    assert math.isfinite(record.fs) and record.fs > 0 and math.isfinite(record.t0)
    for values in record.columns.values():
        assert values.size >= 2 and np.all(np.isfinite(values))


@FAST
@given(st.floats(1.0, 1e4), st.floats(-1e6, 1e6), st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=50))
def test_record_holds_the_numbers_written(tmp_path_factory, fs, t0, values):
    t = t0 + np.arange(len(values)) / fs
    assume(np.all(np.diff(t) > 0))
    path = _write(tmp_path_factory, 'time_s,accel_m_s2\n' + ''.join(
        f'{float(a)!r},{v!r}\n' for a, v in zip(t, values)))
    try:
        record = read_csv(path)
    except ValueError as exc:                # rounding of t0 + k/fs can leave stamps irregular
        assert 'irregular' in str(exc) or 'gap' in str(exc), str(exc)
        return
    if not record.notes:                     # not resampled: exactly the cells
        assert record.columns['accel_m_s2'].tolist() == [float(repr(v)) for v in values]
        assert record.t0 == float(repr(float(t[0])))
    written = np.array([float(repr(float(a))) for a in t])
    assert record.fs == pytest.approx((written.size - 1) / (written[-1] - written[0]), rel=1e-6)


time_scales = st.sampled_from([1e-9, 1e-3, 0.01, 1.0, 1e6])
offsets = st.sampled_from([0.0, -1e6, 1e9, 1e15, 1e300])


@SLOW
@given(time_scales, offsets, st.floats(-2e4, 2e4), st.integers(2, 3000), st.sampled_from(['Wk', 'Wd', 'We', 'Wf']))
def test_evaluation_of_any_record_is_finite_or_refused(tmp_path_factory, dt, t0, amplitude, n, weighting):
    k = np.arange(n)
    t = t0 + k * dt
    a = amplitude * np.sin(2 * math.pi * 2.0 * k * dt)
    path = _write(tmp_path_factory, 'time_s,accel_m_s2\n' + ''.join(f'{float(x)!r},{float(v)!r}\n'
                                                                     for x, v in zip(t, a)))
    try:
        record = read_csv(path)
        result = evaluator.evaluate(record.columns['accel_m_s2'], record.fs, weighting).as_dict()
    except ValueError as exc:
        assert '\n' not in str(exc)
        if 'too high' in str(exc) or 'too low' in str(exc):
            assert ('too high' in str(exc)) == (1 / dt > 1e3), str(exc)
        return
    for key in ('aw', 'mtvv', 'vdv', 'peak', 'fs_hz', 'duration_s', 'mean', 'unweighted_rms'):
        assert math.isfinite(result[key]) and result[key] >= 0 or key == 'mean', (key, result[key])
    assert np.max(np.abs(a)) <= metrics.MAX_ABS_ACCELERATION * (1 + 1e-12)


def test_huge_file_is_refused_before_reading(tmp_path):
    path = tmp_path / 'huge.csv'
    with open(path, 'wb') as f:
        f.truncate(timeseries.MAX_FILE_BYTES + 1)
    with pytest.raises(ValueError, match='more than the'):
        read_csv(path)


def test_values_near_the_largest_double_are_refused(tmp_path):
    path = tmp_path / 'big.csv'
    path.write_text('time_s,accel_m_s2\n' + ''.join(f'{k / 1000!r},{(-1) ** k * 1.7e308!r}\n' for k in range(3000)))
    record = read_csv(path)
    with pytest.raises(ValueError, match='beyond'):
        evaluator.evaluate(record.columns['accel_m_s2'], record.fs)
    with pytest.raises(ValueError, match='beyond'):
        evaluator.evaluate_axes({'z': record.columns['accel_m_s2']}, record.fs)
