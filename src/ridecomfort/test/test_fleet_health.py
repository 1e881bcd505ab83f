"""``ridecomfort fleet health`` (issue 24): a fleet of simulated vehicles whose drives go over
roads nobody profiled. One vehicle's front damper loses 30 % over ten drives: it is flagged,
and no other parameter of either vehicle is. The tables of a LocalCluster and of the serial
run are identical; a bag that cannot be identified is a failure, and the rest go on."""

from __future__ import annotations

import csv

import pyarrow.parquet as pq
import pytest
from test_validate_identify import assert_one_line_error

from halfcar_model.vehicle import default_vehicle
from ride_analysis.drive_bags import START_NS, simulated_drive, write_drive_bag
from ride_analysis.fleet_health import HEALTH_COLUMNS, bag_identity

DAY_NS = 86_400 * 10**9
ROADS = (('B', 20.0), ('C', 30.0), ('D', 40.0), ('C', 25.0), ('B', 35.0))
LOSS = 0.30


def worn(i: int) -> float:
    """The front damper of car_a on its i-th drive: 30 % lost by the tenth, linearly."""
    return 1.0 - LOSS * i / 9


@pytest.fixture(scope='module')
def fleet(tmp_path_factory):
    """car_a: ten drives, its front damper wearing; car_b (stiffer rear, other sensor gains):
    five drives, healthy. The vehicle id is in half of the bags' custom_data, the folder names
    it in the others; one bag has no wheel sensors."""
    root = tmp_path_factory.mktemp('fleet')
    v = default_vehicle()
    cars = {
        'car_a': (10, {'front_wheel': 1.01, 'rear_body': 0.99, 'seat': 1.01}),
        'car_b': (5, {'rear_wheel': 0.99, 'front_body': 1.01}),
    }
    for car, (drives, gains) in cars.items():
        for i in range(drives):
            truth = (v.replace(front_suspension_damping=worn(i) * v.front_suspension_damping)
                     if car == 'car_a' else v.replace(rear_suspension_stiffness=48_000.0))
            road, kmh = ROADS[i % len(ROADS)]
            sim = simulated_drive(truth, road, kmh, 200.0, 20.0, seed=37 * len(car) + 5 * i,
                                  gains=gains, start_ns=START_NS + i * DAY_NS)
            write_drive_bag(root / car / f'drive_{i:02d}', sim,
                            vehicle_id=car if i % 2 else None)
    sim = simulated_drive(v, 'C', 30.0, 200.0, 20.0, seed=99, start_ns=START_NS + 20 * DAY_NS)
    write_drive_bag(root / 'car_b' / 'drive_99', sim, channels=('seat', 'front_body', 'rear_body'))
    return root


def cli(*args):
    """``ridecomfort`` in this process: status, stdout, stderr (argparse's usage errors too)."""
    import contextlib
    import io

    from ridecomfort.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main([str(a) for a in args])
        except SystemExit as exc:
            status = exc.code
    return status, out.getvalue(), err.getvalue()


def read_csv(path):
    with open(path, newline='', encoding='utf-8') as f:
        return list(csv.DictReader(f))


def test_the_worn_damper_is_flagged_and_nothing_else(fleet, tmp_path):
    pattern = str(fleet / '**' / 'metadata.yaml')
    status, text, err = cli('fleet', 'health', '--glob', pattern, '--out', tmp_path / 'serial',
                            '--scheduler', 'none')
    assert status == 0, err
    rows = read_csv(tmp_path / 'serial' / 'health.csv')
    assert list(rows[0]) == [name for name, _ in HEALTH_COLUMNS]
    assert {r['vehicle_id'] for r in rows} == {'car_a', 'car_b'}
    assert len(rows) == 4 * 15                          # 15 drives (the 16th has no wheel sensors)
    alerts = read_csv(tmp_path / 'serial' / 'alerts.csv')
    assert alerts and {(a['vehicle_id'], a['parameter']) for a in alerts} == \
        {('car_a', 'front_suspension_damping')}
    # the alerted drives are the late ones, and the last change is the loss against the baseline
    flagged = sorted(int(a['bag'].split('drive_')[1][:2]) for a in alerts)
    assert flagged == list(range(flagged[0], 10)) and 5 <= flagged[0] <= 7, flagged
    damper = [r for r in rows if r['vehicle_id'] == 'car_a'
              and r['parameter'] == 'front_suspension_damping']
    assert [r['start_time'][:10] for r in damper] == \
        [f'2023-11-{14 + i}' for i in range(10)]        # in date order
    true_baseline = sum(worn(i) for i in range(3)) / 3
    assert float(damper[-1]['change']) == pytest.approx(worn(9) / true_baseline - 1, abs=0.03)
    v = default_vehicle()
    for r in damper:
        i = int(r['bag'].split('drive_')[1][:2])
        assert float(r['value']) == pytest.approx(worn(i) * v.front_suspension_damping, rel=0.03)
    # the healthy parameters stay near their baselines
    for r in rows:
        if r['parameter'] != 'front_suspension_damping' or r['vehicle_id'] != 'car_a':
            assert abs(float(r['change'])) < 0.05, r
    assert 'ALERT car_a front_suspension_damping' in text
    assert sum(line.startswith('ALERT') for line in text.splitlines()) == 1
    assert 'FAILED' in text and 'drive_99' in text and '/vehicle/wheel/front/imu' in text
    for car in ('car_a', 'car_b'):
        png = tmp_path / 'serial' / f'health_{car}.png'
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    # the same on a LocalCluster, to the bit
    status, text_local, err = cli('fleet', 'health', '--glob', pattern, '--out',
                                  tmp_path / 'local', '--workers', '2', '--json')
    assert status == 0, err
    for name in ('health.csv', 'alerts.csv'):
        assert (tmp_path / 'local' / name).read_bytes() == (tmp_path / 'serial' / name).read_bytes()
    assert pq.read_table(tmp_path / 'local' / 'health.parquet').equals(
        pq.read_table(tmp_path / 'serial' / 'health.parquet'))
    assert '"executor": "LocalCluster, 2 worker processes"' in text_local


def test_vehicle_from_custom_data_else_the_folder_and_bad_options(fleet, tmp_path):
    assert bag_identity(fleet / 'car_a' / 'drive_01')[0] == 'car_a'     # custom_data
    assert bag_identity(fleet / 'car_a' / 'drive_00' / 'metadata.yaml')[0] == 'car_a'   # folder
    assert bag_identity(fleet / 'car_a' / 'drive_00')[1] == START_NS + 20_000
    mcap = next((fleet / 'car_b' / 'drive_00').glob('*.mcap'))
    assert bag_identity(mcap)[0] == 'car_b'                          # a file of the bag
    bare = tmp_path / 'car_c' / 'drive.mcap'
    bare.parent.mkdir()
    bare.write_bytes(mcap.read_bytes())
    assert bag_identity(bare)[0] == 'car_c'                          # a bare .mcap
    bag = fleet / 'car_b' / 'drive_00'
    assert_one_line_error(cli('fleet', 'health', '--out', tmp_path / 'x'), 'PATH ... or --glob')
    assert_one_line_error(cli('fleet', 'health', bag, '--out', tmp_path / 'x', '--tolerance', '0'),
                          '--tolerance')
    assert_one_line_error(cli('fleet', 'health', bag, '--out', tmp_path / 'x', '--parameters',
                              'front_tire_stiffness'), 'not in the road-free model')
    assert_one_line_error(cli('fleet', 'health', '--glob', str(tmp_path / 'none' / '*.yaml'),
                              '--out', tmp_path / 'x', '--scheduler', 'none'), 'no file matches --glob')
