# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""ROS domain ids for the tests, so that no two tests running at once share one.

Domain ids above 101 put DDS ports inside Linux's ephemeral range (32768-60999), where any
socket of the machine may hold them and discovery fails now and then. Each test process
reserves its ids machine-wide, so that two suites on one machine (two clones, CI beside a
developer's run) do not hear each other: a lock file per id under the temporary folder,
held with ``flock`` for the life of the process (the kernel drops it when the process ends,
however it ends). A process holds one default domain of 80-89 (``ROS_DOMAIN_ID``, set by
conftest.py for everything it starts) and, once a test asks, :data:`SHARE` ids of 1-79 that
it cycles through (a share of 1-79 by worker when every id is held), which the tests that
start nodes or run the command line (the tutorial, a live replay) take.
"""

import fcntl
import itertools
import os
from pathlib import Path
import tempfile
from typing import IO, Optional

WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').removeprefix('gw'))
WORKERS = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
CYCLED_IDS = range(1, 80)
DEFAULT_IDS = range(80, 90)
# cycled ids a process reserves: room for two suites of WORKERS processes in 1-79 (19 each for two)
SHARE = max(8, len(CYCLED_IDS) // (2 * WORKERS))
LOCKS = Path(tempfile.gettempdir()) / 'desk_ros_test_domains'
_held: list[IO] = []  # the open lock files: closing one would release its id


def reserve(candidates: range, count: int) -> list[int]:
    """Return up to ``count`` ids of ``candidates`` that no other process holds, now held here."""
    LOCKS.mkdir(exist_ok=True)
    reserved = []
    for domain in candidates:
        lock = open(LOCKS / f'{domain}.lock', 'w')
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        _held.append(lock)
        reserved.append(domain)
        if len(reserved) == count:
            break
    return reserved


def _default_domain() -> int:
    held = reserve(DEFAULT_IDS, 1)
    return held[0] if held else DEFAULT_IDS[WORKER % len(DEFAULT_IDS)]  # all held: share one


DEFAULT_DOMAIN = _default_domain()
_cycled: Optional[list[int]] = None
_NEXT = itertools.count(os.getpid())


def next_domain_id() -> int:
    """Return a domain id of this process's reserved share that it has used least recently."""
    global _cycled
    if _cycled is None:
        # reserved on first use: pytest-xdist's controller process runs no test and holds none
        _cycled = reserve(CYCLED_IDS, SHARE) or list(CYCLED_IDS[WORKER::WORKERS])
    return _cycled[next(_NEXT) % len(_cycled)]
