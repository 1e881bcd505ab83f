"""`ridecomfort bag analyze` (and analyze-many, validate's reader) of recordings as real robots
and loggers make them, written by an independent writer (rosbags, MCAP): a tilted, a y-up and
an upside-down IMU, accelerations in g, stamps taken on receipt with jitter and dropouts, a bag
with two rides and one whose stamps go back again and again. The known answers: ISO 2631-1
Table 3 at the test's frequencies, the untilted record's vertical a_w, the samples delivered,
the rides as written."""

import contextlib
import io
import json
import math
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

from comfort_eval.evaluator import evaluate, evaluate_axes
from comfort_eval.orientation import rotation_from_rpy

RIDECOMFORT = str(Path(sys.executable).with_name('ridecomfort'))
G = 9.80665
T0_NS = 1_800_000_000_000_000_000
TOPIC = '/vehicle/seat/imu'
#: ISO 2631-1 Table 3 (x 1000) at the test signal's frequencies: the known answer.
WK = {5.0: 1.039, 1.6: 0.494}
WD = {1.0: 1.011, 2.0: 0.890}
Z_PARTS = ((0.8, 5.0), (0.3, 1.6))          # (amplitude m/s^2, Hz)
X_PARTS, Y_PARTS = ((0.25, 1.0),), ((0.2, 2.0),)


def seat_signal(t):
    """Seat-frame specific force (n, 3), m/s^2, gravity on +z: sinusoids at Table 3 frequencies
    (the phases make the record's means vanish over whole periods)."""
    def part(parts, phase):
        return sum(a * np.sin(2 * np.pi * f * t + phase) for a, f in parts)
    return np.column_stack([part(X_PARTS, 0.3), part(Y_PARTS, 1.1), G + part(Z_PARTS, 0.7)])


def table3_aw(parts, table):
    return math.sqrt(sum((table[f] * a) ** 2 / 2 for a, f in parts))


def write_bag(path, stamps_ns, acc, log_ns=None, orientation=None, storage='mcap'):
    """A bag of one sensor_msgs/Imu topic as a robot's driver and ros2 bag record make it,
    written and serialised by rosbags: header stamps ``stamps_ns``, log times ``log_ns``
    (default: the stamps + 0.3 ms), the quaternions ``orientation`` (x y z w; default none:
    orientation_covariance[0] = -1)."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    Time, Header = T['builtin_interfaces/msg/Time'], T['std_msgs/msg/Header']
    Vec, Quat, Imu = T['geometry_msgs/msg/Vector3'], T['geometry_msgs/msg/Quaternion'], T['sensor_msgs/msg/Imu']
    log_ns = np.asarray(stamps_ns) + 300_000 if log_ns is None else np.asarray(log_ns)
    zero9, none9 = np.zeros(9), np.r_[-1.0, np.zeros(8)]
    plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conn = w.add_connection(TOPIC, 'sensor_msgs/msg/Imu', typestore=store)
        for i in np.argsort(log_ns, kind='stable'):
            ns = int(stamps_ns[i])
            q = (0.0, 0.0, 0.0, 1.0) if orientation is None else orientation[i]
            msg = Imu(header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id='imu_link'),
                      orientation=Quat(x=q[0], y=q[1], z=q[2], w=q[3]),
                      orientation_covariance=none9 if orientation is None else zero9,
                      angular_velocity=Vec(x=0.0, y=0.0, z=0.0), angular_velocity_covariance=zero9,
                      linear_acceleration=Vec(x=float(acc[i, 0]), y=float(acc[i, 1]), z=float(acc[i, 2])),
                      linear_acceleration_covariance=zero9)
            w.write(conn, int(log_ns[i]), store.serialize_cdr(msg, 'sensor_msgs/msg/Imu'))
    return path


class Run:
    """A finished ``ridecomfort`` call: exit status and output."""

    def __init__(self, returncode, stdout, stderr):
        self.returncode, self.stdout, self.stderr = returncode, stdout, stderr


def analyze(*args, check=True):
    """``ridecomfort bag analyze ARGS --json``, in this process (the CLI's own main: its parsing,
    its one-line errors); the subprocess path is the CLI tests'."""
    from ridecomfort.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(['bag', 'analyze', *map(str, args), '--json'])
        except SystemExit as exc:
            status = exc.code
    proc = Run(status, out.getvalue(), err.getvalue())
    if check:
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)
    return proc


FS = 200.0
N = 6000                                               # 30 s
T = np.arange(N) / FS
SEAT = seat_signal(T)
STAMPS = T0_NS + np.round(T * 1e9).astype(np.int64)
#: IMU mountings: (name, R = the IMU frame in the seat frame: f_seat = R f_imu).
MOUNTS = {
    'y-up': rotation_from_rpy(math.pi / 2, 0.0, 0.0),            # the IMU's +y along the seat's z
    'tilted': rotation_from_rpy(math.radians(12.0), math.radians(-7.0), math.radians(30.0)),
    'upside-down': rotation_from_rpy(math.pi, 0.0, 0.0),
}


@pytest.fixture(scope='module')
def reference():
    """The untilted record's results (the seat frame as written)."""
    return evaluate(SEAT[:, 2], FS), evaluate_axes({a: SEAT[:, i] for i, a in enumerate('xyz')}, FS)


@pytest.fixture(scope='module')
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('mounts')
    out = {'level': write_bag(root / 'level', STAMPS, SEAT)}
    for name, R in MOUNTS.items():
        out[name] = write_bag(root / name, STAMPS, SEAT @ R)       # f_imu = R^T f_seat, row-wise
    # the orientation a REP 145 IMU reports for the tilted mount, in a level frame along the seat
    from scipy.spatial.transform import Rotation
    q = Rotation.from_matrix(MOUNTS['tilted']).as_quat()               # x, y, z, w
    out['tilted+orientation'] = write_bag(root / 'tilted_q', STAMPS, SEAT @ MOUNTS['tilted'],
                                          orientation=np.tile(q, (N, 1)))
    return out


def test_level_imu_matches_table3_and_gives_three_axes(bags, reference):
    got = analyze(bags['level'])
    z, axes = reference
    assert got['aw'] == pytest.approx(table3_aw(Z_PARTS, WK), rel=0.01)
    assert got['aw'] == pytest.approx(z.aw, rel=1e-9) and got['vdv'] == pytest.approx(z.vdv, rel=1e-9)
    assert got['vertical'] == {**got['vertical'], 'method': 'auto', 'axis': '+z', 'tilt_compensated': False}
    assert got['vertical']['gravity_m_s2'] == pytest.approx(G, rel=1e-3)
    assert set(got['axes']) == {'x', 'y', 'z'}
    for a, table, parts in (('x', WD, X_PARTS), ('y', WD, Y_PARTS), ('z', WK, Z_PARTS)):
        e = got['axes'][a]
        assert e['aw'] == pytest.approx(table3_aw(parts, table), rel=0.01)
        assert e['weighting'] == ('Wk' if a == 'z' else 'Wd') and e['k'] == (1.0 if a == 'z' else 1.4)
        assert {'mtvv', 'vdv'} <= set(e)
    total = math.sqrt(sum((k * table3_aw(p, tb)) ** 2 for k, p, tb in
                          ((1.4, X_PARTS, WD), (1.4, Y_PARTS, WD), (1.0, Z_PARTS, WK))))
    assert got['total_value'] == pytest.approx(total, rel=0.01)
    assert got['total_value'] == pytest.approx(axes.aw, rel=1e-9)
    assert got['warnings'] == [] and got['stamps']['rides'] == 1 and got['rides'][0]['evaluated']


@pytest.mark.parametrize('mount', list(MOUNTS))
def test_tilted_y_up_and_upside_down_imus_give_the_vertical_aw(bags, reference, mount):
    """--vertical auto (the default): the record's gravity is rotated onto the seat's z; a_w,
    MTVV, VDV equal the untilted record's vertical ones within 0.5 %, the total value too (the
    heading is not known from gravity, and the total value does not depend on it)."""
    got = analyze(bags[mount])
    z, axes = reference
    for key in ('aw', 'mtvv', 'vdv'):
        assert got[key] == pytest.approx(getattr(z, key), rel=0.005), key
    assert got['total_value'] == pytest.approx(axes.aw, rel=0.005)
    v = got['vertical']
    assert v['method'] == 'auto' and v['gravity_m_s2'] == pytest.approx(G, rel=1e-3)
    expected_axis = {'y-up': '+y', 'tilted': '+z', 'upside-down': '-z'}[mount]
    assert v['axis'] == expected_axis and v['residual_tilt_deg'] < 0.5
    if mount == 'tilted':
        cos = math.cos(math.radians(12.0)) * math.cos(math.radians(-7.0))     # the IMU's z against the vertical
        assert v['tilt_deg'] == pytest.approx(math.degrees(math.acos(cos)), abs=0.05)
        assert v['tilt_compensated'] and any('rotated so that it is the seat' in w for w in got['warnings'])
    else:
        assert any(f"gravity is on the sensor's {expected_axis}" in w for w in got['warnings'])


def test_the_old_default_a_horizontal_axis_with_wk_is_said(bags, reference):
    """--vertical z on the y-up IMU weights a horizontal axis with W_k (what the default did
    before): the warning says that axis carries almost none of gravity."""
    got = analyze(bags['y-up'], '--vertical', 'z')
    assert got['vertical']['method'] == 'axis' and got['vertical']['tilt_deg'] == pytest.approx(90, abs=0.1)
    assert any('carries' in w and 'of gravity' in w for w in got['warnings'])
    # the sensor's z is the seat's y here: its 2 Hz sway weighted with W_k (Table 3: 0.531)
    assert got['aw'] == pytest.approx(0.531 * Y_PARTS[0][0] / math.sqrt(2), rel=0.01)
    assert analyze(bags['y-up'], '--vertical', 'y')['aw'] == pytest.approx(reference[0].aw, rel=0.005)


def test_mounting_and_orientation_options(bags, reference):
    roll, pitch, yaw = math.radians(12.0), math.radians(-7.0), math.radians(30.0)
    got = analyze(bags['tilted'], '--mounting-rpy', f'{roll},{pitch},{yaw}')
    assert got['vertical']['method'] == 'mounting' and got['vertical']['residual_tilt_deg'] < 1e-6
    for a in 'xyz':                                  # the true mounting: every seat axis as written
        assert got['axes'][a]['aw'] == pytest.approx(reference[1].axes[a].aw, rel=1e-6), a
    got = analyze(bags['tilted+orientation'], '--use-orientation')
    assert got['vertical']['method'] == 'orientation' and got['vertical']['residual_tilt_deg'] < 1e-6
    assert got['aw'] == pytest.approx(reference[0].aw, rel=1e-6)
    assert got['total_value'] == pytest.approx(reference[1].aw, rel=1e-6)
    proc = analyze(bags['tilted'], '--use-orientation', check=False)
    assert proc.returncode == 2 and 'no message carries an orientation' in proc.stderr
    proc = analyze(bags['tilted'], '--vertical', 'mounting', check=False)
    assert proc.returncode == 2 and '--mounting-rpy' in proc.stderr and 'Traceback' not in proc.stderr


def test_accelerations_in_g(tmp_path, reference):
    path = write_bag(tmp_path / 'g', STAMPS, SEAT / G)
    plain = analyze(path)
    assert any('looks like it is in g' in w and '--units g' in w for w in plain['warnings'])
    got = analyze(path, '--units', 'g')
    assert got['aw'] == pytest.approx(reference[0].aw, rel=1e-6) and got['units'] == 'g'
    assert not any('in g' in w for w in got['warnings'])


def receipt(seconds=60.0, fs=183.0, seed=2):
    """A sensor sampling at ``fs`` on its own clock, stamped on receipt (exponential latency,
    mean half a period, and USB-like pairs), 2 % of the samples dropped at random and a 3 s
    dropout; (header stamps ns, samples (n, 3), slots delivered, fs)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    k = np.arange(n)
    keep = rng.random(n) >= 0.02
    keep[int(20 * fs):int(23 * fs)] = False
    keep[-200:] = True                                           # a clean end: every gap decided
    k = k[keep]
    latency = rng.exponential(0.5, k.size) + np.where(k % 2 == 0, 1.0, 0.0)    # pairs delivered together
    t = (k + latency) / fs
    order = np.argsort(t, kind='stable')
    k, t = k[order], t[order]
    return T0_NS + np.round(t * 1e9).astype(np.int64), seat_signal(k / fs), k, fs


def test_stamps_on_receipt_with_jitter_and_dropouts(tmp_path):
    """The rate within 0.5 % (here 1e-5) from the whole record; MTVV and VDV those of the samples
    delivered (within 0.1 %) and within 1 % of the complete record's; duration + gap time =
    span; each decision a warning."""
    ns, acc, k, fs = receipt()
    got = analyze(write_bag(tmp_path / 'receipt', ns, acc))
    st = got['stamps']
    assert got['fs_hz'] == pytest.approx(fs, rel=1e-5) and st['rate_method'] == 'grid fit'
    assert st['resampled'] and st['resample_method'] == 'grid' and st['jitter'] > 0.2
    delivered = evaluate(acc[:, 2], fs)
    complete = evaluate(seat_signal(np.arange(k.max() + 1) / fs)[:, 2], fs)
    for key in ('aw', 'mtvv', 'vdv'):
        assert got[key] == pytest.approx(getattr(delivered, key), rel=1e-3), key
    assert got['mtvv'] == pytest.approx(complete.mtvv, rel=0.01)
    missing = int(k.max() - k.min() + 1 - k.size)
    assert st['gap_time_s'] == pytest.approx(missing / fs, abs=2 / fs)
    assert got['duration_s'] + st['gap_time_s'] == pytest.approx(st['span_s'], abs=1 / fs)
    assert st['span_s'] == pytest.approx((k.max() - k.min() + 1) / fs, abs=2 / fs)
    # a sample a period late and one missing look alike: the 3 s gap's edges within a few periods
    assert st['longest_gap_s'] == pytest.approx(3.0 + 1 / fs, abs=4 / fs)
    text = ' | '.join(got['warnings'])
    assert 'jitter' in text and 'resampled onto that grid' in text and 'read across' in text


def rides_bag(path, jumps, seconds, fs=FS):
    """Rides of ``seconds`` each, every next one starting ``jumps[i]`` s before the last stamp
    of the one before (a road or a vehicle restarted in one recording); log times increase."""
    stamps, values, bounds, start = [], [], [], 0.0
    for i, duration in enumerate(seconds):
        t = start + np.arange(int(duration * fs)) / fs
        stamps.append(t)
        values.append(seat_signal(t + 0.37 * i))
        bounds.append(t.size)
        if i < len(jumps):
            start = t[-1] - jumps[i]
    t = np.concatenate(stamps)
    ns = T0_NS + np.round(t * 1e9).astype(np.int64)
    log = T0_NS + np.arange(t.size) * int(1e9 / fs) + 50_000
    return write_bag(path, ns, np.concatenate(values), log_ns=log), values


def test_a_bag_with_two_rides_evaluates_the_longest_and_names_the_other(tmp_path):
    path, values = rides_bag(tmp_path / 'two', jumps=[0.6], seconds=[4.0, 11.0])
    got = analyze(path)
    st = got['stamps']
    assert st['rides'] == 2 and st['ride'] == 2 and got['samples'] == values[1].shape[0]
    assert got['aw'] == pytest.approx(evaluate(values[1][:, 2], FS).aw, rel=1e-9)
    assert st['evaluated_s'] == pytest.approx(11.0) and st['left_out_s'] == pytest.approx(4.0)
    assert [r['ride'] for r in got['rides']] == [1, 2] and [r['evaluated'] for r in got['rides']] == [False, True]
    assert got['rides'][0]['aw'] == pytest.approx(evaluate(values[0][:, 2], FS).aw, rel=1e-9)
    assert any('2 rides' in w and 'ride 2 is evaluated (11.000 s' in w and '4.000 s left out' in w
               for w in got['warnings'])


def test_stamps_going_back_again_and_again(tmp_path):
    """The issue's bag: the stamps go back 20 times, by 0.25 to 1.25 s; every ride is found,
    the longest evaluated, the seconds left out said."""
    rng = np.random.default_rng(4)
    seconds = list(rng.uniform(0.3, 1.5, 20)) + [6.0]
    jumps = list(rng.uniform(0.25, 1.25, 20))
    seconds = [max(s, j + 0.1) for s, j in zip(seconds, jumps + [0.0])]
    path, values = rides_bag(tmp_path / 'again', jumps=jumps, seconds=seconds)
    got = analyze(path)
    st = got['stamps']
    assert st['rides'] == 21 and st['ride'] == 21 and got['samples'] == values[-1].shape[0]
    assert st['left_out_s'] == pytest.approx(sum(v.shape[0] for v in values[:-1]) / FS)
    assert len(got['rides']) == 21
    short = [r for r in got['rides'] if r['duration_s'] < 1.0]
    assert short and all('error' in r for r in short)              # under the 1 s window: said, not evaluated
    assert any('21 rides' in w and 'left out' in w for w in got['warnings'])


def test_validate_reads_the_longest_ride_and_says_so(tmp_path):
    from ride_analysis.measured_drive import read_drive
    path, values = rides_bag(tmp_path / 'drive', jumps=[0.6], seconds=[3.0, 12.0])
    drive = read_drive(path, speed_kmh=30.0)
    assert drive.samples == values[1].shape[0]
    seat = values[1][:, 2]
    assert drive.accel['seat'] == pytest.approx(seat - seat.mean(), abs=1e-9)
    assert any('2 rides' in w and '3.000 s left out' in w for w in drive.warnings)


def test_analyze_many_passes_the_options(bags, reference, tmp_path):
    out = tmp_path / 'fleet'
    proc = subprocess.run([RIDECOMFORT, 'bag', 'analyze-many', str(bags['y-up']), str(bags['level']), '--out',
                           str(out), '--scheduler', 'none', '--vertical', 'y', '--json'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((out / 'fleet.json').read_text())['rows']
    assert [r['status'] for r in rows] == ['ok', 'ok']
    assert rows[0]['vertical_method'] == 'axis' and rows[0]['seat_aw'] == pytest.approx(reference[0].aw, rel=0.005)
    assert 'carries' in rows[1]['warnings']                     # the level IMU's y is not the vertical
    assert rows[0]['total_value'] == pytest.approx(reference[1].aw, rel=0.005) and rows[0]['rides'] == 1
