"""OpenBLAS's thread count in this process, set after numpy has loaded it.

Why: a node that streams at the sample rate multiplies short blocks; a second BLAS thread gains
nothing there, and OpenBLAS's idle worker, woken by each matrix product and then spinning for
work, cost the comfort monitor as much CPU as its evaluation. ``OPENBLAS_NUM_THREADS`` works
only if it is set before numpy is imported, which a node started by hand (``ros2 run``) does not
do; these functions set the count of every OpenBLAS already loaded instead (numpy's and scipy's
wheels each bring one). Pure Python (ctypes), no rclpy.
"""

from __future__ import annotations

from collections.abc import Callable
import os

#: The environment variable that, when the user sets it, wins over :func:`limit_blas_threads`.
THREADS_ENV_VAR = 'OPENBLAS_NUM_THREADS'
#: OpenBLAS's thread-count functions, as numpy's and scipy's wheels name them.
_OPENBLAS_SET = ('openblas_set_num_threads', 'openblas_set_num_threads64_',
                 'scipy_openblas_set_num_threads', 'scipy_openblas_set_num_threads64_')


def openblas_libraries() -> list[tuple[Callable, Callable | None]]:
    """Return the thread-count functions of every OpenBLAS loaded in this process.

    Each is a (set, get) pair (Linux: from /proc/self/maps; elsewhere none are found and the
    environment variables must do).
    """
    import ctypes
    try:
        with open('/proc/self/maps', encoding='utf-8', errors='replace') as maps:
            paths = sorted({line.split()[-1] for line in maps
                            if 'openblas' in line.lower() and '/' in line})
    except OSError:
        return []
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _OPENBLAS_SET:
            if hasattr(lib, name):
                getter = getattr(lib, name.replace('_set_', '_get_'), None)
                found.append((getattr(lib, name), getter))
                break
    return found


def limit_blas_threads(n: int = 1) -> int:
    """Run every loaded OpenBLAS on ``n`` threads from now on, unless the user set OPENBLAS_NUM_THREADS.

    Returns the number of libraries changed (0 with the variable set, or none loaded).
    """
    if os.environ.get(THREADS_ENV_VAR, '').strip():
        return 0
    libs = openblas_libraries()
    for set_threads, _ in libs:
        set_threads(n)
    return len(libs)
