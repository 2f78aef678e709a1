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

import contextlib
import ctypes
import os
from pathlib import Path
import signal
import time

PR_SET_CHILD_SUBREAPER = 36
# children a test process keeps on purpose between tests: joblib's worker pool and
# multiprocessing's resource tracker
KEPT = ('joblib', 'loky', 'multiprocessing')
_LIBC = ctypes.CDLL(None, use_errno=True)


def become_subreaper() -> bool:
    """Make orphaned descendants of this process its children; False where Linux says no."""
    return _LIBC.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0


def _listed() -> dict[int, tuple[str, str]]:
    """Return this process's children not kept on purpose: pid to (state, command line)."""
    found = {}
    me = str(os.getpid())
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            # after the command name in parentheses: state, parent pid, ...
            state, parent = (entry / 'stat').read_text().rsplit(')', 1)[1].split()[:2]
            if parent != me:
                continue
            raw = (entry / 'cmdline').read_bytes()
        except OSError:
            continue  # gone
        command = raw.replace(b'\0', b' ').decode(errors='replace').strip()
        if not any(kept in command for kept in KEPT):
            found[int(entry.name)] = (state, command)
    return found


def children() -> dict[int, str]:
    """Return this process's children that are not kept on purpose: pid to command line."""
    return {pid: command for pid, (_, command) in _listed().items()}


def stop_leftovers(grace: float = 15.0) -> list[str]:
    """Wait up to ``grace`` seconds for the children left running, then kill them.

    Returns the command lines of those still running after the wait (killed here); a child that
    has exited is collected and not counted.
    """
    deadline = time.monotonic() + grace
    while True:
        alive = {}
        for pid, (state, command) in _listed().items():
            if state == 'Z':  # exited: collected here, no Popen will wait for it any more
                with contextlib.suppress(ChildProcessError):
                    os.waitpid(pid, os.WNOHANG)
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
