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
from typing import Optional

PR_SET_CHILD_SUBREAPER = 36
# children a test process keeps on purpose between tests: joblib's worker pool and
# multiprocessing's resource tracker
KEPT = ('joblib', 'loky', 'multiprocessing')
_LIBC = ctypes.CDLL(None, use_errno=True)


def become_subreaper() -> bool:
    """Make orphaned descendants of this process its children; False where Linux says no."""
    return _LIBC.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0


def _stat(pid: int) -> Optional[tuple[str, int]]:
    """Return a process's state and parent pid; None when it is gone."""
    try:
        # after the command name in parentheses: state, parent pid, ...
        state, parent = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[:2]
    except OSError:
        return None
    return state, int(parent)


def _command(pid: int) -> Optional[str]:
    """Return a process's command line; None when it is gone."""
    try:
        raw = Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return None
    return raw.replace(b'\0', b' ').decode(errors='replace').strip()


def _parents() -> dict[int, tuple[str, int]]:
    """Return every process's state and parent pid (command lines are read only where needed)."""
    table = {}
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit() and (stat := _stat(int(entry.name))) is not None:
            table[int(entry.name)] = stat
    return table


def _collected(pid: int, state: str) -> bool:
    """Whether ``pid`` has exited (a zombie), collecting it when it is this process's child."""
    if not state.startswith('Z'):
        return False
    with contextlib.suppress(ChildProcessError):
        os.waitpid(pid, os.WNOHANG)
    return True


def _listed() -> dict[int, tuple[str, str]]:
    """Return this process's children not kept on purpose: pid to (state, command line)."""
    me, found = os.getpid(), {}
    for pid, (state, parent) in _parents().items():
        command = _command(pid) if parent == me else None
        if command is not None and not any(kept in command for kept in KEPT):
            found[pid] = (state, command)
    return found


def descendants(root: int) -> dict[int, str]:
    """Return every process below ``root``, kept ones too: pid to command line."""
    table = _parents()
    found, below = {}, [root]
    while below:
        parent = below.pop()
        for pid, (_, up) in table.items():
            if up == parent:
                below.append(pid)
                command = _command(pid)
                if command is not None:
                    found[pid] = command
    return found


def running(pid: int) -> bool:
    """Whether ``pid`` runs: gone or a zombie (collected here when it is our child) is not."""
    stat = _stat(pid)
    return stat is not None and not _collected(pid, stat[0])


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
        # one that exited is collected here: no Popen will wait for it any more
        alive = {
            pid: command
            for pid, (state, command) in _listed().items()
            if not _collected(pid, state)
        }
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
