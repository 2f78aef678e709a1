# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A command stopped by Ctrl-C or SIGTERM: one line, its exit code, and nothing left running.

By default SIGTERM ends Python at once: the ``finally`` blocks do not run, and the workers of a
parallel run (and its temporary folders under ``TMPDIR``) live on without it. A command's
``main`` wrapped in :func:`stops_cleanly` takes SIGTERM as it takes Ctrl-C: the run unwinds (its
temporary folders go, a bag being written is closed), the parallel work still open is aborted
and its workers killed (:func:`desk_ros.io.engine.stop_parallel_work`), and the command prints
``<name>: interrupted`` or ``<name>: stopped by SIGTERM`` and exits 130 or 143 (128 + the
signal, as a shell reports it), without a traceback.
"""

from __future__ import annotations

import functools
import signal
import sys
from types import FrameType
from typing import Callable, Optional

from desk_ros.errors import INTERRUPTED, TERMINATED
from desk_ros.io.engine import stop_parallel_work

__all__ = ['Terminated', 'stops_cleanly']

Main = Callable[..., int]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is so that it unwinds as Ctrl-C makes it."""


def _raise_terminated(signum: int, frame: Optional[FrameType]) -> None:
    raise Terminated()


def stops_cleanly(name: str) -> Callable[[Main], Main]:
    """Wrap command ``name``'s ``main`` so that Ctrl-C and SIGTERM stop it cleanly."""

    def wrap(main: Main) -> Main:
        @functools.wraps(main)
        def stopped_cleanly(*args, **kwargs) -> int:
            previous = signal.signal(signal.SIGTERM, _raise_terminated)
            try:
                return main(*args, **kwargs)
            except KeyboardInterrupt as stop:
                terminated = isinstance(stop, Terminated)
            finally:
                signal.signal(signal.SIGTERM, previous)
            stop_parallel_work()
            print(
                f'{name}: ' + ('stopped by SIGTERM' if terminated else 'interrupted'),
                file=sys.stderr,
            )
            return TERMINATED if terminated else INTERRUPTED

        return stopped_cleanly

    return wrap
