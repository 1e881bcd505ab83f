"""``ridecomfort evaluate`` end to end (subprocess): the JSON contract, multi-axis records, and
every kind of bad input as one line on stderr with exit status 2, never a traceback."""

import json
import math

import clitest
import numpy as np
import pytest

G = 9.80665
CONTRACT = {'fs_hz', 'duration_s', 'aw', 'mtvv', 'vdv', 'crest_factor', 'comfort', 'weighting'}

def run(*args):
    return clitest.run('evaluate', *args, timeout=120)


def write_csv(path, header, *columns, fmt='%.9g'):
    np.savetxt(path, np.column_stack(columns), delimiter=',', header=header, comments='', fmt=fmt)
    return path


def sine_record(tmp_path, fs=200.0, seconds=30.0, f0=5.0, amplitude=1.0, name='ride.csv'):
    t = np.arange(int(fs * seconds)) / fs
    return t, write_csv(tmp_path / name, 'time_s,accel_m_s2', t, G + amplitude * np.sin(2 * np.pi * f0 * t))


def assert_input_error(proc, *fragments):
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('ridecomfort evaluate: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_json_contract(tmp_path):
    _, path = sine_record(tmp_path, amplitude=0.8)
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert CONTRACT <= set(r)
    assert r['weighting'] == 'Wk' and r['fs_hz'] == 200.0 and r['duration_s'] == 30.0
    assert r['aw'] == pytest.approx(1.039 * 0.8 / math.sqrt(2), rel=0.01)    # Table 3, 5 Hz: 0.588
    assert r['comfort'] == ['a little uncomfortable', 'fairly uncomfortable']
    assert r['mean'] == pytest.approx(G, abs=1e-3)
    assert r['unweighted_rms'] == pytest.approx(0.8 / math.sqrt(2), rel=1e-3)
    assert r['aw_paper'] == pytest.approx(0.8 / math.sqrt(2), rel=0.02)
    assert r['band_hz'] == [0.5, 80.0] and r['warnings'] == []


def test_plain_output(tmp_path):
    _, path = sine_record(tmp_path)
    proc = run(path)
    assert proc.returncode == 0 and 'a_w' in proc.stdout and 'm/s^2' in proc.stdout and 'comfort' in proc.stdout


def test_named_column_and_weighting(tmp_path):
    fs = 200.0
    t = np.arange(int(fs * 20)) / fs
    path = write_csv(tmp_path / 'lat.csv', 'time_s,seat_y', t, 0.5 * np.sin(2 * np.pi * 1.6 * t))
    assert_input_error(run(path, '--json'), 'no column accel_m_s2', 'seat_y')
    r = json.loads(run(path, '--column', 'seat_y', '--weighting', 'Wd', '--json').stdout)
    assert r['weighting'] == 'Wd' and r['column'] == 'seat_y'
    assert r['aw'] == pytest.approx(0.968 * 0.5 / math.sqrt(2), rel=0.01)     # Table 3 Wd, 1.6 Hz


def test_multi_axis(tmp_path):
    fs = 200.0
    t = np.arange(int(fs * 30)) / fs
    x, y, z = 0.3 * np.sin(2 * np.pi * 1.6 * t), 0.2 * np.sin(2 * np.pi * 1.0 * t), G + 0.8 * np.sin(2 * np.pi * 5 * t)
    path = write_csv(tmp_path / 'xyz.csv', 'time_s,accel_x_m_s2,accel_y_m_s2,accel_z_m_s2', t, x, y, z)
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert CONTRACT <= set(r) and set(r['axes']) == {'x', 'y', 'z'}
    expected = math.sqrt((1.4 * 0.968 * 0.3) ** 2 / 2 + (1.4 * 1.011 * 0.2) ** 2 / 2 + (1.039 * 0.8) ** 2 / 2)
    assert r['aw'] == pytest.approx(expected, rel=0.01)
    assert r['weighting'] == {'x': 'Wd', 'y': 'Wd', 'z': 'Wk'}
    r1 = json.loads(run(path, '--axis-factors', '1,1,1', '--json').stdout)
    assert r1['axis_factors'] == {'x': 1.0, 'y': 1.0, 'z': 1.0} and r1['aw'] < r['aw']
    assert_input_error(run(path, '--weighting', 'Wk'), '--weighting applies to one column')


def test_samples_out_of_order_are_put_in_place_and_said(tmp_path):
    t, path = sine_record(tmp_path)
    reference = json.loads(run(path, '--json').stdout)
    lines = path.read_text().splitlines()
    lines[101], lines[102] = lines[102], lines[101]            # samples 100 and 101 swapped
    path.write_text('\n'.join(lines) + '\n')
    r = json.loads(run(path, '--json').stdout)
    assert r['aw'] == pytest.approx(reference['aw'], rel=1e-12) and r['samples'] == t.size
    assert r['stamps']['out_of_order'] == 1 and r['stamps']['out_of_order_dropped'] == 0
    assert any('1 samples arrived out of order: 1 put in place' in w for w in r['warnings'])


def test_a_gap_is_read_across_and_counted(tmp_path):
    """A 0.5 s gap (100 samples at 200 Hz): read across, nothing filled in; duration_s + the
    gap time is the span."""
    fs = 200.0
    t = np.arange(int(fs * 30)) / fs
    t[3000:] += 0.5
    path = write_csv(tmp_path / 'gap.csv', 'time_s,accel_m_s2', t, G + np.sin(2 * np.pi * 5 * t))
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    st = r['stamps']
    assert r['fs_hz'] == fs and r['samples'] == t.size and r['duration_s'] == pytest.approx(30.0)
    assert st['gaps'] == 1 and st['gap_time_s'] == pytest.approx(0.5, abs=1e-9)
    assert r['duration_s'] + st['gap_time_s'] == pytest.approx(t[-1] - t[0] + 1 / fs, abs=1e-9) == st['span_s']
    assert any('1 gap (0.500 s in all' in w and 'read across' in w for w in r['warnings'])
    assert r['aw'] == pytest.approx(1.039 / math.sqrt(2), rel=0.01)            # Table 3, 5 Hz


def test_nan_and_unreadable_values(tmp_path):
    _, path = sine_record(tmp_path)
    lines = path.read_text().splitlines()
    lines[50] = lines[50].split(',')[0] + ',nan'
    path.write_text('\n'.join(lines) + '\n')
    assert_input_error(run(path), f'{path}:51:', 'not a finite number')
    lines[50] = lines[50].split(',')[0] + ',abc'
    path.write_text('\n'.join(lines) + '\n')
    assert_input_error(run(path), f'{path}:51:', "cannot read 'abc'")


def test_short_record(tmp_path):
    _, path = sine_record(tmp_path, seconds=0.6)
    assert_input_error(run(path), 'shorter than the 1 s running-RMS window')


def test_small_jitter_is_resampled_and_said(tmp_path):
    fs = 200.0
    t = np.arange(int(fs * 30)) / fs
    tj = t + np.random.default_rng(0).uniform(-0.08, 0.08, t.size) / fs
    path = write_csv(tmp_path / 'jitter.csv', 'time_s,accel_m_s2', tj, G + np.sin(2 * np.pi * 5 * tj))
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert any('resampled' in w for w in r['warnings'])
    assert r['fs_hz'] == pytest.approx(fs, rel=1e-6)
    assert r['aw'] == pytest.approx(1.039 / math.sqrt(2), rel=0.01)


def test_large_jitter_is_resampled_and_said(tmp_path):
    fs = 200.0
    t = np.arange(int(fs * 30)) / fs
    tj = t + np.random.default_rng(0).uniform(-0.4, 0.4, t.size) / fs
    path = write_csv(tmp_path / 'irregular.csv', 'time_s,accel_m_s2', tj, G + np.sin(2 * np.pi * 5 * tj))
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r['stamps']['resampled'] and r['stamps']['resample_method'] == 'grid'
    assert r['fs_hz'] == pytest.approx(fs, rel=1e-4) and r['stamps']['gaps'] == 0
    assert r['stamps']['jitter'] == pytest.approx(0.8 / math.sqrt(12), rel=0.05)     # uniform +-0.4 periods
    assert any('resampled' in w and 'jitter' in w for w in r['warnings'])
    assert r['aw'] == pytest.approx(1.039 / math.sqrt(2), rel=0.01)


def test_low_sample_rate_computes_the_available_band_and_says_so(tmp_path):
    _, path = sine_record(tmp_path, fs=100.0, f0=5.0)
    proc = run(path, '--json')
    assert proc.returncode == 0, proc.stderr
    r = json.loads(proc.stdout)
    assert r['band_hz'][1] < 50 and any('too low for the 0.5-80 Hz band' in w for w in r['warnings'])
    assert r['aw'] == pytest.approx(1.039 / math.sqrt(2), rel=0.01)


def test_missing_file_and_bad_header(tmp_path):
    assert_input_error(run(tmp_path / 'nope.csv'), 'nope.csv')
    path = tmp_path / 'header.csv'
    path.write_text('t,a\n0,1\n0.01,2\n')
    assert_input_error(run(path, '--column', 'a'), 'no time_s column')
