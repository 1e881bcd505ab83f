"""What starting a node or a light command loads: the start-up ``bench_startup`` measures
stays close to a minimal rclpy node's, or to ``python -c "import numpy"``, only while the heavy
packages load where they are used (no timing here: which modules are in ``sys.modules``)."""

from __future__ import annotations

import json
from pathlib import Path
import subprocess
import sys
import textwrap

import pytest

#: Loaded by none of the node modules nor by the light verbs.
HEAVY = ('scipy', 'numba', 'llvmlite', 'matplotlib', 'dask', 'distributed', 'pandas', 'pyarrow', 'foxglove')
NODE_MODULES = ('road_profile.road_profile_node', 'halfcar_model.halfcar_model_node',
                'comfort_eval.comfort_eval_node', 'suspension_optimizer.suspension_optimizer_node',
                'ride_bag.bag_recorder_node', 'ride_bag.bag_player_node')
#: The verbs the issue calls light, and what each may not load (without a vehicle file, no YAML
#: reader either).
LIGHT = {
    ('params', '--json'): HEAVY + ('yaml',),
    ('modes',): HEAVY + ('yaml',),
    ('frf', '--speed-kmh', '30', '--freqs', '1,2,5'): HEAVY + ('yaml',),
    ('bag', 'info', '{bag}'): HEAVY,
    ('--help',): HEAVY + ('numpy',),
    ('optimize', '--json', '--grid', '4'): tuple(m for m in HEAVY if m != 'scipy'),
}


def loaded_after(statements: list[str]) -> list[list[str]]:
    """In a fresh interpreter, the top-level packages loaded after each statement."""
    code = textwrap.dedent('''
        import contextlib, io, json, sys
        out = []
        for statement in json.loads(sys.argv[1]):
            with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):
                exec(statement)
            out.append(sorted({m.partition('.')[0] for m in sys.modules}))
        print(json.dumps(out))
        ''')
    done = subprocess.run([sys.executable, '-c', code, json.dumps(statements)], capture_output=True, text=True,
                          timeout=300, check=True)
    return json.loads(done.stdout)


def test_the_node_modules_load_no_heavy_package():
    after = loaded_after([f'import {m}' for m in NODE_MODULES])
    for module, loaded in zip(NODE_MODULES, after):
        assert not set(HEAVY) & set(loaded), f'{module} loads {sorted(set(HEAVY) & set(loaded))}'


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    import numpy as np

    from ride_bag.cdr.encode import imu_messages
    from ride_bag.writer import BagWriter
    path = tmp_path_factory.mktemp('bag') / 'drive'
    stamps = np.arange(1, 11, dtype=np.int64) * 5_000_000
    with BagWriter(path) as writer:
        writer.add_topic('/vehicle/seat/imu', 'sensor_msgs/msg/Imu')
        for t, data in zip(stamps, imu_messages(stamps, np.tile([0.0, 0.0, 9.8], (10, 1)))):
            writer.write('/vehicle/seat/imu', data, int(t))
    return path


@pytest.mark.parametrize('argv', list(LIGHT), ids=lambda argv: ' '.join(argv[:2]))
def test_a_light_command_loads_no_heavy_package(argv, bag):
    args = [a.format(bag=bag) for a in argv]
    (loaded,) = loaded_after([f'from ridecomfort.cli import main; main({args!r})'])
    assert not set(LIGHT[argv]) & set(loaded), sorted(set(LIGHT[argv]) & set(loaded))
    assert Path(bag).exists()


def test_the_comfort_monitor_evaluates_without_scipy_at_a_cached_rate(tmp_path):
    """The comfort node constructed, its rate found from the stamps, its first blocks evaluated
    through its own IMU callback (the first ~/progress published): no scipy, when the set-up's
    cache holds the weighting's design for the rate (200 Hz: the simulation's)."""
    import os
    env = {**os.environ, 'RIDECOMFORT_CACHE_DIR': str(tmp_path)}
    fill = 'from comfort_eval.weighting import fill_design_cache; fill_design_cache(rates=(200.0,))'
    subprocess.run([sys.executable, '-c', fill],
                   env=env, check=True, timeout=300)
    code = textwrap.dedent('''
        import json, sys
        import numpy as np
        import rclpy
        from rclpy.parameter import Parameter
        from ride_bag.cdr.encode import imu_messages
        from comfort_eval.comfort_eval_node import ComfortEvalNode
        rclpy.init()
        node = ComfortEvalNode(parameter_overrides=[Parameter('reliability', value='reliable')])
        constructed = sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')
        fs, n = 200.0, 600
        t = np.arange(n) / fs
        acc = np.column_stack([np.zeros(n), np.zeros(n), 9.80665 + 0.5 * np.sin(2 * np.pi * 5 * t)])
        msgs = imu_messages((1_000_000_000 + t * 1e9).astype(np.int64), acc)
        for data in msgs:
            node._on_imu(data)
        out = {'constructed': constructed, 'fs': node.monitor.fs, 'progress': node.monitor.progress,
               'evaluated': sorted(m for m in sys.modules if m.split('.')[0] == 'scipy')}
        node.destroy_node()
        rclpy.shutdown()
        print(json.dumps(out))
        ''')
    done = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out['fs'] == 200.0 and out['progress'] > 1.0
    assert out['constructed'] == [] and out['evaluated'] == []


def test_the_vehicles_first_ride_loads_no_scipy():
    """The vehicle node's physics from its module's import to its first block ridden (the
    discretisation's matrix exponential is numpy's, halfcar_model.simulate.expm)."""
    ride = ['import numpy as np',
            'from halfcar_model.vehicle import load_vehicle',
            'from halfcar_model.streaming import StreamingRide',
            'ride = StreamingRide(load_vehicle(), 200.0, 30 / 3.6)',
            'block = ride.push(np.arange(50) / 200.0, 0.01 * np.sin(np.arange(50) / 10.0))']
    *_, loaded = loaded_after(['import halfcar_model.halfcar_model_node'] + ride)
    assert 'scipy' not in loaded and 'numba' not in loaded, sorted(set(HEAVY) & set(loaded))
