"""OpenBLAS's thread count set after numpy loaded it (ride_common.blas), in fresh processes.

Each case runs in a new interpreter, since a process has one OpenBLAS state: numpy is imported
first (as a node's module does), then the count is set, then read back through OpenBLAS's own
getter; the user's OPENBLAS_NUM_THREADS, set before numpy was imported, wins.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

PROBE = r'''
import json
import numpy
from ride_common.blas import limit_blas_threads, openblas_libraries
before = [get() for _, get in openblas_libraries()]
changed = limit_blas_threads(1)
print(json.dumps({'before': before, 'changed': changed, 'after': [get() for _, get in openblas_libraries()]}))
'''


def probe(**env) -> dict:
    environ = {k: v for k, v in os.environ.items() if k not in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS')}
    environ.update(env)
    out = subprocess.run([sys.executable, '-c', PROBE], env=environ, capture_output=True, text=True,
                         timeout=120, check=True)
    return json.loads(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='OpenBLAS is found through /proc/self/maps')
def test_limit_sets_every_loaded_openblas_to_one_thread():
    result = probe()
    assert result['changed'] == len(result['before']) >= 1       # numpy's own OpenBLAS at least
    assert result['after'] == [1] * result['changed']


@pytest.mark.skipif(not sys.platform.startswith('linux'), reason='OpenBLAS is found through /proc/self/maps')
def test_the_users_thread_count_wins():
    result = probe(OPENBLAS_NUM_THREADS='2')
    assert result['changed'] == 0
    assert result['after'] == result['before'] == [2] * len(result['before'])
