"""``ridecomfort road generate|fit`` through the installed console script: results, and every
kind of bad input giving one line naming file and line, exit status 2 and no traceback."""

import csv
import json
from pathlib import Path

from clitest import assert_one_line_error, run
import numpy as np
import pytest

from road_profile.measured import default_measured_road

#: ISO 8608 G_d(n0) geometric means (m^3, w = 2) of the reference table of the road tests.
with open(Path(__file__).resolve().parents[2] / 'road_profile/test/reference/iso8608_road_classes.csv') as _f:
    GEOMETRIC_MEAN = {r['class']: float(r['geometric_mean']) * 1e-6
                      for r in csv.DictReader(line for line in _f if not line.startswith('#'))}
FIT_KEYS = {'Gd_n0', 'w', 'iso_class', 'Gd_n0_w2', 'iso_class_w2', 'n_range', 'samples', 'spacing_m', 'r2'}


@pytest.mark.parametrize('method', ['spectral', 'harmonic'])
def test_generate_writes_the_csv_and_fit_recovers_it(tmp_path, method):
    out = tmp_path / 'road.csv'
    proc = run('road', 'generate', '--class', 'C', '--length-m', 2000, '--dx', 0.05, '--seed', 7,
               '--method', method, '--out', out, '--json')
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary['samples'] == 40001 and summary['method'] == method and summary['seed'] == 7
    assert summary['band'] == [0.011, pytest.approx(10.0)]
    lines = out.read_text().splitlines()
    assert lines[0] == 'distance_m,elevation_m' and len(lines) == 40002
    assert lines[-1].startswith('2000.000000,')
    proc = run('road', 'fit', out, '--json')
    assert proc.returncode == 0, proc.stderr
    fit = json.loads(proc.stdout)
    assert FIT_KEYS <= set(fit)
    assert fit['iso_class_w2'] == 'C' and fit['w'] == pytest.approx(2.0, abs=0.15)
    assert fit['samples'] == 40001 and fit['spacing_m'] == pytest.approx(0.05)
    assert fit['resampled'] is None and fit['warnings'] == []


def test_generate_with_explicit_level_and_waviness(tmp_path):
    out = tmp_path / 'r.csv'
    proc = run('road', 'generate', '--gd', 1e-4, '--w', 2.5, '--length-m', 100, '--dx', 0.1, '--out', out, '--json')
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s['Gd_n0'] == 1e-4 and s['w'] == 2.5 and 'iso_class' not in s
    assert_one_line_error(run('road', 'generate', '--class', 'C', '--gd', 1e-4, '--out', out), 'not both')


def test_fit_of_the_shipped_road():
    proc = run('road', 'fit', '--json')
    assert proc.returncode == 0, proc.stderr
    fit = json.loads(proc.stdout)
    assert FIT_KEYS <= set(fit)
    assert fit['file'].endswith('measured_road_profile_1.txt')
    assert fit['samples'] == 2177 and fit['spacing_m'] == 0.25
    assert fit['iso_class_w2'] == 'B' and fit['raw_bins']['iso_class_w2'] == 'A'
    assert fit['n_range'][1] <= 2.0                       # Nyquist of 0.25 m
    text = run('road', 'fit')
    assert text.returncode == 0 and 'band fit (w = 2)' in text.stdout and ' B ' in text.stdout


def test_fit_reports_resampling(tmp_path):
    x = np.cumsum(np.r_[0, 0.1 + np.random.default_rng(1).uniform(-0.04, 0.04, 9999)])
    z = np.random.default_rng(2).normal(size=x.size) * 1e-3
    p = tmp_path / 'nonuniform.csv'
    p.write_text('distance_m,elevation_m\n' + ''.join(f'{a},{b}\n' for a, b in zip(x, z)))
    fit = json.loads(run('road', 'fit', p, '--json').stdout)
    assert fit['samples_read'] == 10000
    assert fit['resampled']['from_samples'] == 10000 and fit['resampled']['to_samples'] == fit['samples']


def write(tmp_path, text, name='bad.txt'):
    p = tmp_path / name
    p.write_text(text)
    return p


MEASURED = np.loadtxt(default_measured_road())


@pytest.mark.parametrize('text, fragments', [
    ('', ['empty file']),
    ('0.0\n0.25\n0.5\n', ['line 1', 'expected 2 columns']),
    ('0 0\n0.25 0.001\n0.5 1e-3x\n', ['line 3', "'1e-3x' is not a number"]),
    ('distance_m,elevation_m\n0,0\n0.25,nan\n', ['line 3', 'not a finite number']),
    ('0 0\n0.25 inf\n', ['line 2', 'not a finite number']),
    ('0 0\n0.25 0\n0.2 0\n', ['line 3', 'distances must increase']),
    ('0 0\n0.25 0\n0.25 0\n', ['line 3', 'duplicate distance']),
    ('0 0\n0.25 0.001\n0.5 -0.001\n0.75 0\n', ['needs at least', 'samples']),
    (''.join(f'{a} {b * 1000}\n' for a, b in MEASURED), ['implausible', 'in mm']),
])
def test_bad_files(tmp_path, text, fragments):
    p = write(tmp_path, text)
    proc = run('road', 'fit', p)
    assert_one_line_error(proc, str(p), *fragments)


def test_mm_file_with_its_unit_or_forced(tmp_path):
    p = write(tmp_path, ''.join(f'{a} {b * 1000}\n' for a, b in MEASURED))
    in_mm = json.loads(run('road', 'fit', p, '--elevation-unit', 'mm', '--json').stdout)
    shipped = json.loads(run('road', 'fit', '--json').stdout)
    assert in_mm['Gd_n0_w2'] == pytest.approx(shipped['Gd_n0_w2'], rel=1e-6)
    forced = run('road', 'fit', p, '--force', '--json')
    assert forced.returncode == 0 and 'warning' in forced.stderr
    assert json.loads(forced.stdout)['warnings'][0].count('implausible') == 1
    header = write(tmp_path, 'distance_m,elevation_mm\n' + ''.join(f'{a},{b * 1000}\n' for a, b in MEASURED),
                   'mm.csv')
    assert json.loads(run('road', 'fit', header, '--json').stdout)['iso_class_w2'] == shipped['iso_class_w2']


def test_missing_file():
    assert_one_line_error(run('road', 'fit', '/nonexistent/road.txt'), '/nonexistent/road.txt')


@pytest.mark.parametrize('args, fragment', [
    (['--dx', '0'], 'spacing must be > 0'),
    (['--dx', '-0.01'], 'spacing must be > 0'),
    (['--length-m', '0'], 'road length must be > 0'),
    (['--dx', '0.25', '--band', '0.011,2.83'], 'carries at most 2 cycles/m'),
    (['--class', 'Z'], 'unknown ISO 8608 road class'),
    (['--band', '2,1'], 'a band needs 0 < low < high'),
    (['--seed', '-1'], 'seed must be >= 0'),
])
def test_bad_generate_arguments(tmp_path, args, fragment):
    assert_one_line_error(run('road', 'generate', '--out', tmp_path / 'r.csv', *args), fragment)


def test_the_parser_offers_what_the_library_knows():
    from ridecomfort.commands import road as commands
    from road_profile import psd, synthesis
    assert commands.METHODS == synthesis.METHODS
    assert set(commands.BANDS) == set(psd.BANDS_PER_OCTAVE)


def test_class_levels_of_the_reference_table_are_the_generated_levels(tmp_path):
    for name in 'AH':
        proc = run('road', 'generate', '--class', name, '--length-m', 10, '--dx', 0.5,
                   '--out', tmp_path / 'r.csv', '--json')
        assert json.loads(proc.stdout)['Gd_n0'] == pytest.approx(GEOMETRIC_MEAN[name])
