"""``ridecomfort report``: the figures exist and are real PNGs, the HTML embeds them, and every
number the Markdown tables print equals what the suite's own commands print as JSON for the
same inputs (to the printed precision).

One small report (grid 4, two speeds, 4 s rides, a tiny bag written here from a simulated ride)
is made once for the module; the commands it is checked against run as subprocesses.
"""

from __future__ import annotations

import base64
import json
import math
from pathlib import Path
import re
import struct
import subprocess
import sys
import zlib

import clitest
import numpy as np
import pytest

DESIGNS = ('reference', 'quarter_car', 'optimum')
SPEEDS = (20.0, 40.0)
GRID = 4
DURATION = 4.0

ISO_FIGURES = {'axles.png', 'road_profile.png', 'road_psd_synthetic.png', 'road_psd_measured.png',
               'frequency_response.png', 'time_histories.png', 'sensitivity_stiffness.png',
               'sensitivity_damping.png', 'speed_sweep.png', 'road_vs_seat_psd.png', 'road_vs_seat_psd_zoom.png'}
ISO_FIGURES |= {'nonlinear_tire_load.png'}          # linear against nonlinear model


def ridecomfort(*args, check=True) -> subprocess.CompletedProcess:
    proc = clitest.run(*args)
    if check and proc.returncode:
        raise AssertionError(f'ridecomfort {" ".join(map(str, args))} failed ({proc.returncode}):\n{proc.stderr}')
    return proc


def cli_json(*args) -> dict:
    return json.loads(ridecomfort(*args, '--json').stdout)


# -- a tiny bag from a simulated ride ---------------------------------------------------------------

def write_ride_bag(path: Path, seconds: float = 6.0, fs: float = 200.0, speed_kmh: float = 30.0):
    """A bag as the vehicle node records it: seat Imu (g + seat acceleration), /vehicle/axles
    (deflections, total tyre loads) and the static tyre loads, from a time-domain ride."""
    from sensor_msgs.msg import Imu, JointState

    from halfcar_model.simulate import simulate
    from halfcar_model.vehicle import load_vehicle
    from ride_bag import BagWriter
    from ride_common.constants import GRAVITY
    from ridecomfort_ros.messages import write_message
    from road_profile.iso8608 import RoadSpectrum
    from road_profile.synthesis import generate
    from road_profile.wheel_inputs import front_wheel_input
    v = load_vehicle()
    speed = speed_kmh / 3.6
    road = generate(RoadSpectrum.from_class('C'), seconds * speed + v.wheelbase + 1.0, 0.01, seed=3)
    ride = simulate(v, front_wheel_input(road.distance, road.elevation, speed, fs), fs, speed)
    y = ride.outputs
    n = min(ride.t.size, int(seconds * fs))
    t0 = 1_800_000_000_000_000_000
    with BagWriter(path) as w:
        w.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        w.add_topic('/vehicle/axles', 'sensor_msgs/msg/JointState')
        w.add_topic('/vehicle/static_tire_load', 'sensor_msgs/msg/JointState')
        static = JointState(name=['front_tire', 'rear_tire'],
                            effort=[float(v.front_static_load), float(v.rear_static_load)])
        write_message(w, '/vehicle/static_tire_load', static, t0)
        imu, axles = Imu(), JointState()
        axles.name = ['front_suspension', 'rear_suspension', 'front_tire', 'rear_tire']
        for i in range(n):
            ns = int(round(ride.t[i] * 1e9))
            for msg in (imu, axles):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
            imu.linear_acceleration.z = float(GRAVITY + y['seat_accel'][i])
            axles.position = [float(y['front_deflection'][i]), float(y['rear_deflection'][i]), 0.0, 0.0]
            axles.effort = [0.0, 0.0, float(y['front_tire_load'][i] + v.front_static_load),
                            float(y['rear_tire_load'][i] + v.rear_static_load)]
            write_message(w, '/vehicle/seat/imu', imu, t0 + ns + 1000)
            write_message(w, '/vehicle/axles', axles, t0 + ns + 2000)
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    return write_ride_bag(tmp_path_factory.mktemp('bags') / 'tiny_drive')


@pytest.fixture(scope='module')
def report(tmp_path_factory, bag):
    out = tmp_path_factory.mktemp('report') / 'out'
    proc = ridecomfort('report', '--out', out, '--grid', GRID, '--speeds', ','.join(f'{v:g}' for v in SPEEDS),
                       '--duration-s', DURATION, '--bag', f'before={bag}', '--bag', bag, '--json')
    summary = json.loads(proc.stdout)
    return {'out': out, 'summary': summary, 'md': (out / 'report.md').read_text(encoding='utf-8'),
            'json': json.loads((out / 'report.json').read_text(encoding='utf-8')), 'bag': bag}


# -- reading the Markdown back ----------------------------------------------------------------------

def _cells(line: str) -> list[str]:
    return [c.strip().replace('\\|', '|') for c in re.split(r'(?<!\\)\|', line.strip())[1:-1]]


def md_tables(md: str) -> dict[str, tuple[list[str], list[list[str]]]]:
    """caption -> (headers, rows) of every ``**Table N: caption**`` table."""
    lines, out = md.splitlines(), {}
    for i, line in enumerate(lines):
        m = re.fullmatch(r'\*\*Table \d+: (.*)\*\*', line)
        if not m:
            continue
        j = i + 1
        while not lines[j].startswith('|'):
            j += 1
        headers, rows = _cells(lines[j]), []
        for row in lines[j + 2:]:
            if not row.startswith('|'):
                break
            rows.append(_cells(row))
        out[m.group(1)] = (headers, rows)
    return out


def table(md: str, prefix: str) -> dict[str, list[str]]:
    """The table whose caption starts with ``prefix``: first cell -> the other cells, plus
    ``'__headers__'``."""
    found = [v for k, v in md_tables(md).items() if k.startswith(prefix)]
    assert len(found) == 1, f'{len(found)} tables start with {prefix!r}'
    headers, rows = found[0]
    out = {'__headers__': headers}
    for r in rows:
        assert r[0] not in out, f'duplicate row {r[0]!r}'
        out[r[0]] = r[1:]
    return out


def agrees(text: str, value, scale: float = 1.0):
    """The printed ``text`` is ``value * scale`` to its printed precision."""
    m = re.fullmatch(r'[-+]?\d*\.?(\d*)(?:e([-+]?\d+))?', text.strip())
    assert m, f'not a plain number: {text!r}'
    tol = 0.5 * 10.0 ** (int(m.group(2) or 0) - len(m.group(1)))
    expected = float(value) * scale
    assert abs(float(text) - expected) <= tol * (1 + 1e-9) + 1e-12 * abs(expected), \
        f'printed {text}, the command gives {expected!r}'


# -- the files ------------------------------------------------------------------------------------

def png_info(data: bytes) -> tuple[int, int]:
    assert data[:8] == b'\x89PNG\r\n\x1a\n', 'not a PNG signature'
    length, kind = struct.unpack('>I4s', data[8:16])
    assert kind == b'IHDR' and length == 13
    width, height = struct.unpack('>II', data[16:24])
    crc = struct.unpack('>I', data[29:33])[0]
    assert zlib.crc32(data[12:29]) == crc, 'IHDR CRC mismatch'
    return width, height


def test_every_figure_is_a_real_png(report):
    from PIL import Image
    out, figures = report['out'], report['json']['figures']
    names = {f['file'] for f in figures}
    assert names == ISO_FIGURES | {'bag_time_histories.png'}
    for name in names:
        data = (out / name).read_bytes()
        width, height = png_info(data)
        assert 700 <= width <= 1600 and 400 <= height <= 1200, f'{name}: {width}x{height}'
        with Image.open(out / name) as im:
            rgb = np.asarray(im.convert('RGB'))
        assert rgb.shape == (height, width, 3)
        packed = (rgb[..., 0].astype(np.uint32) << 16) | (rgb[..., 1].astype(np.uint32) << 8) | rgb[..., 2]
        colors = np.unique(packed).size
        assert colors > 200, f'{name}: only {colors} colours'
        ink = np.mean(np.any(rgb < 235, axis=2))
        assert 0.03 < ink < 0.9, f'{name}: {100 * ink:.1f} % of the pixels are not white'


def test_markdown_links_every_figure_and_html_embeds_them(report):
    md, out = report['md'], report['out']
    linked = re.findall(r'!\[[^\]]*\]\(([^)]+\.png)\)', md)
    assert set(linked) == {f['file'] for f in report['json']['figures']}
    assert len(linked) == len(set(linked))
    html = (out / 'report.html').read_text(encoding='utf-8')
    embedded = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', html)
    assert len(embedded) == len(linked)
    assert sorted(base64.b64decode(e) for e in embedded) == sorted((out / n).read_bytes() for n in linked)
    assert 'src="' + linked[0] not in html            # self-contained: no links to the files
    assert html.count('<table>') == len(md_tables(md))


def test_json_summary_and_report_json(report):
    s, doc = report['summary'], report['json']
    assert Path(s['report_md']).is_file() and Path(s['report_html']).is_file() and Path(s['report_json']).is_file()
    assert [Path(f).name for f in s['figures']] == [f['file'] for f in doc['figures']]
    assert doc['report']['speeds_kmh'] == list(SPEEDS) and doc['report']['grid'] == GRID
    assert {b['label'] for b in doc['report']['bags']} == {'before', 'tiny_drive'}
    # the tables as shown are in report.json, cell for cell
    for t in doc['tables']:
        headers, rows = md_tables(report['md'])[t['caption']]
        assert headers == t['headers'] and rows == t['rows']
    # the curves drawn integrate to the optimiser's numbers; the running RMS peaks at the MTVV
    for name in DESIGNS:
        c = doc['frequency_domain']['checks'][name]
        assert c['seat_aw_from_curve'] == pytest.approx(c['seat_aw_optimize'], rel=1e-12)
        assert c['rear_rdl_rms_from_curve'] == pytest.approx(c['rear_rdl_rms_optimize'], rel=1e-12)
        r = doc['time_domain']['designs'][name]
        assert r['check_mtvv_from_running_rms'] == pytest.approx(r['seat_mtvv'], rel=1e-9)
    for b in doc['bags'].values():
        assert b['check_mtvv_from_running_rms'] == pytest.approx(b['mtvv'], rel=1e-9)
    assert (report['out'] / 'vehicle_optimum.yaml').is_file()


# -- the numbers against the commands ---------------------------------------------------------------

def test_vehicle_and_modes_tables_equal_the_cli(report):
    md = report['md']
    params = cli_json('params')
    t = table(md, 'vehicle parameters')
    assert set(t) - {'__headers__'} == set(params)
    for name, value in params.items():
        agrees(t[name][1], value)
    modes = cli_json('modes')
    t = table(md, 'modes of')
    assert len(t) - 1 == len(modes['modes'])
    for i, m in enumerate(modes['modes'], 1):
        row = t[str(i)]
        agrees(row[0], m['frequency_hz'])
        agrees(row[1], m['damping_ratio'])
        agrees(row[2], m['damped_frequency_hz'])
        assert row[3] == m['dominant_dof']
        agrees(row[4], m['energy_share'][m['dominant_dof']], 100.0)
    t = table(md, 'axle natural frequency')
    for side, a in modes['axles'].items():
        row = t[f'reference (vehicle file), {side}']
        agrees(row[0], a['natural_frequency_hz'])
        agrees(row[2], a['damping_ratio'])
        agrees(row[4], a['sprung_mass_kg'])
        assert row[1] == ('yes' if 1.5 <= a['natural_frequency_hz'] <= 2.0 else 'no')


@pytest.fixture(scope='module')
def optimize_cli():
    return cli_json('optimize', '--grid', GRID, '--speed-kmh', 30, '--road-class', 'C', '--sensitivity',
                    '--speed-sweep')


def test_design_tables_equal_optimize(report, optimize_cli):
    md, opt = report['md'], optimize_cli
    t = table(md, 'the three designs')
    assert t['__headers__'][1:] == ['reference (vehicle file)', 'quarter-car route', 'half-car optimum']
    for i, name in enumerate(DESIGNS):
        d = opt[name]
        for label, key in (('k_f, front stiffness [N/m]', 'front_suspension_stiffness'),
                           ('k_r, rear stiffness [N/m]', 'rear_suspension_stiffness'),
                           ('c_f, front damping [N s/m]', 'front_suspension_damping'),
                           ('c_r, rear damping [N s/m]', 'rear_suspension_damping')):
            agrees(t[label][i], d['parameters'][key])
        for side in ('front', 'rear'):
            agrees(t[f'{side} axle f [Hz]'][i], d['metrics']['axles'][side]['natural_frequency_hz'])
            agrees(t[f'{side} axle ζ [–]'][i], d['metrics']['axles'][side]['damping_ratio'])
            agrees(t[f'{side} RDL rms [–]'][i], d['metrics'][f'{side}_rdl_rms'])
            agrees(t[f'{side} RDL 3σ [–]'][i], d['metrics'][f'{side}_rdl_3sigma'])
            agrees(t[f'{side} deflection 3σ [mm]'][i], d['metrics'][f'{side}_deflection_3sigma'], 1e3)
        agrees(t['objective F [–]'][i], d['objective'])
        agrees(t['seat a_w [m/s²]'][i], d['metrics']['seat_aw'])
        assert t['feasible'][i] == ('yes' if d['feasible'] else 'no')
        assert t['violated constraints'][i] == (', '.join(d['violated']) or '–')
    # Table 3 of the paper: each speed's values are independent of the others
    sweep = opt['speed_sweep']
    for key, title in (('measured_time_domain', 'measured road, time domain'),
                       ('iso_time_domain', 'synthetic road, time domain'),
                       ('iso_frequency_domain', 'design spectrum, frequency domain')):
        t = table(md, f'seat a_w [m/s²] against speed: {title}')
        assert len(t) - 1 == len(SPEEDS)
        for v in SPEEDS:
            k = sweep['speeds_kmh'].index(v)
            for i, name in enumerate(DESIGNS):
                agrees(t[f'{v:g}'][i], sweep[key]['seat_aw'][name][k])
    # the sensitivity maps' ranges
    t = table(md, 'the sensitivity maps')
    for which in ('stiffness', 'damping'):
        m = opt['sensitivity'][which]
        agrees(t[which][2], min(map(min, m['seat_aw'])))
        agrees(t[which][3], max(map(max, m['seat_aw'])))
        agrees(t[which][7], 100 * np.mean(m['response_feasible']))


def test_frf_and_time_domain_tables_equal_frf_and_simulate(report):
    md, out = report['md'], report['out']
    vehicles = {'reference': [], 'quarter_car': ['--vehicle', out / 'vehicle_quarter_car.yaml'],
                'optimum': ['--vehicle', out / 'vehicle_optimum.yaml']}
    frf = table(md, '|H| of the seat acceleration')
    td = table(md, 'time-domain rides')
    for i, name in enumerate(DESIGNS):
        h = cli_json('frf', *vehicles[name], '--speed-kmh', 30, '--freqs', '1,2,5,10')
        for f, value in zip(h['freq_hz'], h['seat_accel']):
            agrees(frf[f'{f:g}'][i], value)
        r = cli_json('simulate', *vehicles[name], '--road', 'iso:C', '--speed-kmh', 30, '--duration-s', DURATION)
        agrees(td['seat a_w [m/s²]'][i], r['seat_aw'])
        agrees(td['seat MTVV [m/s²]'][i], r['seat_mtvv'])
        agrees(td['seat VDV [m/s^1.75]'][i], r['seat_vdv'])
        agrees(td['seat crest factor [–]'][i], r['seat']['crest_factor'])
        agrees(td['seat acceleration max |x| [m/s²]'][i], r['seat_accel_max'])
        agrees(td['rear RDL rms [–]'][i], r['rear_rdl_rms'])
        agrees(td['rear RDL max |x| [–]'][i], r['rear_rdl_max'])
        agrees(td['rear deflection rms [mm]'][i], r['rear_deflection_rms'], 1e3)
        agrees(td['rear deflection max |x| [mm]'][i], r['rear_deflection_max'], 1e3)
        assert td['comfort (ISO 2631-1 Annex C)'][i] == ' / '.join(r['comfort'])
        if name == 'reference':            # the synthetic road of the road table is this ride's
            fits = table(md, 'ISO 8608 fits')
            road = r['road']
            col = fits['__headers__'].index(f'synthetic class C (seed {road["generator"]["seed"]})') - 1
            agrees(fits['G_d(n0), w free [m³]'][col], road['Gd_n0'])
            agrees(fits['w (free fit) [–]'][col], road['w'])
            agrees(fits['G_d(n0), w = 2 [m³]'][col], road['Gd_n0_w2'])
            assert fits['class (w = 2): the ISO 8608 class'][col] == road['iso_class_w2']
            assert fits['samples'][col] == str(road['samples'])


def test_road_and_bag_tables_equal_road_fit_and_bag_analyze(report):
    md = report['md']
    fit = cli_json('road', 'fit')
    fits = table(md, 'ISO 8608 fits')
    col = fits['__headers__'].index('measured (measured_road_profile_1.txt)') - 1
    for label, key in (('G_d(n0), w free [m³]', 'Gd_n0'), ('w (free fit) [–]', 'w'),
                       ('G_d(n0), w = 2 [m³]', 'Gd_n0_w2'), ('R² (w free)', 'r2'), ('R² (w = 2)', 'r2_w2')):
        agrees(fits[label][col], fit[key])
    agrees(fits['band used, low [cycles/m]'][col], fit['n_range'][0])
    agrees(fits['band used, high [cycles/m]'][col], fit['n_range'][1])
    assert fits['class (w free)'][col] == fit['iso_class']
    assert fits['class (w = 2): the ISO 8608 class'][col] == fit['iso_class_w2']
    bags = table(md, 'ISO 2631-1 and ride safety')
    assert bags['__headers__'][1:] == ['before', 'tiny_drive']
    b = cli_json('bag', 'analyze', report['bag'])
    for i in range(2):
        agrees(bags['seat a_w [m/s²]'][i], b['aw'])
        agrees(bags['seat MTVV [m/s²]'][i], b['mtvv'])
        agrees(bags['seat VDV [m/s^1.75]'][i], b['vdv'])
        agrees(bags['crest factor [–]'][i], b['crest_factor'])
        agrees(bags['duration [s]'][i], b['duration_s'])
        agrees(bags['front RDL rms [–]'][i], b['rdl']['front']['rms'])
        agrees(bags['rear RDL rms [–]'][i], b['rdl']['rear']['rms'])
        agrees(bags['rear deflection 3σ [mm]'][i], b['deflection']['rear']['three_sigma'], 1e3)
        assert bags['samples'][i] == str(b['samples'])
    # the bag holds the simulated ride: its a_w is that ride's (same W_k, same samples)
    assert 0.2 < b['aw'] < 1.5


def test_commands_printed_are_those_run(report):
    cmds = report['json']['commands']
    assert cmds['optimize'].startswith('ridecomfort optimize ')
    assert f'--grid {GRID}' in cmds['optimize'] and '--road iso:C' in cmds['optimize']
    assert '--seed 0' in cmds['simulate_reference'] and f'--duration-s {DURATION:g}' in cmds['simulate_reference']
    assert 'vehicle_optimum.yaml' in cmds['simulate_optimum']
    for c in cmds.values():
        assert c in report['md']
    prov = report['json']['provenance']
    for package in ('python', 'numpy', 'scipy', 'matplotlib', 'suspension_optimizer'):
        assert prov['versions'][package]


def test_nonlinear_table_equals_simulate_model_nonlinear(report):
    md, doc = report['md'], report['json']
    cmd = doc['commands']['simulate_nonlinear']
    assert '--model nonlinear' in cmd and '--road iso:E' in cmd and '--speed-kmh 40' in cmd
    r = cli_json('simulate', '--model', 'nonlinear', '--road', 'iso:E', '--speed-kmh', 40,
                 '--fs', 1000, '--seed', 0, '--duration-s', DURATION)
    assert doc['nonlinear']['result']['safety'] == r['safety']
    t = table(md, 'linear against nonlinear model')
    for i, axle in enumerate(('front', 'rear')):
        s = r['safety'][axle]
        agrees(t['wheel off the ground, nonlinear [% of the ride]'][i], s['lift_off_fraction'],
               100)
        assert t['lift-off events'][i] == str(s['lift_off_events'])
        agrees(t['RDL ≤ −1, linear estimate [% of the ride]'][i],
               s['lift_off_fraction_linear'], 100)
        agrees(t['RDL rms, nonlinear [–]'][i], s['rdl_rms'])
        agrees(t['RDL rms, linear [–]'][i], s['rdl_rms_linear'])
        assert s['lift_off_events'] > 0             # the rough road does lift the wheels off


# -- a profile file as the road ----------------------------------------------------------------------

def test_report_on_a_profile_file(tmp_path):
    road = tmp_path / 'road.csv'
    ridecomfort('road', 'generate', '--class', 'D', '--length-m', 300, '--dx', 0.05, '--seed', 5, '--out', road)
    out = tmp_path / 'file_report'
    summary = json.loads(ridecomfort('report', '--road', road, '--out', out, '--grid', 3, '--speeds', 30,
                                     '--duration-s', 3, '--json').stdout)
    names = {Path(f).name for f in summary['figures']}
    assert names == ISO_FIGURES - {'road_psd_synthetic.png'}
    doc = json.loads((out / 'report.json').read_text(encoding='utf-8'))
    fit = cli_json('road', 'fit', road)
    assert doc['measured_road']['fit']['Gd_n0'] == fit['Gd_n0']
    # the optimiser designs for the file's fitted spectrum: the command says so and agrees
    assert doc['optimize']['road']['Gd_n0'] == fit['Gd_n0'] and doc['optimize']['road']['w'] == fit['w']
    cmd = doc['commands']['optimize'].split()
    gd, w = cmd[cmd.index('--gd') + 1], cmd[cmd.index('--w') + 1]
    assert float(gd) == fit['Gd_n0'] and float(w) == fit['w']
    opt = cli_json('optimize', '--grid', 3, '--speed-kmh', 30, '--gd', gd, '--w', w)
    t = table((out / 'report.md').read_text(encoding='utf-8'), 'the three designs')
    for i, name in enumerate(DESIGNS):
        agrees(t['seat a_w [m/s²]'][i], opt[name]['metrics']['seat_aw'])
    assert doc['time_domain']['designs']['reference']['duration_s'] == pytest.approx(3.0)


# -- bad input: one line, exit 2, before any long computation ---------------------------------------

@pytest.mark.parametrize('case', ['missing bag', 'labelled missing bag', 'not a bag', 'missing road',
                                  'out is a file', 'out under a file', 'bad speeds'])
def test_bad_input_is_one_line_and_exit_2(tmp_path, case):
    afile = tmp_path / 'afile'
    afile.write_text('x\n')
    notabag = tmp_path / 'notabag'
    notabag.mkdir()
    (notabag / 'readme.txt').write_text('hello\n')
    out = tmp_path / 'out'
    args = {'missing bag': ['--out', out, '--bag', tmp_path / 'nope'],
            'labelled missing bag': ['--out', out, '--bag', f'after={tmp_path / "nope"}'],
            'not a bag': ['--out', out, '--bag', notabag],
            'missing road': ['--out', out, '--road', tmp_path / 'nope.csv'],
            'out is a file': ['--out', afile],
            'out under a file': ['--out', afile / 'sub'],
            'bad speeds': ['--out', out, '--speeds', '10,-5']}[case]
    proc = ridecomfort('report', *args, check=False)
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == ''
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and 'error' in lines[0], proc.stderr
    assert not (out / 'report.md').exists()


def test_bag_labels_and_specs():
    from ridecomfort.commands.report import bag_labels, bag_spec
    assert bag_spec('before=out/x/bag_before') == ('before', 'out/x/bag_before')
    assert bag_spec('out/x/bag_after') == (None, 'out/x/bag_after')
    assert bag_spec('dir/a=b/bag') == (None, 'dir/a=b/bag')           # a path with '=' is a path
    assert bag_labels([(None, 'out/bag/'), (None, 'other/bag'), ('x', 'p')]) == \
        [('bag', 'out/bag/'), ('bag_2', 'other/bag'), ('x', 'p')]


def test_registration_does_not_import_matplotlib():
    code = ('import sys; from ridecomfort.cli import build_parser; build_parser(); '
            'print(sorted(m for m in ("matplotlib", "ridecomfort.report.compute") if m in sys.modules))')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=60, check=True).stdout
    assert out.strip() == '[]'


def test_default_speeds_are_the_optimizer_sweep():
    from ridecomfort.commands.report import DEFAULT_SPEEDS_KMH
    from suspension_optimizer.speed_sweep import SPEEDS_KMH
    assert tuple(DEFAULT_SPEEDS_KMH) == tuple(SPEEDS_KMH)
    assert math.isclose(min(SPEEDS_KMH), 5.0) and math.isclose(max(SPEEDS_KMH), 40.0)
