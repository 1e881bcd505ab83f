"""``ridecomfort simulate`` through the console script: the result on an ISO road and on the
shipped measured road, a user's own road against the frequency-domain response (a second
method), the time-series files, and bad input."""

import json

from clitest import assert_one_line_error, run
import numpy as np
import pytest

from halfcar_model import frequency
from halfcar_model.vehicle import load_vehicle
from road_profile.measured import default_measured_road

SHIPPED = default_measured_road()

RIDE_KEYS = {'fs_hz', 'duration_s', 'road', 'seat_accel_rms', 'front_deflection_rms', 'rear_deflection_rms',
             'front_deflection_max', 'rear_deflection_max', 'front_rdl_rms', 'rear_rdl_rms', 'front_rdl_max',
             'rear_rdl_max'}


def simulate_json(*args):
    proc = run('simulate', *args, '--json')
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_iso_road_ride():
    r = simulate_json('--road', 'iso:C', '--speed-kmh', 30)
    assert RIDE_KEYS <= set(r)
    assert r['fs_hz'] == 1000 and r['duration_s'] == 60 and r['samples'] == 60_000
    road = r['road']
    assert road['source'] == 'iso:C' and road['generator']['seed'] == 0
    assert road['iso_class_w2'] == 'C' and road['w'] == pytest.approx(2.0, abs=0.15)
    # as long as the ride plus the wheelbase: front wheel from 0 to L + (n - 1) v / fs
    v = 30 / 3.6
    assert road['length_m'] == pytest.approx(load_vehicle().wheelbase + 59_999 * v / 1000)
    assert 0 < r['seat_accel_rms'] < 5 and r['front_deflection_max'] >= r['front_deflection_rms']
    again = simulate_json('--road', 'iso:C', '--speed-kmh', 30, '--duration-s', 60)
    assert again['seat_accel_rms'] == r['seat_accel_rms']                   # seeded
    other = simulate_json('--road', 'iso:C', '--speed-kmh', 30, '--seed', 1)
    assert other['seat_accel_rms'] != r['seat_accel_rms']


def test_measured_road_ride_covers_the_whole_road():
    shipped = SHIPPED
    r = simulate_json('--road', shipped, '--speed-kmh', 36, '--fs', 500)
    v, fs, L = 10.0, 500.0, load_vehicle().wheelbase
    front = int(np.floor((1022.0 - 478.0) * fs / v + 1e-9)) + 1
    assert r['samples'] == front - int(np.ceil(L * fs / v))
    assert r['duration_s'] == pytest.approx(r['samples'] / fs)
    assert r['road']['iso_class_w2'] == 'B' and r['road']['samples'] == 2177
    short = simulate_json('--road', shipped, '--speed-kmh', 36, '--fs', 500, '--duration-s', 10)
    assert short['samples'] == 5000


def test_own_road_file_against_the_frequency_response(tmp_path):
    """A sinusoidal road of the user's: the steady-state amplitude of each output equals
    |H(f)| times the road amplitude, H from the frequency-domain model."""
    A, wavelength, speed = 0.01, 8.0, 40 / 3.6
    x = np.arange(0, 1200.0 + 1e-9, 0.05)
    p = tmp_path / 'sine.csv'
    p.write_text('distance_m,elevation_mm\n' + ''.join(f'{a:.2f},{1e3 * A * np.sin(2 * np.pi * a / wavelength):.9f}\n'
                                                          for a in x))
    out = tmp_path / 'out'
    r = simulate_json('--road', p, '--speed-kmh', 40, '--out', out)
    assert (out / 'ride.csv').is_file() and (out / 'road.csv').is_file()
    assert json.loads((out / 'summary.json').read_text())['seat_accel_rms'] == r['seat_accel_rms']
    data = np.genfromtxt(out / 'ride.csv', delimiter=',', names=True)
    f = speed / wavelength
    H = frequency.frequency_response(load_vehicle(), np.array([f]), speed=speed)
    t = data['t_s']
    late = t > t[-1] - 20.0
    basis = np.column_stack([np.sin(2 * np.pi * f * t[late]), np.cos(2 * np.pi * f * t[late]), np.ones(late.sum())])
    for name, column in (('seat_accel', 'seat_accel_m_s2'), ('front_deflection', 'front_deflection_m'),
                         ('rear_rdl', 'rear_rdl')):
        coef = np.linalg.lstsq(basis, data[column][late], rcond=None)[0]
        assert np.hypot(coef[0], coef[1]) == pytest.approx(A * abs(H[name][0]), rel=2e-3), name


def test_the_typed_result_of_a_sine_road_against_the_frequency_response(tmp_path):
    """The library call of the verb on a sinusoidal road: the result's RMS of each output is
    the steady-state amplitude |H(f)| A over sqrt(2) (the start-up transient is a fraction of
    a per cent of a 100 s ride), and its document is the verb's JSON without the drive."""
    from ride_analysis.summaries import SimulationResult, simulate_ride
    from road_profile.roads import parse_road
    A, wavelength, speed = 0.01, 8.0, 40 / 3.6
    x = np.arange(0, 1200.0 + 1e-9, 0.05)
    p = tmp_path / 'sine.csv'
    p.write_text('distance_m,elevation_m\n' + ''.join(f'{a:.2f},{A * np.sin(2 * np.pi * a / wavelength):.12f}\n'
                                                         for a in x))
    r = simulate_ride(load_vehicle(), parse_road(str(p)), 40.0, 1000.0)
    assert isinstance(r, SimulationResult) and r.drive.ride.t.size == r.samples
    H = frequency.frequency_response(load_vehicle(), np.array([speed / wavelength]), speed=speed)
    for name in ('seat_accel', 'front_deflection', 'rear_rdl'):
        assert r.rms[name] == pytest.approx(A * abs(H[name][0]) / np.sqrt(2), rel=5e-3), name
    assert r.seat.aw < r.rms['seat_accel'] and r.deflection['front'].rms == pytest.approx(r.rms['front_deflection'])
    doc = r.as_dict()
    assert 'drive' not in doc and doc['seat_accel_rms'] == r.rms['seat_accel'] and doc['seat_aw'] == r.seat.aw


def test_npz_output(tmp_path):
    simulate_json('--road', 'iso:A', '--speed-kmh', 50, '--duration-s', 2, '--out', tmp_path, '--format', 'npz')
    data = np.load(tmp_path / 'ride.npz')
    assert data['t_s'].size == 2000 and float(data['fs_hz']) == 1000.0
    assert {'q_front_m', 'q_rear_m', 'seat_accel_m_s2', 'front_rdl'} <= set(data.files)


@pytest.mark.parametrize('args, fragment', [
    (['--road', 'iso:C', '--speed-kmh', '0'], 'speed must be > 0 km/h'),
    (['--road', 'iso:C', '--speed-kmh', '-30'], 'speed must be > 0 km/h'),
    (['--road', 'iso:Z', '--speed-kmh', '30'], 'unknown ISO 8608 road class'),
    (['--road', 'iso:C', '--speed-kmh', '30', '--fs', '0'], 'sample rate must be >= 50 Hz'),
    (['--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '-1'], 'duration must be > 0'),
    (['--road', 'iso:C', '--speed-kmh', '30', '--duration-s', '0.0001'], 'it needs at least 2'),
])
def test_bad_arguments(args, fragment):
    assert_one_line_error(run('simulate', *args), fragment)


def test_a_too_long_ride_names_the_argument_in_the_library_and_the_flag_on_the_cli(tmp_path):
    """A 40 km profile (distances in mm read as m, say) at 10 km/h and 2 kHz: more samples
    than one run holds. The library names its argument, the command line its flag."""
    from halfcar_model.ride import RideArgumentError, drive
    from road_profile.roads import profile_road
    long = tmp_path / 'long.txt'
    long.write_text(''.join(f'{100.0 * k} {0.001 * (k % 3)}\n' for k in range(401)))
    with pytest.raises(RideArgumentError) as error:
        drive(load_vehicle(), profile_road(str(long)), 10 / 3.6, 2000.0)
    assert error.value.arguments == ('duration_s',)
    assert '(duration_s; are the distances in mm?' in str(error.value)
    assert '--' not in str(error.value)
    assert_one_line_error(run('simulate', '--road', long, '--speed-kmh', 10, '--fs', 2000),
                          'more than the 20,000,000 one run holds',
                          '(--duration-s; are the distances in mm? name the column distance_mm)')


def test_bad_road_files(tmp_path):
    short = tmp_path / 'short.txt'
    short.write_text(''.join(f'{0.25 * k} 0.001\n' for k in range(5)))
    assert_one_line_error(run('simulate', '--road', short, '--speed-kmh', 30), str(short), 'wheelbase')
    shipped = SHIPPED
    assert_one_line_error(run('simulate', '--road', shipped, '--speed-kmh', 30, '--duration-s', 100),
                          'lasts', 'less than the 100 s asked for')
    bad = tmp_path / 'bad.txt'
    bad.write_text('0 0\n0.25 0\n0.25 0.1\n')
    assert_one_line_error(run('simulate', '--road', bad, '--speed-kmh', 30), str(bad), 'line 3', 'duplicate')
    assert_one_line_error(run('simulate', '--road', tmp_path / 'none.txt', '--speed-kmh', 30), 'none.txt')


def test_the_ride_csv_evaluates_as_written(tmp_path):
    """simulate --out's CSV (time column t_s) is an acceleration record for evaluate: its seat
    column evaluates to the a_w simulate reports (the same samples, read back from text)."""
    r = simulate_json('--road', 'iso:C', '--speed-kmh', 30, '--duration-s', 20, '--fs', 200, '--out', tmp_path)
    proc = run('evaluate', tmp_path / 'ride.csv', '--column', 'seat_accel_m_s2', '--json')
    assert proc.returncode == 0, proc.stderr
    got = json.loads(proc.stdout)
    assert got['fs_hz'] == 200 and got['samples'] == r['samples']
    assert got['aw'] == pytest.approx(r['seat']['aw'], rel=1e-6)
