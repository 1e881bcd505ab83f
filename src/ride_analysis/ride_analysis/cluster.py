"""Where a study's or a fleet's tasks run.

Serially here, on a Dask LocalCluster, or on an existing Dask cluster (dask.distributed; no process
pool of our own).

:func:`executor` gives one interface over the three: ``submit(key, fn, *args)`` (an argument
may be the handle of an earlier task: its result is passed in, on the worker), then
``completed(handles)``, which yields ``(handle, result, error)`` as tasks finish, so the caller
can persist each result at once (a study rerun with ``--resume`` then skips it). A worker lost
mid-run costs nothing but time: the scheduler runs its tasks again on the others.

``scheduler``: ``None`` or ``'local'`` (a LocalCluster of ``workers`` single-threaded worker
processes on loopback, started and stopped here), ``'none'`` (serial, in this process: the
reference the cluster runs are checked against), or the address of a running scheduler
(``tcp://host:8786``). An unreachable scheduler is a one-line ``ValueError`` after
:data:`CONNECT_TIMEOUT_S`. The tasks' own numbers do not depend on where they run: every task
is a pure function of its arguments, run with single-threaded BLAS (:func:`blas_threads`: the
optimiser's SLSQP step goes through LAPACK, whose sums depend on the thread count in the last
digits), and the results are ordered by the caller's plan, not by completion.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
from typing import Any, Callable, Iterator

from ride_common.blas import openblas_libraries

#: Seconds to wait for a scheduler before giving up (the CLI's whole answer stays under 10 s).
CONNECT_TIMEOUT_S = 5.0
#: Most worker processes of a LocalCluster.
MAX_LOCAL_WORKERS = 512
SERIAL = 'none'
LOCAL = 'local'


def error_line(exc: BaseException) -> str:
    """Return an exception as one line: its type and the first line of its message."""
    text = str(exc).strip()
    return f'{type(exc).__name__}: {text.splitlines()[0]}' if text else type(exc).__name__


def default_workers() -> int:
    """Return the LocalCluster's worker processes when ``--workers`` is not given.

    The CPUs this process may run on.
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:                      # not on Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def blas_threads(n: int = 1):
    """Run the block with ``n`` BLAS threads in every loaded OpenBLAS, then restore the counts.

    numpy and scipy.linalg are loaded first, so that both of their libraries are set: a task
    then does the same arithmetic in this process, in a Dask nanny's worker (which sets
    OMP_NUM_THREADS=1) and in a bare ``dask worker``.
    """
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    libs = openblas_libraries()
    before = [get() if get is not None else None for _, get in libs]
    for set_threads, _ in libs:
        set_threads(n)
    try:
        yield
    finally:
        for (set_threads, _), count in zip(libs, before):
            if count:
                set_threads(count)


def call(fn: Callable, *args):
    """``fn(*args)`` with single-threaded BLAS: how every task runs, serially or on a worker."""
    with blas_threads(1):
        return fn(*args)


class SerialHandle:
    """A task of the serial executor: run when :meth:`SerialExecutor.completed` reaches it."""

    def __init__(self, key: str, fn: Callable, args: tuple):
        self.key, self.fn, self.args = key, fn, args
        self.done = False
        self.result: Any = None
        self.error: BaseException | None = None


class SerialExecutor:
    """Every task in this process, in submission order (dependencies are submitted first)."""

    description = 'serial (this process)'
    workers = 1

    def __init__(self, progress: bool = False):
        self.progress = progress

    def submit(self, key: str, fn: Callable, *args) -> SerialHandle:
        """Queue ``fn(*args)`` under ``key``; it runs when :meth:`completed` reaches it."""
        return SerialHandle(key, fn, args)

    def _run(self, h: SerialHandle) -> None:
        if h.done:
            return
        args = []
        for a in h.args:
            if isinstance(a, SerialHandle):
                self._run(a)
                if a.error is not None:
                    h.done, h.error = True, a.error
                    return
                a = a.result
            args.append(a)
        try:
            h.result = call(h.fn, *args)
        except Exception as exc:                # reported per task, as a cluster reports it
            h.error = exc
        h.done = True

    def completed(self, handles) -> Iterator[tuple[SerialHandle, Any, BaseException | None]]:
        """Run the ``handles`` in order and yield ``(handle, result, error)`` for each."""
        handles = list(handles)
        bar = _TextBar(len(handles)) if self.progress else None
        if bar:
            bar.draw(0)
        for i, h in enumerate(handles):
            self._run(h)
            if bar:
                bar.draw(i + 1)
            yield h, h.result, h.error
        if bar:
            bar.close()

    def run(self, fn: Callable, *args):
        """``fn(*args)`` where the tasks run (here)."""
        return call(fn, *args)


class _TextBar:
    """The serial executor's progress line on stderr, drawn like dask's."""

    def __init__(self, total: int, width: int = 40):
        self.total, self.width, self.t0 = total, width, time.perf_counter()

    def draw(self, done: int) -> None:
        frac = done / self.total if self.total else 1.0
        bar = '#' * int(self.width * frac)
        sys.stderr.write(f'\r[{bar:<{self.width}}] | {int(100 * frac)}% Completed | '
                         f'{time.perf_counter() - self.t0:.1f}s')
        sys.stderr.flush()

    def close(self) -> None:
        sys.stderr.write('\33[2K\r')
        sys.stderr.flush()


class DaskExecutor:
    """Tasks on a dask.distributed cluster through ``client``."""

    def __init__(self, client, description: str, progress: bool = False):
        self.client, self.description, self.progress = client, description, progress

    @property
    def workers(self) -> int:
        """Return the number of workers the cluster has now."""
        return len(self.client.scheduler_info(n_workers=-1).get('workers', {}))

    def submit(self, key: str, fn: Callable, *args):
        """Submit ``fn(*args)`` under ``key`` (the caller's hash of the inputs) through :func:`call`."""
        # pure=False: the key is ours (a hash of the task's inputs), not dask's token
        return self.client.submit(call, fn, *args, key=key, pure=False, retries=0)

    def completed(self, handles):
        """Yield ``(future, result, error)`` for the ``handles`` as they finish."""
        from distributed import as_completed
        handles = list(handles)
        bar = _start_progress_bar(self.client, handles) if self.progress and handles else None
        try:
            for future in as_completed(handles):
                if future.status == 'error':
                    yield future, None, future.exception()
                else:
                    yield future, future.result(), None
                future.release()
        finally:
            if bar is not None:
                bar.join(timeout=2.0)

    def run(self, fn: Callable, *args):
        """``fn(*args)`` as one task on the cluster (where the workers see the files)."""
        future = self.client.submit(call, fn, *args, pure=False)
        try:
            return future.result()
        finally:
            future.release()


def _start_progress_bar(client, futures) -> threading.Thread:
    """Start dask's text progress bar of ``futures`` on stderr.

    Stdout carries the result; the bar is drawn from a thread of its own while the caller persists
    results as they come.
    """
    from distributed.diagnostics.progress import format_time
    from distributed.diagnostics.progressbar import TextProgressBar

    class StderrBar(TextProgressBar):
        """dask's bar, line for line, on stderr."""

        def _draw_bar(self, remaining, all, **kwargs):
            frac = (1 - remaining / all) if all else 1.0
            bar = '#' * int(self.width * frac)
            sys.stderr.write(f'\r[{bar:<{self.width}}] | {int(100 * frac)}% Completed | '
                             f'{format_time(self.elapsed)}')
            sys.stderr.flush()

        def _draw_stop(self, **kwargs):
            sys.stderr.write('\33[2K\r')
            sys.stderr.flush()

    def show():
        with contextlib.suppress(Exception):    # a progress bar never fails a run
            StderrBar(futures, scheduler=client.scheduler.address)

    thread = threading.Thread(target=show, name='dask-progress', daemon=True)
    thread.start()
    return thread


def _quiet_logs(debug: bool) -> contextlib.AbstractContextManager:
    """Quiet distributed's log lines (connection retries, worker loss, shutdown).

    They are for operators: the command's own output is its result or one error line.
    """
    if debug:
        return contextlib.nullcontext()
    logger = logging.getLogger('distributed')
    level = logger.level

    @contextlib.contextmanager
    def quiet():
        logger.setLevel(logging.CRITICAL)
        try:
            yield
        finally:
            logger.setLevel(level)
    return quiet()


def check_scheduler_option(scheduler: str | None, workers: int | None) -> None:
    """Raise RideArgumentError when ``workers`` is given with a scheduler other than the local cluster."""
    if workers is not None and scheduler not in (None, LOCAL):
        from halfcar_model.ride import RideArgumentError

        raise RideArgumentError('workers sizes the local cluster; an existing cluster '
                                '(scheduler ADDRESS) has its own worker processes, and scheduler '
                                'none runs serially', ('workers', 'scheduler'))


@contextlib.contextmanager
def executor(scheduler: str | None = None, workers: int | None = None, progress: bool = False):
    """Return the executor of ``scheduler`` (see the module docstring), closed on exit."""
    check_scheduler_option(scheduler, workers)
    if scheduler == SERIAL:
        yield SerialExecutor(progress)
        return
    debug = bool(os.environ.get('RIDECOMFORT_DEBUG'))
    with _quiet_logs(debug):
        from distributed import Client
        if scheduler in (None, LOCAL):
            from distributed import LocalCluster
            n = default_workers() if workers is None else int(workers)
            if not 1 <= n <= MAX_LOCAL_WORKERS:
                from halfcar_model.ride import RideArgumentError

                raise RideArgumentError(f'workers must be 1..{MAX_LOCAL_WORKERS}, got {workers!r}', ('workers',))
            # no dashboard; the scheduler's HTTP routes on a free loopback port
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address=None,
                                   scheduler_kwargs={'dashboard_address': '127.0.0.1:0'},
                                   silence_logs=logging.WARNING if debug else logging.CRITICAL)
            try:
                with Client(cluster) as client:
                    processes = 'process' if n == 1 else 'processes'
                    yield DaskExecutor(client, f'LocalCluster, {n} worker {processes}', progress)
            finally:
                cluster.close()
            return
        address = str(scheduler).strip()
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S)
        except Exception as exc:                # unreachable, refused, bad address: one line
            if debug:
                raise
            reason = '' if str(exc).startswith('Timed out') else f' ({error_line(exc)})'
            raise ValueError(f'cannot reach the Dask scheduler at {address} within '
                             f'{CONNECT_TIMEOUT_S:g} s{reason}') from None
        try:
            # a connected client has its scheduler's rpc (None only before it connects)
            where = client.scheduler.address if client.scheduler is not None else address
            yield DaskExecutor(client, f'Dask scheduler {where}', progress)
        finally:
            client.close()
