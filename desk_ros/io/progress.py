# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Progress of long work and the live view of a replay, on standard error.

On a terminal both are a tqdm bar redrawn in place; elsewhere (CI, a log file) they
print plain lines, few of them: one per stage of the work, and one every few seconds
of a replay.
"""

from __future__ import annotations

import shutil
import sys
import time
from typing import Callable, Optional, TextIO

from tqdm import tqdm

from desk_ros.io.replay_status import ReplayStatus

__all__ = ['LINE_EVERY_S', 'LiveView', 'Progress', 'is_terminal', 'progress_callback', 'screen']

LINE_EVERY_S = 5.0  # without a terminal: at most one line per this many seconds within a stage


def screen() -> dict[str, int]:
    """Return tqdm's size of the terminal (80 x 24 where it reports none, as a pty may).

    tqdm hides a bar on a terminal that says it has 0 rows.
    """
    size = shutil.get_terminal_size((80, 24))
    return {'ncols': size.columns, 'nrows': size.lines}


def is_terminal(stream: TextIO) -> bool:
    """Return True when ``stream`` is a terminal, where a bar can redraw in place."""
    return hasattr(stream, 'isatty') and stream.isatty()


class Progress:
    """Counts steps of known total, in stages; a bar on a terminal, a line per stage elsewhere."""

    def __init__(self, total: int, title: str, stream: Optional[TextIO] = None):
        self.total, self.title, self.done = max(total, 1), title, 0
        self.stream = stream or sys.stderr
        self.started = self.printed = time.monotonic()
        self.stage: Optional[str] = None
        self.bar = (
            tqdm(total=self.total, desc=title, file=self.stream, **screen())
            if is_terminal(self.stream)
            else None
        )

    def step(self, what: str = '', stage: Optional[str] = None) -> None:
        """Mark one step done: ``what`` says which, ``stage`` what part of the work it is in."""
        self.done += 1
        detail = f'{stage} {what}'.strip() if stage else what
        if self.bar is not None:
            self.bar.set_postfix_str(detail, refresh=False)
            self.bar.update(1)
            if self.done >= self.total:
                self.bar.close()
            return
        now = time.monotonic()
        if stage != self.stage or self.done >= self.total or now - self.printed >= LINE_EVERY_S:
            elapsed = now - self.started
            self.stream.write(
                f'{self.title} [{self.done:>3}/{self.total}] {elapsed:6.1f}s {detail}\n'
            )
            self.stream.flush()
            self.printed = now
        self.stage = stage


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


class LiveView:
    """Shows a live replay's :class:`ReplayStatus`: one line in place, or a line every few s."""

    def __init__(self, title: str, stream: Optional[TextIO] = None):
        self.title = title
        self.stream = stream or sys.stderr
        self.bar: Optional[tqdm] = None
        self.printed: Optional[float] = None

    def __call__(self, status: ReplayStatus) -> None:
        """Show ``status`` (the replay's ``on_status`` callback)."""
        if is_terminal(self.stream):
            self._draw(status)
            return
        now = time.monotonic()
        if self.printed is None or status.finished or now - self.printed >= LINE_EVERY_S:
            self.stream.write(f'{self.title}: {status.line()}\n')
            self.stream.flush()
            self.printed = now

    def _draw(self, status: ReplayStatus) -> None:
        if self.bar is None:
            self.bar = tqdm(
                total=round(status.total_s, 1),
                desc=status.line(),
                file=self.stream,
                **screen(),
                bar_format=self.title.replace('{', '{{').replace('}', '}}')
                + ' {percentage:3.0f}%|{bar:8}| {desc}',
            )
        self.bar.n = round(status.bag_s, 1)
        self.bar.set_description_str(status.line())  # refreshes
        if status.finished:
            self.close()

    def close(self) -> None:
        """End the in-place line (a no-op without a terminal)."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None
