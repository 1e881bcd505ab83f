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
NODE_MODULES = ('road_profile.road_node', 'halfcar_model.vehicle_node', 'comfort_eval.comfort_node',
                'suspension_optimizer.optimizer_node', 'ride_bag.recorder_node', 'ride_bag.player_node')
#: The verbs the issue calls light, and what each may not load.
LIGHT = {
    ('params', '--json'): HEAVY,
    ('modes',): HEAVY,
    ('frf', '--speed-kmh', '30', '--freqs', '1,2,5'): HEAVY,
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
    from ride_bag.encode import imu_messages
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
