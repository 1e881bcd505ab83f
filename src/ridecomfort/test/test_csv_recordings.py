"""``ridecomfort evaluate`` of CSVs as phones and data loggers write them: their own headers and
separators, time in ms or ns, irregular stamps, gravity on another axis, accelerations in g, a
sample counter instead of a time column. Known answers: ISO 2631-1 Table 3 at the signal's
frequencies; and the reader's invariance to the way the same record is written (property
tests, derandomized)."""

from __future__ import annotations

import contextlib
import io
import json
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from comfort_eval.timeseries import read_csv

G = 9.80665
#: ISO 2631-1 Table 3, W_k (x 1000 / 1000) at the signal's frequencies.
WK = {1.0: 0.482, 1.6: 0.494, 2.5: 0.631, 4.0: 0.967}
PARTS = ((0.3, 1.0), (0.25, 1.6), (0.2, 2.5), (0.35, 4.0))      # vertical: (amplitude m/s^2, Hz)
AW = math.sqrt(sum((WK[f] * a) ** 2 / 2 for a, f in PARTS))
DERANDOMIZED = settings(max_examples=40, deadline=None, derandomize=True,
                        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])


def vertical(t):
    return sum(a * np.sin(2 * np.pi * f * t + 0.4 * i) for i, (a, f) in enumerate(PARTS))


def horizontal(t):
    return 0.15 * np.sin(2 * np.pi * 1.25 * t), 0.1 * np.sin(2 * np.pi * 0.8 * t + 1.0)


def evaluate(path, *args):
    """``ridecomfort evaluate PATH ARGS --json`` in this process: (status, result or None, stderr)."""
    from ridecomfort.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(['evaluate', str(path), *map(str, args), '--json'])
        except SystemExit as exc:
            status = exc.code
    return status, (json.loads(out.getvalue()) if status == 0 else None), err.getvalue()


def ok(path, *args):
    status, result, err = evaluate(path, *args)
    assert status == 0, err
    return result


def phone_stamps(seconds=90.0, seed=0):
    """A phone's sensor events at about 17 Hz: steps of 1 to 121 ms, independent (no grid)."""
    rng = np.random.default_rng(seed)
    steps = np.clip(rng.gamma(4.0, 0.059 / 4.0, int(seconds * 30)), 0.001, 0.121)
    t = np.cumsum(steps)
    return t[t < seconds]


#: What a 17 Hz phone with steps up to 121 ms carries: the body's bounce, up to 2.5 Hz.
PHONE_PARTS = PARTS[:3]


def test_a_phone_upright_on_the_dashboard_phyphox_csv(tmp_path):
    """phyphox's "Acceleration with g" export (quoted header, 1.234E0 numbers), the phone upright
    (gravity on its +y, the screen facing back: its z along the car's x), stamped as its sensor
    delivered: resampled, the vertical found, a_w as Table 3 says within 2 %."""
    t = phone_stamps()
    hx, hy = horizontal(t)
    bounce = sum(a * np.sin(2 * np.pi * f * t + 0.4 * i) for i, (a, f) in enumerate(PHONE_PARTS))
    x, y, z = -hy, G + bounce, hx                              # the phone's axes in the car
    path = tmp_path / 'Raw Data.csv'
    with open(path, 'w') as fh:
        fh.write('"Time (s)","Acceleration x (m/s^2)","Acceleration y (m/s^2)","Acceleration z (m/s^2)",'
                 '"Absolute acceleration (m/s^2)"\n')
        for row in zip(t, x, y, z, np.sqrt(x * x + y * y + z * z)):
            fh.write(','.join(f'{v:.9E}' for v in row) + '\n')
    r = ok(path)
    assert r['columns'] == {'x': 'Acceleration x (m/s^2)', 'y': 'Acceleration y (m/s^2)',
                            'z': 'Acceleration z (m/s^2)'}
    assert r['vertical']['axis'] == '+y' and r['time_column'] == 'Time (s)' and r['time_unit'] == 's'
    st_ = r['stamps']
    assert st_['resampled'] and st_['resample_method'] == 'cubic' and st_['rate_method'] == 'mean rate'
    assert r['fs_hz'] == pytest.approx((t.size - 1) / (t[-1] - t[0]), rel=1e-3)
    assert r['axes']['z']['aw'] == pytest.approx(math.sqrt(sum((WK[f] * a) ** 2 / 2 for a, f in PHONE_PARTS)),
                                                  rel=0.02)
    assert r['axes']['z']['interpolation'] == 4                 # 17 Hz: the low-rate path
    text = ' | '.join(r['warnings'])
    assert 'not on a uniform grid' in text and 'cubic spline' in text and "sensor's +y" in text
    assert 'too low for the 0.5-80 Hz band' in text


def uniform_record(fs=100.0, seconds=40.0):
    t = np.arange(int(fs * seconds)) / fs
    hx, hy = horizontal(t)
    return t, np.column_stack([hx, hy, G + vertical(t)])


@pytest.mark.parametrize('style', ['ms-guessed', 'ms-given', 'semicolon-decimal-comma', 'sensor-logger'])
def test_loggers_time_columns_and_separators(tmp_path, style):
    t, acc = uniform_record()
    path = tmp_path / f'{style}.csv'
    args = []
    if style.startswith('ms'):
        name = 'time' if style == 'ms-guessed' else 'timestamp'
        lines = [f'{name},ax,ay,az'] + [f'{int(round(1000 * ti))},{a:.6f},{b:.6f},{c:.6f}' for ti, (a, b, c)
                                        in zip(t + 1234.5, acc)]
        args = [] if style == 'ms-guessed' else ['--time-unit', 'ms']
    elif style == 'semicolon-decimal-comma':
        lines = ['"Time (s)";"Acceleration x (m/s^2)";"Acceleration y (m/s^2)";"Acceleration z (m/s^2)"']
        lines += [';'.join(f'{v:.6f}'.replace('.', ',') for v in (ti, *row)) for ti, row in zip(t, acc)]
    else:                                   # Sensor Logger: epoch ns, seconds elapsed, z y x
        lines = ['time,seconds_elapsed,z,y,x']
        lines += [f'{1_700_000_000_000_000_000 + int(round(ti * 1e9))},{ti:.6f},{c:.6f},{b:.6f},{a:.6f}'
                  for ti, (a, b, c) in zip(t, acc)]
    path.write_text('\n'.join(lines) + '\n')
    r = ok(path, *args)
    assert r['fs_hz'] == pytest.approx(100.0, rel=1e-6) and r['samples'] == t.size
    assert r['axes']['z']['aw'] == pytest.approx(AW, rel=0.01)
    assert r['vertical']['axis'] == '+z' and not r['stamps']['resampled']
    if style == 'ms-guessed':
        assert r['time_unit'] == 'ms' and any('read as ms' in w for w in r['warnings'])
    if style == 'sensor-logger':
        assert r['time_column'] == 'seconds_elapsed'


def test_accelerations_in_g(tmp_path):
    t, acc = uniform_record()
    said = tmp_path / 'sensorlog.csv'          # SensorLog (iOS) names its unit
    said.write_text('accelerometerTimestamp_sinceReboot(s),accelerometerAccelerationX(G),'
                    'accelerometerAccelerationY(G),accelerometerAccelerationZ(G)\n'
                    + ''.join(f'{ti:.6f},{a / G:.8f},{b / G:.8f},{c / G:.8f}\n' for ti, (a, b, c) in zip(t, acc)))
    r = ok(said)
    assert r['units'] == 'g' and r['axes']['z']['aw'] == pytest.approx(AW, rel=0.01)
    assert any('the header says the accelerations are in g' in w for w in r['warnings'])
    plain = tmp_path / 'plain.csv'
    plain.write_text('time_s,x,y,z\n' + ''.join(f'{ti:.6f},{a / G:.8f},{b / G:.8f},{c / G:.8f}\n'
                                                for ti, (a, b, c) in zip(t, acc)))
    r = ok(plain)
    assert any('looks like it is in g' in w for w in r['warnings'])
    assert ok(plain, '--units', 'g')['axes']['z']['aw'] == pytest.approx(AW, rel=0.01)


def test_a_logger_with_a_sample_counter_in_g_mounted_tilted(tmp_path):
    """A USB vibration logger's CSV (PicoQuake's layout: '#' metadata lines, a sample count and
    a_x, a_y, a_z in g, gyro in deg/s), the sensor upside down and tilted 20 deg: --columns,
    --sample-rate and --units g give the vertical a_w."""
    fs = 500.0
    t, acc = uniform_record(fs, 30.0)
    roll = math.radians(180.0 - 20.0)
    R = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    sensor = acc @ R / G                                    # f_sensor = R^T f_seat, in g
    path = tmp_path / 'car_vibration.csv'
    with open(path, 'w') as fh:
        fh.write('# PLab PicoQuake Data\n# Config: data_rate = 500.0 Hz, acc_range = 4 g\n')
        fh.write('count,a_x,a_y,a_z,g_x,g_y,g_z\n')
        for i, row in enumerate(sensor):
            fh.write(f'{i},{row[0]:.7f},{row[1]:.7f},{row[2]:.7f},0.1,-0.2,0.3\n')
    r = ok(path, '--columns', 'count,a_x,a_y,a_z', '--sample-rate', fs, '--units', 'g')
    assert r['fs_hz'] == fs and r['vertical']['axis'] == '-z'
    assert r['vertical']['tilt_deg'] == pytest.approx(20.0, abs=0.05)
    assert r['axes']['z']['aw'] == pytest.approx(AW, rel=0.01)
    by_number = ok(path, '--columns', '1,2,3,4', '--sample-rate', fs, '--units', 'g')
    assert by_number['aw'] == r['aw']


def test_bad_csv_options_are_one_line(tmp_path):
    t, acc = uniform_record(seconds=5.0)
    path = tmp_path / 'r.csv'
    path.write_text('time_s,x,y,z\n' + ''.join(f'{ti},{a},{b},{c}\n' for ti, (a, b, c) in zip(t, acc)))
    for args, fragment in ((['--columns', 'time_s,x,y,w'], 'no column w'),
                           (['--columns', 'time_s,x,y'], 'TIME,X,Y,Z'),
                           (['--columns', 'nope,x,y,z'], 'no column nope'),
                           (['--vertical', 'mounting'], '--mounting-rpy'),
                           (['--time-unit', 'h'], 'invalid choice'),
                           (['--column', 'x', '--vertical', 'y'], 'x/y/z records')):
        status, _, err = evaluate(path, *args)
        lines = err.strip().splitlines()
        assert status == 2 and 'Traceback' not in err and fragment in lines[-1], (args, err)


# -- the reader's invariance to how a record is written ---------------------------------------------

SEPARATORS = {',': ',', ';': ';', '\t': '\t'}
TIME_NAMES = {'s': ['time_s', 'Time (s)', 'seconds_elapsed', 't [s]'], 'ms': ['time_ms', 'Time (ms)', 't_ms'],
              'us': ['time_us', 'timestamp (us)'], 'ns': ['time_ns', 'timestamp_ns']}


@DERANDOMIZED
@given(unit=st.sampled_from(sorted(TIME_NAMES)), name_index=st.integers(0, 3), sep=st.sampled_from(sorted(SEPARATORS)),
       decimal_comma=st.booleans(), quoted=st.booleans(), order=st.permutations(['t', 'x', 'y', 'z', 'extra']),
       fs=st.sampled_from([50.0, 100.0, 200.0]), t0=st.floats(0.0, 1e4), named_unit=st.booleans(),
       rows=st.integers(150, 400))
def test_the_same_record_written_any_way_reads_the_same(tmp_path_factory, unit, name_index, sep, decimal_comma,
                                                        quoted, order, fs, t0, named_unit, rows):
    """Separator, decimal comma, quotes, column order, an extra column, the time unit named in the
    header or only given with --time-unit (read_csv's time_unit): the same rate and samples."""
    scale = {'s': 1.0, 'ms': 1e3, 'us': 1e6, 'ns': 1e9}[unit]
    names = TIME_NAMES[unit]
    tname = names[name_index % len(names)] if named_unit else 'time'
    t = t0 + np.arange(rows) / fs
    cols = {'t': t * scale, 'x': 0.1 * np.sin(t), 'y': 0.2 * np.cos(t), 'z': G + 0.3 * np.sin(3 * t),
            'extra': np.full(rows, 42.0)}
    header = {'t': tname, 'x': 'ax', 'y': 'ay', 'z': 'az', 'extra': 'temperature'}
    comma = decimal_comma and sep != ','

    def cell(v):
        text = repr(float(v))
        return text.replace('.', ',') if comma else text

    q = '"' if quoted else ''
    text = sep.join(f'{q}{header[c]}{q}' for c in order) + '\n'
    text += ''.join(sep.join(cell(cols[c][i]) for c in order) + '\n' for i in range(rows))
    path = tmp_path_factory.mktemp('w') / 'r.csv'
    path.write_text(text)
    record = read_csv(path, ['ax', 'ay', 'az'], time_unit='auto' if named_unit else unit)
    assert record.fs == pytest.approx(fs, rel=1e-6) and record.samples == rows
    assert record.time_unit == unit
    for c, name in (('x', 'ax'), ('y', 'ay'), ('z', 'az')):
        assert record.columns[name] == pytest.approx(cols[c], abs=1e-12)


@DERANDOMIZED
@given(time_unit=st.sampled_from(['auto', 's', 'ms', 'us', 'ns']),
       columns=st.one_of(st.none(), st.lists(st.sampled_from(['time_s', 'x', 'y', 'z', '1', '2', '3', '4', '5', 'w']),
                                             min_size=1, max_size=5).map(','.join)),
       sample_rate=st.one_of(st.none(), st.sampled_from(['100', '0', '-5', 'nan', '1e9', 'x'])))
def test_any_csv_option_gives_a_result_or_one_line(tmp_path_factory, time_unit, columns, sample_rate):
    path = tmp_path_factory.mktemp('o') / 'r.csv'
    t, acc = uniform_record(seconds=3.0)
    path.write_text('time_s,x,y,z\n' + ''.join(f'{ti},{a},{b},{c}\n' for ti, (a, b, c) in zip(t, acc)))
    args = ['--time-unit', time_unit]
    if columns is not None:
        args += ['--columns', columns]
    if sample_rate is not None:
        args += ['--sample-rate', sample_rate]
    status, result, err = evaluate(path, *args)
    if status == 0:
        assert math.isfinite(result['aw']) and result['fs_hz'] > 0
    else:
        lines = err.strip().splitlines()
        assert status == 2 and 'Traceback' not in err and lines and 'error:' in lines[-1], err
