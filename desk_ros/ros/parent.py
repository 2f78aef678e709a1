# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Stop with the ``ros2 run`` or ``ros2 launch`` that started the node.

Both pass Ctrl-C on to the node (the terminal sends SIGINT to all; launch sends
its own), but a SIGTERM sent to them (``kill``, systemd, docker stop) ends them
alone: ``ros2 run`` does not forward it, and launch says "using SIGTERM can result
in orphaned processes" and exits. The node would run on, orphaned, still
publishing. On Linux the node asks the kernel to send it SIGTERM when that parent
exits; it then stops as for any SIGTERM (:mod:`desk_ros.ros.stop`) and cancels the request:
the kernel sends the signal again each time the thread the node was handed to exits, and a
dying parent with several threads hands it from one to the next. Started any other way
(systemd, a shell, a test), nothing changes.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path
import signal
import sys

from desk_ros.ros.stop import StopRequest

__all__ = [
    'PR_SET_PDEATHSIG',
    'ROS2_VERBS',
    'forget_parent_death_signal',
    'parent_cmdline',
    'started_by_ros2',
    'stop_with_ros2_parent',
]

PR_SET_PDEATHSIG = 1  # linux/prctl.h


ROS2_VERBS = ('run', 'launch')  # the ros2 commands that start nodes and leave them on SIGTERM


def started_by_ros2(parent_cmdline: list[str]) -> bool:
    """Return True when a parent's command line (argv) is ``[python] …/ros2 run|launch …``."""
    names = [Path(word).name for word in parent_cmdline]
    if 'ros2' not in names:
        return False
    verb = names[names.index('ros2') + 1 : names.index('ros2') + 2]
    return bool(verb) and verb[0] in ROS2_VERBS


def parent_cmdline(pid: int) -> list[str]:
    """Return a process's argv from /proc (empty when it cannot be read)."""
    try:
        raw = Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return []
    return [word.decode(errors='replace') for word in raw.split(b'\0') if word]


def stop_with_ros2_parent(stop: StopRequest) -> bool:
    """Ask for SIGTERM when the ``ros2 run``/``launch`` that started this exits; True if asked.

    Call it once ``stop``'s handlers are installed; its first stop cancels the request
    (:func:`forget_parent_death_signal`).
    """
    if not sys.platform.startswith('linux'):
        return False
    parent = os.getppid()
    if not started_by_ros2(parent_cmdline(parent)):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) != 0:
        return False
    stop.when_requested(forget_parent_death_signal)
    if os.getppid() != parent:  # it exited before the request took hold
        os.kill(os.getpid(), signal.SIGTERM)
    return True


def forget_parent_death_signal() -> None:
    """Cancel :func:`stop_with_ros2_parent`'s request, once the node is stopping.

    A repeat of the signal would be read as a second Ctrl-C.
    """
    if sys.platform.startswith('linux'):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, 0, 0, 0, 0)
