# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Processes a test started and left running: found, stopped and reported.

A node that outlives its test keeps publishing on its domain, and a later test (or the next
leg's, once the domain's lock is free) hears it as its own: a root-namespace recognizer's status
heard by the namespaces test under load was one. The test process is made a child subreaper
(``PR_SET_CHILD_SUBREAPER``), so that a grandchild orphaned by its parent (a node whose
``ros2 launch`` was killed) is re-parented to it rather than to init, where it could be found.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
import signal
import time

PR_SET_CHILD_SUBREAPER = 36
# children a test process keeps on purpose between tests: joblib's worker pool and
# multiprocessing's resource tracker
KEPT = ('joblib', 'loky', 'multiprocessing')


def become_subreaper() -> bool:
    """Make orphaned descendants of this process its children; False where Linux says no."""
    libc = ctypes.CDLL(None, use_errno=True)
    return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0


def _command(pid: int) -> str | None:
    try:
        raw = Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return None  # gone
    return raw.replace(b'\0', b' ').decode(errors='replace').strip()


def _state(pid: int) -> str | None:
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return None
    return stat.rsplit(')', 1)[1].split()[0]


def children() -> dict[int, str]:
    """Return this process's children that are not kept on purpose: pid to command line."""
    found = {}
    me = str(os.getpid())
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
        except OSError:
            continue
        if stat.rsplit(')', 1)[1].split()[1] != me:
            continue
        pid = int(entry.name)
        command = _command(pid) or ''
        if not any(kept in command for kept in KEPT):
            found[pid] = command
    return found


def _reap(pid: int) -> None:
    """Collect a child that has exited (a zombie no Popen will wait for any more)."""
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        pass


def stop_leftovers(grace: float = 15.0) -> list[str]:
    """Wait up to ``grace`` seconds for the children left running, then kill them.

    Returns the command lines of those still running after the wait (killed here); a child that
    has exited is collected and not counted.
    """
    deadline = time.monotonic() + grace
    while True:
        alive = {}
        for pid, command in children().items():
            if _state(pid) == 'Z':
                _reap(pid)
            else:
                alive[pid] = command
        if not alive or time.monotonic() > deadline:
            break
        time.sleep(0.2)
    for pid in alive:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            continue
        os.waitpid(pid, 0)
    return list(alive.values())
