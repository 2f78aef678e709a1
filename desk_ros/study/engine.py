# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The one engine of a training run's parallel work: joblib, on the backend the run names.

Every parallel piece of a run (the leave-one-subject-out and random-split folds, the transfer
sweeps' held-out groups, the nested grid's fits and decodings, the confirmed study's) runs
through :func:`parallel_work` with the run's ``--jobs`` and ``--backend``; each piece is seeded
and fits on one thread where it runs, and joblib returns the results in order, so a run's
results do not depend on the backend or the number of workers (docs/cluster.md).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

from joblib import Parallel, parallel_config

from desk_ros.study.errors import StudyError
from desk_ros.study.names import Backend

__all__ = ['parallel_work', 'prepare_backend']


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
        raise StudyError(
            "--backend dask needs Dask's distributed package (pip install "
            "'distributed==2026.8.0', as requirements.txt pins it): see docs/cluster.md"
        ) from None
    try:
        get_client()
    except ValueError:
        Client()


@contextmanager
def parallel_work(*, jobs: int, backend: Backend) -> Iterator[Parallel]:
    """Yield joblib's runner of ``jobs`` parallel jobs on ``backend``; results come in order."""
    prepare_backend(backend)
    with parallel_config(backend=backend, n_jobs=jobs):
        yield Parallel(return_as='generator')
