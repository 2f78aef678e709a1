# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The suite's own guard: a process a test leaves running is found, even orphaned, and stopped."""

import subprocess
import time

from conftest import SUBREAPER
import leftovers
import pytest

pytestmark = pytest.mark.runtime


@pytest.mark.skipif(not SUBREAPER, reason='Linux refused PR_SET_CHILD_SUBREAPER')
def test_a_grandchild_orphaned_by_its_parent_is_found_and_killed():
    # the shell starts a sleep in the background and exits: the sleep's parent is gone
    subprocess.run(['sh', '-c', 'sleep 300 > /dev/null 2>&1 &'], check=True)
    deadline = time.monotonic() + 20.0  # the fork execs sleep when the machine lets it
    while 'sleep 300' not in leftovers.children().values() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert 'sleep 300' in leftovers.children().values()
    assert leftovers.stop_leftovers(grace=0.5) == ['sleep 300']
    assert leftovers.children() == {}


def test_a_child_that_exits_within_the_grace_is_not_reported():
    child = subprocess.Popen(['sleep', '0.5'])
    assert leftovers.stop_leftovers(grace=10.0) == []
    child.wait(timeout=1)  # collected by the guard already: nothing left to wait for
