"""``ridecomfort study`` and ``bag analyze-many``: a SPEC error is one line naming the key or
value; every cell's values are what ``ridecomfort optimize`` / ``response`` / ``simulate`` give
for that cell (run as a user runs them); ``--resume`` computes only the missing tasks and
changes no number; the same numbers serially, on a LocalCluster and on a two-worker cluster of
``dask scheduler`` / ``dask worker`` processes on loopback; a worker killed mid-study costs
nothing but time; an unreachable scheduler is one line; a broken bag among good ones is its own
failed row.

The CLI runs here with single-threaded BLAS (as the study's tasks run, see
:mod:`ride_analysis.cluster`): the optimiser's SLSQP step goes through LAPACK, whose sums differ
in the last digits with the thread count, so only then are the refined designs bit for bit the
same."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

from clitest import COMMAND, assert_one_line_error, run
import pyarrow.parquet as pq
import pytest
import yaml

from comfort_eval.bag_analysis import analyze_bag
from halfcar_model.vehicle import default_vehicle, vehicle_yaml
from ride_analysis.cluster import executor
from ride_analysis.fleet import analyze_many, synthetic_drive_bag
from ride_analysis.study.run import run_study
from ride_analysis.study.spec import SpecError, load_spec, parse_spec

EMORV = str(Path(__file__).resolve().parents[3] / 'config' / 'emorv.yaml')
LIGHT = 'emorv body_mass=380'
#: 3 vehicles x 2 roads x 2 speeds x 4 designs; the design point (iso:C at 30 km/h) is a cell.
SPEC = {'vehicles': [EMORV, {'base': EMORV, 'vary': {'body_mass': [380.0, 500.0]}}],
        'roads': ['iso:B', 'iso:C'], 'speeds_kmh': [20, 30], 'optimizer': {'grid': 4}}
#: 3 design points, 3 re-optimisations on iso:B (on iso:C it is the design point), 6 cell tasks.
TASKS = 3 + 3 + 6
CELLS = 3 * 2 * 2 * 4
ALPHA = 0.652               # the paper's comfort weight (the optimiser's default)
METRICS = ('seat_aw', 'front_rdl_rms', 'rear_rdl_rms', 'front_deflection_3sigma',
           'rear_deflection_3sigma')
TIMEOUT = 180.0
#: ``python -m ridecomfort.cli`` with Ctrl-C raising KeyboardInterrupt, whatever the parent's
#: SIGINT disposition was.
INTERRUPTIBLE_CLI = ('import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); '
                     "sys.argv[0] = 'ridecomfort'; runpy.run_module('ridecomfort.cli', run_name='__main__')")
BLAS_ENV = ('OMP_NUM_THREADS', 'OPENBLAS_NUM_THREADS', 'MKL_NUM_THREADS')


def write_spec(path: Path, spec: dict) -> Path:
    path.write_text(yaml.safe_dump(spec), encoding='utf-8')
    return path


def run_all(*commands, timeout: float = 300) -> list[dict]:
    """The ``--json`` results of ``ridecomfort`` commands run as a user runs them, side by side
    (each is mostly start-up), with single-threaded BLAS; every one must succeed."""
    env = {k: v for k, v in os.environ.items() if k != 'RIDECOMFORT_DEBUG'}
    env.update({name: '1' for name in BLAS_ENV})
    procs = [subprocess.Popen([*COMMAND, *map(str, args), '--json'], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for args in commands]
    try:
        done = []
        for proc in procs:
            out, err = proc.communicate(timeout=timeout)
            assert proc.returncode == 0, err
            done.append(json.loads(out))
        return done
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()


@pytest.fixture(scope='module')
def cli(tmp_path_factory):
    """The SPEC run as a user runs it (serially: the reference of the cluster runs), and the
    CLI's own answers for some of its cells: ``optimize`` of the lighter vehicle at the design
    point (writing its optimum) and on iso:B, ``simulate`` of a time-domain cell, then
    ``response`` of that optimum off the design point."""
    tmp = tmp_path_factory.mktemp('study')
    light = tmp / 'light.yaml'
    light.write_text(vehicle_yaml(default_vehicle().replace(body_mass=380.0)), encoding='utf-8')
    summary, at_c, at_b, simulated = run_all(
        ('study', write_spec(tmp / 'spec.yaml', SPEC), '--out', tmp / 'out',
         '--scheduler', 'none'),
        ('optimize', '--vehicle', light, '--road', 'iso:C', '--speed-kmh', '30', '--grid', '4',
         '--write-vehicle', tmp / 'best.yaml'),
        ('optimize', '--vehicle', light, '--road', 'iso:B', '--speed-kmh', '30', '--grid', '4'),
        ('simulate', '--vehicle', EMORV, '--road', 'iso:B', '--speed-kmh', '20', '--seed', '3',
         '--duration-s', '5', '--fs', '500'))
    response, = run_all(('response', '--vehicle', tmp / 'best.yaml', '--road', 'iso:B',
                         '--speed-kmh', '20'))
    return {'summary': summary, 'out': tmp / 'out', 'rows': table(tmp / 'out').to_pylist(),
            'optimize': {'iso:C': at_c, 'iso:B': at_b}, 'simulate': simulated,
            'response': response}


def table(out: Path):
    """A study's table as written."""
    return pq.read_table(out / 'study.parquet')


def cell(rows, vehicle, road, speed, design):
    key = (vehicle, road, speed, design)
    found = [r for r in rows if (r['vehicle'], r['road'], r['speed_kmh'], r['design']) == key]
    assert len(found) == 1, (vehicle, road, speed, design)
    return found[0]


# -- the SPEC ----------------------------------------------------------------------------------

def varied(values) -> dict:
    return {'vehicles': [{'base': EMORV, 'vary': values}]}


@pytest.mark.parametrize('change, expect', [
    ({'speed': [30]}, "unknown key 'speed'"),
    (varied({'body_mas': [380]}), "vehicles[0].vary: unknown vehicle parameter 'body_mas'"),
    (varied({'body_mass': [-5]}), 'vehicle.body_mass: must be >= 0.01'),
    (varied({'body_mass': 380}), 'vehicles[0].vary.body_mass: expected a non-empty list'),
    ({'vehicles': [{'bsae': EMORV}]}, "vehicles[0]: unknown key 'bsae'"),
    ({'vehicles': ['nothing.yaml']}, "vehicles[0]: no such vehicle file 'nothing.yaml'"),
    ({'roads': ['iso:Q']}, 'roads[0]: unknown ISO 8608 road class'),
    ({'roads': ['iso:C', 'no_such_road.csv']}, "roads[1]: no such road file 'no_such_road.csv'"),
    ({'roads': ['iso:C', 'iso:c']}, "roads: 'iso:c' is listed twice"),
    ({'speeds_kmh': [20, 0]}, 'speeds_kmh[1]: speed_kmh must be > 0'),
    ({'designs': ['reference', 'optimal']}, "designs: unknown design 'optimal'"),
    ({'method': 'tim'}, "method: unknown method 'tim'"),
    ({'seeds': [1, 2]}, 'seeds: only with method: time'),
    ({'method': 'time', 'seeds': [1, -2]}, 'seeds[1]: expected a whole number >= 0'),
    ({'method': 'time', 'time': {'fs': 500}}, "time: unknown key 'fs'"),
    ({'optimizer': {'gird': 4}}, "optimizer: unknown key 'gird'"),
    ({'optimizer': {'alpha': 2.0}}, 'optimizer.alpha: alpha must be <= 1'),
    ({'optimizer': {'road': 'iso:Z'}}, 'optimizer.road: unknown ISO 8608 road class'),
])
def test_spec_errors_name_the_key_or_value(tmp_path, change, expect):
    with pytest.raises(SpecError) as error:
        parse_spec({**SPEC, **change}, tmp_path, 'study.yaml')
    message = str(error.value)
    assert expect in message and message.startswith('study.yaml: '), message
    assert '\n' not in message


def test_spec_error_on_the_command_line(tmp_path):
    spec = write_spec(tmp_path / 'bad.yaml', {**SPEC, 'speed': [30]})
    assert_one_line_error(run('study', spec, '--out', tmp_path / 'out'), "unknown key 'speed'",
                          'bad.yaml')
    (tmp_path / 'broken.yaml').write_text('vehicles: [a\n', encoding='utf-8')
    with pytest.raises(SpecError, match='not valid YAML at line'):
        load_spec(tmp_path / 'broken.yaml')


# -- the cells against the CLI -----------------------------------------------------------------

def test_the_study_writes_its_outputs(cli):
    summary, out, rows = cli['summary'], cli['out'], cli['rows']
    assert summary['cells'] == len(rows) == CELLS
    assert summary['tasks'] == {'total': TASKS, 'computed': TASKS, 'resumed': 0}
    figures = {f'{kind}_{road}.png' for kind in ('aw_vs_speed', 'heatmap_body_mass_speed_kmh')
               for road in ('iso_B', 'iso_C')}
    assert {'study.parquet', 'study.csv', 'study.json', 'spec.yaml', 'parts'} | figures <= \
        {p.name for p in out.iterdir()}
    doc = json.loads((out / 'study.json').read_text())
    assert doc['provenance']['versions']['dask'] and doc['provenance']['versions']['pyarrow']
    assert doc['spec']['vehicles'][1]['parameters']['body_mass'] == 380.0
    assert rows[0]['vehicle'] == 'emorv' and rows[-1]['vehicle'] == 'emorv body_mass=500'
    assert [r['design'] for r in rows[:4]] == ['reference', 'quarter_car', 'optimum', 'reoptimize']
    # the CSV holds the same numbers (shortest round-trip repr)
    lines = (out / 'study.csv').read_text().splitlines()
    first = dict(zip(lines[0].split(','), lines[1].split(',')))
    assert float(first['seat_aw']) == rows[0]['seat_aw']
    assert first['feasible'] == str(rows[0]['feasible']).lower()


def test_cells_equal_the_optimizer_cli(cli):
    """At the design point (iso:C, 30 km/h) the reference, quarter-car and optimum cells are
    ``ridecomfort optimize``'s three designs; on iso:B at 30 km/h the re-optimised cell is
    ``optimize --road iso:B``'s optimum; bit for bit."""
    for road, designs in (('iso:C', {'reference': 'reference', 'quarter_car': 'quarter_car',
                                     'optimum': 'optimum'}),
                          ('iso:B', {'reference': 'reference', 'reoptimize': 'optimum'})):
        for design, entry in designs.items():
            row, want = cell(cli['rows'], LIGHT, road, 30.0, design), cli['optimize'][road][entry]
            assert row['objective'] == want['objective'] and row['feasible'] == want['feasible']
            for key in METRICS:
                assert row[key] == want['metrics'][key], (road, design, key)
            for key, value in want['parameters'].items():
                assert row[key] == value
            assert row['violated'] == ','.join(want['violated'])


def test_cells_off_the_design_point_equal_the_response_cli(cli):
    """The optimum designed for iso:C at 30 km/h, driven on iso:B at 20 km/h: ``ridecomfort
    response`` of its vehicle file (the model's direct frequency response, not the optimiser's
    fused evaluation: equal to rounding), and the objective is the paper's
    F = alpha a_w/a_w0 + (1 - alpha)/2 (RDL_f/RDL_f0 + RDL_r/RDL_r0) against the reference."""
    got, rows = cli['response'], cli['rows']
    row, ref = (cell(rows, LIGHT, 'iso:B', 20.0, d) for d in ('optimum', 'reference'))
    assert row['seat_aw'] == pytest.approx(got['seat_aw'], rel=1e-10)
    for side in ('front', 'rear'):
        assert row[f'{side}_rdl_rms'] == pytest.approx(got[f'{side}_rdl_rms'], rel=1e-10)
        assert row[f'{side}_deflection_3sigma'] == pytest.approx(3 * got[f'{side}_deflection_rms'],
                                                                 rel=1e-10)
    rdl = row['front_rdl_rms'] / ref['front_rdl_rms'] + row['rear_rdl_rms'] / ref['rear_rdl_rms']
    F = ALPHA * row['seat_aw'] / ref['seat_aw'] + (1 - ALPHA) / 2 * rdl
    assert row['objective'] == pytest.approx(F, rel=1e-12)
    assert ref['objective'] == pytest.approx(1.0, rel=1e-12)


def test_time_domain_cells_equal_the_simulate_cli(cli, tmp_path):
    spec = parse_spec({'vehicles': [EMORV], 'roads': ['iso:B'], 'speeds_kmh': [20],
                       'designs': ['reference', 'optimum'], 'method': 'time', 'seeds': [3],
                       'time': {'fs_hz': 500, 'duration_s': 5}, 'optimizer': {'grid': 4}},
                      tmp_path)
    summary = run_study(spec, tmp_path / 'out', scheduler='none', figures=False)
    rows = table(tmp_path / 'out').to_pylist()
    assert summary.cells == 2 and [r['seed'] for r in rows] == [3, 3]
    got, ref = cli['simulate'], rows[0]
    assert ref['design'] == 'reference' and ref['objective'] == pytest.approx(1.0, rel=1e-12)
    assert (ref['seat_aw'], ref['seat_mtvv'], ref['seat_vdv']) == \
        (got['seat_aw'], got['seat_mtvv'], got['seat_vdv'])
    for side in ('front', 'rear'):
        assert ref[f'{side}_rdl_rms'] == got['rdl'][side]['rms']
        assert ref[f'{side}_deflection_3sigma'] == got['deflection'][side]['three_sigma']
        assert ref[f'{side}_lift_off_fraction'] == got['rdl'][side]['lift_off_fraction']
    assert rows[1]['design'] == 'optimum' and rows[1]['seat_aw'] < ref['seat_aw']


# -- resume ------------------------------------------------------------------------------------

def test_resume_computes_only_the_missing_tasks(cli, tmp_path):
    again = tmp_path / 'again'
    shutil.copytree(cli['out'], again)
    for name in ('study.parquet', 'study.csv', 'study.json'):
        (again / name).unlink()
    cells = sorted((again / 'parts').glob('cells-*.json'))
    cells[0].unlink()                                   # as if the run had stopped before these
    cells[1].write_text('{"key": "cel', encoding='utf-8')          # a part cut short by a kill
    summary = run_study(load_spec(cli['out'] / 'spec.yaml'), again, scheduler='none', resume=True,
                        figures=False)
    assert summary.tasks == {'total': TASKS, 'computed': 2, 'resumed': TASKS - 2}
    assert summary.cells_computed == 2 * 2 * 4
    assert table(again).to_pylist() == cli['rows']
    # resumed with nothing left: no cluster is started
    summary = run_study(load_spec(cli['out'] / 'spec.yaml'), again, resume=True, figures=False)
    assert summary.tasks['computed'] == 0 and summary.workers == 0
    assert table(again).to_pylist() == cli['rows']


def test_without_resume_everything_is_computed_again(tmp_path):
    # two labels for one vehicle: one task, both vehicles' rows
    spec = parse_spec({'vehicles': [EMORV, {'base': EMORV, 'label': 'twin'}], 'roads': ['iso:C'],
                       'speeds_kmh': [30], 'designs': ['reference']}, tmp_path)
    for _ in range(2):
        summary = run_study(spec, tmp_path / 'out', scheduler='none', figures=False)
        assert summary.tasks == {'total': 1, 'computed': 1, 'resumed': 0}
    rows = table(tmp_path / 'out').to_pylist()
    assert [r['vehicle'] for r in rows] == ['emorv', 'twin']
    assert rows[0]['seat_aw'] == rows[1]['seat_aw']


def test_an_interrupted_study_resumes(tmp_path):
    """Ctrl-C (SIGINT) in the middle of a serial study: the finished tasks stay in DIR/parts,
    and --resume computes exactly the others. (A finer grid, so that the signal lands while
    work is left however loaded the machine: the first task is done after ~2 s here and ~3.5 s
    of work follow; with grid 10, 0.6 s.)"""
    spec = write_spec(tmp_path / 'spec.yaml', {**SPEC, 'optimizer': {'grid': 20}})
    env = {k: v for k, v in os.environ.items() if k != 'RIDECOMFORT_DEBUG'}
    # Ctrl-C as in a terminal: a suite started in the background (`make test &` in a script)
    # runs with SIGINT ignored, which a child inherits, and Python then keeps it ignored
    proc = subprocess.Popen([sys.executable, '-c', INTERRUPTIBLE_CLI, 'study', str(spec), '--out',
                             str(tmp_path / 'out'), '--scheduler', 'none', '--no-figures'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: list((tmp_path / 'out' / 'parts').glob('*.json'))
                 if (tmp_path / 'out' / 'parts').is_dir() else None, TIMEOUT, 'a finished task')
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=TIMEOUT)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130 and err == '', err
    kept = len(list((tmp_path / 'out' / 'parts').glob('*.json')))
    assert 0 < kept < TASKS and not (tmp_path / 'out' / 'study.parquet').exists()
    summary = run_study(load_spec(spec), tmp_path / 'out', scheduler='none', resume=True,
                        figures=False)
    assert summary.tasks == {'total': TASKS, 'computed': TASKS - kept, 'resumed': kept}
    assert table(tmp_path / 'out').num_rows == CELLS


# -- on clusters -------------------------------------------------------------------------------

def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def wait_for(condition, timeout: float, what: str, interval: float = 0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f'timed out after {timeout:g} s waiting for {what}')


def _connect(address):
    from distributed import Client
    with contextlib.suppress(OSError, TimeoutError):
        return Client(address, timeout=2)
    return None


@pytest.fixture(scope='module')
def cluster():
    """``dask scheduler`` and two ``dask worker`` processes (no nanny: killing one loses it) on
    127.0.0.1; yields (address, {worker address: process})."""
    dask = [sys.executable, '-m', 'dask']
    port = free_port()
    address = f'tcp://127.0.0.1:{port}'
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [subprocess.Popen([*dask, 'scheduler', '--host', '127.0.0.1', '--port', str(port),
                               '--no-dashboard'], **quiet)]
    workers = {}
    try:
        for _ in range(2):
            worker_port = free_port()
            proc = subprocess.Popen([*dask, 'worker', address, '--nthreads', '1', '--no-nanny',
                                     '--no-dashboard', '--host', '127.0.0.1', '--worker-port',
                                     str(worker_port), '--death-timeout', '60'], **quiet)
            procs.append(proc)
            workers[f'tcp://127.0.0.1:{worker_port}'] = proc
        deadline = time.monotonic() + TIMEOUT
        with wait_for(lambda: _connect(address), TIMEOUT, 'the scheduler', interval=0.2) as client:
            client.wait_for_workers(2, timeout=max(1.0, deadline - time.monotonic()))
        yield address, workers
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def test_the_same_numbers_serially_locally_and_on_a_cluster(cli, cluster, tmp_path):
    address, _ = cluster
    spec = parse_spec(SPEC, tmp_path)
    local = run_study(spec, tmp_path / 'local', workers=2, figures=False)
    remote = run_study(spec, tmp_path / 'remote', scheduler=address, figures=False)
    assert local.workers == remote.workers == 2 and 'LocalCluster' in local.executor
    serial = cli['out']
    assert table(serial).num_rows == CELLS
    for out in (tmp_path / 'local', tmp_path / 'remote'):
        assert table(out).equals(table(serial))
        assert (out / 'study.csv').read_bytes() == (serial / 'study.csv').read_bytes()


def test_a_fleet_with_a_broken_bag(cluster, tmp_path):
    address, _ = cluster
    fleet = tmp_path / 'fleet'
    for i in range(3):
        synthetic_drive_bag(fleet / f'drive{i}', duration_s=10.0, fs=200.0, seed=i,
                            aw_target=0.3 + 0.1 * i)
    (fleet / 'broken').mkdir()
    (fleet / 'broken' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [\n')
    (fleet / 'cut.mcap').write_bytes((fleet / 'drive1' / 'drive1_0.mcap').read_bytes()[:300])
    pattern = str(fleet / '**' / 'metadata.yaml')
    summary = analyze_many([fleet / 'cut.mcap'], pattern, tmp_path / 'remote', scheduler=address)
    assert (summary['bags'], summary['ok'], summary['failed']) == (5, 3, 2)
    assert [f['bag'] for f in summary['failures']] == [str(fleet / 'cut.mcap'),
                                                       str(fleet / 'broken' / 'metadata.yaml')]
    assert all(f['error'] for f in summary['failures'])
    rows = pq.read_table(tmp_path / 'remote' / 'fleet.parquet').to_pylist()
    assert [r['name'] for r in rows] == ['cut', 'broken', 'drive0', 'drive1', 'drive2']
    assert [r['status'] for r in rows] == ['failed', 'failed', 'ok', 'ok', 'ok']
    # each task is exactly what `ridecomfort bag analyze` reports of its bag
    want, got = analyze_bag(str(fleet / 'drive2')), rows[4]
    assert (got['seat_aw'], got['seat_mtvv'], got['seat_vdv'], got['samples']) == \
        (want.seat['aw'], want.seat['mtvv'], want.seat['vdv'], want.seat['samples'])
    assert got['front_rdl_rms'] == want.rdl['front']['rms']
    assert got['rear_deflection_3sigma'] == want.deflection['rear']['three_sigma']
    # and the same table serially, from the command line
    proc = run('bag', 'analyze-many', fleet / 'cut.mcap', '--glob', pattern, '--scheduler', 'none',
               '--out', tmp_path / 'serial', check=True)
    assert '5 bags' in proc.stdout and '2 failed' in proc.stdout
    assert (tmp_path / 'serial' / 'fleet.csv').read_bytes() == \
        (tmp_path / 'remote' / 'fleet.csv').read_bytes()


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    spec = write_spec(tmp_path / 'spec.yaml', {'vehicles': [EMORV], 'roads': ['iso:C'],
                                               'speeds_kmh': [30], 'designs': ['reference']})
    nobody = f'tcp://127.0.0.1:{free_port()}'
    assert_one_line_error(run('study', spec, '--out', tmp_path / 'out', '--scheduler', nobody),
                          'cannot reach the Dask scheduler', 'within 5 s')
    with pytest.raises(ValueError, match='^workers sizes the local cluster') as error:
        with executor('none', 2):          # the library names its arguments, the CLI its flags
            pass
    assert error.value.arguments == ('workers', 'scheduler')
    assert_one_line_error(run('study', spec, '--out', tmp_path / 'out', '--scheduler', 'none', '--workers', '2'),
                          '--workers sizes the local cluster; an existing cluster (--scheduler ADDRESS)',
                          '--scheduler none runs serially')


def test_a_worker_killed_mid_study(cli, cluster, tmp_path):
    """Kill a worker while it runs a task (SIGKILL, no nanny to restart it): the scheduler runs
    its tasks on the other worker and the study's numbers are unchanged."""
    address, workers = cluster
    alive = {a: p for a, p in workers.items() if p.poll() is None}
    if len(alive) < 2:
        pytest.skip('the cluster lost a worker before this test')
    out, result, failure = tmp_path / 'killed', {}, []

    def study():
        try:
            result['summary'] = run_study(parse_spec(SPEC, tmp_path), out, scheduler=address,
                                          figures=False)
        except BaseException as exc:            # reported by the test thread
            failure.append(exc)

    def finished():
        return list((out / 'parts').glob('*.json')) if (out / 'parts').is_dir() else None

    thread = threading.Thread(target=study)
    with _connect(address) as monitor:
        thread.start()
        wait_for(finished, TIMEOUT, 'the first finished task')
        victim = wait_for(lambda: next((a for a, keys in monitor.processing().items()
                                        if keys and a in alive), None),
                          TIMEOUT, 'a worker running a task')
        finished_before = len(finished())
        os.kill(alive[victim].pid, signal.SIGKILL)
        alive[victim].wait(timeout=30)
        thread.join(TIMEOUT)
    assert not thread.is_alive() and not failure, failure
    tasks = result['summary'].tasks
    assert finished_before < tasks['total'] and tasks['computed'] == tasks['total']
    assert table(out).equals(table(cli['out']))
