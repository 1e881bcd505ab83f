"""The model's CLI commands and vehicle-file validation, run as a user would (subprocess)."""

import math
from pathlib import Path

from clitest import run, run_json
import pytest

from halfcar_model.vehicle import PARAMETER_NAMES


def test_params_lists_every_parameter_in_si():
    p = run_json('params')
    assert list(p) == list(PARAMETER_NAMES)
    assert p['body_mass'] == 420.0 and p['front_suspension_damping'] == 1800.0
    assert p['front_tire_damping'] == 0.0


def test_modes_json_layout():
    m = run_json('modes')
    assert len(m['modes']) == 5
    assert set(m['modes'][0]) >= {'frequency_hz', 'damping_ratio'}
    for side in ('front', 'rear'):
        assert set(m['axles'][side]) >= {'natural_frequency_hz', 'damping_ratio', 'sprung_mass_kg'}
    assert m['axles']['front']['natural_frequency_hz'] == pytest.approx(
        math.sqrt(38000 / (420 * 0.7 / 1.5 + 80 * 0.8 / 1.5)) / (2 * math.pi))


def test_frf_json_layout():
    r = run_json('frf', '--speed-kmh', '30', '--freqs', '1,2,5')
    assert r['freq_hz'] == [1.0, 2.0, 5.0]
    for key in ('seat_accel', 'front_deflection', 'rear_deflection', 'front_rdl', 'rear_rdl'):
        assert len(r[key]) == 3 and all(v > 0 for v in r[key])


def test_response_json_layouts():
    h = run_json('response', '--speed-kmh', '30', '--road-class', 'C')
    assert h['band_hz'] == [0.1, 80.0]
    for key in ('seat_accel_rms', 'front_deflection_rms', 'rear_deflection_rms', 'front_rdl_rms', 'rear_rdl_rms'):
        assert h[key] > 0
    q = run_json('response', '--model', 'quarter-rear', '--speed-kmh', '30', '--road-class', 'C', '--band', '0.5,50')
    assert q['band_hz'] == [0.5, 50.0]
    assert set(q) >= {'body_accel_rms', 'deflection_rms', 'rdl_rms'}


def test_response_scales_with_road_class():
    """Each class step is 4x in G_d, so 2x in every RMS (linear model)."""
    c = run_json('response', '--speed-kmh', '30', '--road-class', 'C')
    d = run_json('response', '--speed-kmh', '30', '--road-class', 'D')
    assert d['seat_accel_rms'] == pytest.approx(2 * c['seat_accel_rms'], rel=1e-12)


def test_human_output_is_a_table():
    out = run('modes').stdout
    assert 'f_n [Hz]' in out and 'front' in out


VEHICLE = Path(__file__).resolve().parents[3] / 'config' / 'emorv.yaml'


def edited(tmp_path, old, new):
    path = tmp_path / 'vehicle.yaml'
    text = VEHICLE.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    return str(path)


@pytest.mark.parametrize('old, new, expect', [
    ('body_mass: 420.0', 'body_mass: -420.0', 'vehicle.body_mass: must be >= 0.01 kg'),
    ('body_mass: 420.0', 'body_mas: 420.0', 'unknown key vehicle.body_mas'),
    ('seat_damping: 900.0', 'seat_damping: .nan', 'must be finite'),
    ('seat_damping: 900.0', 'seat_damping: -1.0', 'must be >= 0'),
    ('seat_position: 0.10', 'seat_position: 2.0', 'must be < the wheelbase'),
    ('body_mass: 420.0', 'body_mass: 420', 'is an integer'),
    ('body_mass: 420.0', 'body_mass: heavy', 'must be a number'),
    ('ros__parameters:', 'ros_parameters:', 'expected "<node name>: ros__parameters'),
    ('body_mass: 420.0', 'body_mass: [420.0', 'vehicle.yaml:'),
])
def test_bad_vehicle_file_gives_one_line(tmp_path, old, new, expect):
    path = edited(tmp_path, old, new)
    for command in ('params', 'modes'):
        proc = run(command, '--vehicle', path, check=False)
        assert proc.returncode == 2
        assert proc.stdout == ''
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1, proc.stderr
        assert expect in lines[0] and 'vehicle.yaml' in lines[0]
        assert 'Traceback' not in proc.stderr


def test_missing_vehicle_file(tmp_path):
    proc = run('params', '--vehicle', str(tmp_path / 'nope.yaml'), check=False)
    assert proc.returncode == 2 and 'cannot read the parameter file' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_a_missing_key_takes_the_default_as_a_node_would(tmp_path):
    path = edited(tmp_path, '      front_tire_damping: 0.0            '
                            '# N s/m, c_t1: front tyre damping (optional, default 0)\n', '')
    assert run_json('params', '--vehicle', path)['front_tire_damping'] == 0.0
    path = edited(tmp_path, '      seat_mass: 80.0                    # kg, m_s: seat cushion mass plus driver\n', '')
    assert run_json('params', '--vehicle', path)['seat_mass'] == 80.0


@pytest.mark.parametrize('args, expect', [
    (('frf', '--speed-kmh', '0', '--freqs', '1'), 'speed must be > 0'),
    (('frf', '--speed-kmh', '-5', '--freqs', '1'), 'speed must be > 0'),
    (('response', '--speed-kmh', '30', '--road-class', 'Z'), 'unknown ISO 8608 road class'),
    (('response', '--speed-kmh', '30', '--band', '80,1'), 'low < high'),
])
def test_bad_arguments(args, expect):
    proc = run(*args, check=False)
    assert proc.returncode == 2
    assert expect in proc.stderr and 'Traceback' not in proc.stderr
