"""``ridecomfort optimize`` as a user runs it: the vehicle file it writes loads back, and bad
input is one line with exit status 2."""

import json

from clitest import assert_one_line_error, run
import pytest

from halfcar_model.vehicle import load_vehicle


def test_cli_writes_a_loadable_vehicle_file(tmp_path):
    out = tmp_path / 'best.yaml'
    proc = run('optimize', '--grid', '6', '--write-vehicle', str(out), '--json')
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert proc.stderr == ''                    # no progress on a non-terminal stderr
    v = load_vehicle(out)
    for name, value in doc['optimum']['parameters'].items():
        assert getattr(v, name) == pytest.approx(value, rel=1e-12)
    assert v.body_mass == load_vehicle().body_mass


@pytest.mark.parametrize('args, expect', [
    (('--alpha', '1.5'), 'alpha must be <= 1'),
    (('--grid', '57'), 'grid must be <= 37'),
    (('--speed-kmh', '-3'), 'speed_kmh must be > 0'),
    (('--road-class', 'Q'), 'unknown ISO 8608 road class'),
    (('--frequency-range', '2.0,1.5'), 'empty or inverted bounds'),
    (('--kf-bounds', '5000,1000'), 'empty or inverted bounds'),
    (('--kf-bounds', '1000,2000'), 'leave no natural frequency'),
])
def test_cli_bad_input(args, expect):
    assert_one_line_error(run('optimize', *args, '--json'), expect)
