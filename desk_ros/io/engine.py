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
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, Iterable, Iterator, Literal, TypeVar

from desk_ros.errors import DeskError

__all__ = ['BACKENDS', 'Backend', 'in_order', 'parallel_work', 'prepare_backend']

# joblib backends: its own, or Dask's cluster (prepare_backend; docs/cluster.md). Ray's is left
# out until a test runs it (tests/study/test_cluster.py runs Dask's)
Backend = Literal['loky', 'threading', 'multiprocessing', 'dask']
BACKENDS: tuple[Backend, ...] = ('loky', 'threading', 'multiprocessing', 'dask')
Item = TypeVar('Item')
Result = TypeVar('Result')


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
def parallel_work(*, jobs: int, backend: Backend) -> Iterator:
    """Yield joblib's runner of ``jobs`` parallel jobs on ``backend``; results come in order."""
    from joblib import Parallel, parallel_config

    prepare_backend(backend)
    with parallel_config(backend=backend, n_jobs=jobs):
        yield Parallel(return_as='generator')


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
