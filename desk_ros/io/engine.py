# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The one engine of a run's parallel work: joblib, on the backend the run names.

Every parallel piece of ``train`` (reading the bags, building each trial's rows, the
leave-one-subject-out and random-split folds, the sequence-wise nested and decoding studies'
fits, the nested grid's fits and decodings, the confirmed, segment and alignment studies', the
transfer sweeps' held-out groups) and ``evaluate``'s offline bags run through
:func:`parallel_work` with the run's ``--jobs`` and ``--backend``; each piece is seeded and
fits on one thread where it runs, and joblib returns the results in order, so a run's results
do not depend on the backend or the number of workers (docs/cluster.md).
joblib is imported only when work runs in parallel: the backend names are plain data.

A run that is stopped (Ctrl-C, SIGTERM: :mod:`desk_ros.io.stopping`) calls
:func:`stop_parallel_work`: the work still open is aborted and its workers killed, not
awaited. The workers of joblib's process backends ignore SIGINT, so that a Ctrl-C reaching
the whole process group stops the run once, in the command, and not in a worker halfway
through its own bookkeeping.
"""

from __future__ import annotations

from contextlib import contextmanager
import signal
from typing import Any, Callable, Iterable, Iterator, Literal, TypeVar
import warnings
import weakref

from desk_ros.errors import DeskError

__all__ = [
    'BACKENDS',
    'Backend',
    'Runner',
    'in_order',
    'parallel_work',
    'prepare_backend',
    'stop_parallel_work',
]

# joblib backends: its own, or Dask's cluster (prepare_backend; docs/cluster.md). Ray's is left
# out until a test runs it (tests/study/test_cluster.py runs Dask's)
Backend = Literal['loky', 'threading', 'multiprocessing', 'dask']
BACKENDS: tuple[Backend, ...] = ('loky', 'threading', 'multiprocessing', 'dask')
Item = TypeVar('Item')
Result = TypeVar('Result')
# a runner takes joblib's delayed tasks and yields their results in order
Runner = Callable[[Iterable[Any]], Iterator[Any]]
# joblib's backends that run work in processes of their own, started by this one
_WORKER_PROCESSES = ('loky', 'multiprocessing')
# the result generators of parallel work not yet finished (a finished one drops out)
_OPEN: weakref.WeakSet = weakref.WeakSet()


def prepare_backend(name: Backend) -> None:
    """Make a cluster backend ready for joblib; its own (loky, threading, ...) need nothing.

    ``dask`` uses the running distributed client, else starts one: on the scheduler that
    ``DASK_SCHEDULER_ADDRESS`` names (a lab's cluster), without it on a local cluster.
    """
    if name != 'dask':
        return
    try:
        from distributed import Client, get_client
    except ImportError:
        raise DeskError(
            "--backend dask needs Dask's distributed package (pip install "
            "'distributed==2026.8.0', as requirements.txt pins it): see docs/cluster.md"
        ) from None
    try:
        get_client()
    except ValueError:
        Client()


@contextmanager
def parallel_work(*, jobs: int, backend: Backend) -> Iterator[Runner]:
    """Yield a runner of ``jobs`` parallel jobs on ``backend``; results come in order."""
    from joblib import Parallel, parallel_config

    prepare_backend(backend)
    # a worker process started here ignores SIGINT (the module docstring)
    start = (
        {'initializer': signal.signal, 'initargs': (signal.SIGINT, signal.SIG_IGN)}
        if backend in _WORKER_PROCESSES
        else {}
    )
    with parallel_config(backend=backend, n_jobs=jobs, **start):
        parallel = Parallel(return_as='generator')

        def run(tasks: Iterable[Any]) -> Iterator[Any]:
            results = parallel(tasks)
            _OPEN.add(results)
            return results

        yield run


def stop_parallel_work() -> None:
    """Abort the parallel work a stopped run left open: its workers are killed, not awaited.

    Closing joblib's result generator aborts its tasks (``Parallel._abort``: a process
    backend's workers are terminated). Without it, work whose results the run was not
    waiting for when it was stopped would be awaited at exit, fit by fit.
    """
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')  # joblib warns of the tasks it cancels
        for results in list(_OPEN):
            results.close()


def in_order(
    work: Callable[[Item], Result], items: Iterable[Item], *, jobs: int, backend: Backend
) -> Iterator[Result]:
    """Yield ``work(item)`` for each item, in order: in turn with one job, else on the engine."""
    if jobs == 1:
        yield from map(work, items)
        return
    from joblib import delayed

    with parallel_work(jobs=jobs, backend=backend) as parallel:
        yield from parallel(delayed(work)(item) for item in items)
