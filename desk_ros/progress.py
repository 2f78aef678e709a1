# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A one-line progress display on standard error."""

from __future__ import annotations

import sys
import time
from typing import Callable, Optional, TextIO


class Progress:
    """Counts steps of known total; redraws one line on a terminal, prints lines elsewhere."""

    def __init__(self, total: int, title: str, stream: Optional[TextIO] = None):
        self.total, self.title, self.done = max(total, 1), title, 0
        self.stream = stream or sys.stderr
        self.started = time.monotonic()
        self.live = hasattr(self.stream, 'isatty') and self.stream.isatty()

    def step(self, what: str = '') -> None:
        """Mark one step done; ``what`` says which."""
        self.done += 1
        elapsed = time.monotonic() - self.started
        line = f'{self.title} [{self.done:>3}/{self.total}] {elapsed:6.1f}s {what}'
        if self.live:
            self.stream.write(
                '\r' + line.ljust(100)[:100] + ('\n' if self.done >= self.total else '')
            )
        else:
            self.stream.write(line + '\n')
        self.stream.flush()


def progress_callback(title: str) -> Callable[[int, int, str], None]:
    """Return a ``(done, total, name)`` callback that draws a :class:`Progress` of ``title``.

    For loops that learn their total only as they start (as ``load_folder`` reports it).
    """
    progress: Optional[Progress] = None

    def tick(done: int, total: int, name: str) -> None:
        nonlocal progress
        progress = progress or Progress(total, title)
        progress.step(name)

    return tick
