# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""ROS domain ids for the tests, so that no two tests running at once share one.

Domain ids above 101 put DDS ports inside Linux's ephemeral range (32768-60999), where any
socket of the machine may hold them and discovery fails now and then. Under pytest-xdist (make
test runs two workers) each worker cycles through its own share of 1-79; 80-89 are the workers'
default domains (``ROS_DOMAIN_ID``, set by conftest.py for everything a worker starts); 90-99
are the fixed ids of tests that run the command line (the tutorial's 93, ...).
"""

import itertools
import os

WORKER = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').removeprefix('gw'))
WORKERS = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1'))
CYCLED = range(1 + WORKER, 80, WORKERS)
DEFAULT_DOMAIN = 80 + WORKER
_NEXT = itertools.count(os.getpid())


def next_domain_id() -> int:
    """Return a domain id of this worker's share that its tests have used least recently."""
    return CYCLED[next(_NEXT) % len(CYCLED)]
