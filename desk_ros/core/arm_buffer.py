# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""An arm's recent samples: a preallocated ring whose newest samples are one contiguous view."""

from __future__ import annotations

import numpy as np

__all__ = ['ArmBuffer']


class ArmBuffer:
    """A preallocated ring of (stamp, 7-value frame) samples.

    Every sample is written twice, ``capacity`` apart, so the newest
    ``len(self)`` samples are always one contiguous view: no copy per frame.
    """

    def __init__(self, capacity: int, long_step_s: float = np.inf):
        self.capacity = capacity
        # the stamp of the newest sample whose step from the one before is longer than this:
        # a window starting at or after it holds no such step (the spacing check's shortcut)
        self.long_step_s = long_step_s
        self._time = np.empty(2 * capacity)
        self._frame = np.empty((2 * capacity, 7))
        self.clear()

    def clear(self) -> None:
        """Forget every sample."""
        self._head = 0
        self._count = 0
        self.last_long_step_end = -np.inf

    def __len__(self) -> int:
        return self._count

    def push(self, stamp: float, frame: np.ndarray) -> None:
        """Append one sample (the oldest falls out when full)."""
        if self._count and stamp - self._time[self._head + self.capacity - 1] > self.long_step_s:
            self.last_long_step_end = stamp
        for index in (self._head, self._head + self.capacity):
            self._time[index] = stamp
            self._frame[index] = frame
        self._head = (self._head + 1) % self.capacity
        self._count = min(self._count + 1, self.capacity)

    def grown(self, capacity: int) -> 'ArmBuffer':
        """Return a buffer of ``capacity`` holding this one's samples."""
        bigger = ArmBuffer(capacity, self.long_step_s)
        for stamp, frame in zip(*self.view(), strict=True):
            bigger.push(float(stamp), frame)
        return bigger

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the held samples, oldest first, as (time, frame) views."""
        end = self._head + self.capacity
        return self._time[end - self._count : end], self._frame[end - self._count : end]

    @property
    def first(self) -> float:
        return (
            float(self._time[self._head + self.capacity - self._count]) if self._count else np.inf
        )

    @property
    def last(self) -> float:
        return float(self._time[self._head + self.capacity - 1]) if self._count else -np.inf

    @property
    def newest_frame(self) -> np.ndarray:
        return self._frame[self._head + self.capacity - 1]

    def steps_within(self, start: float, end: float) -> bool:
        """Return True when no step of more than ``long_step_s`` lies in ``start``..``end``.

        Counted as :func:`~desk_ros.core.spacing.longest_step` counts (the step into the
        window and the one from its last sample to ``end`` included), from what the pushes
        recorded, without a scan; False may also mean "not known so": scan then.
        """
        return self.last_long_step_end <= start and end - self.last <= self.long_step_s

    def frame_at(self, stamp: float) -> np.ndarray:
        """Return the newest sample's frame at or before ``stamp`` (the oldest held if none).

        What the arm was doing when a window ends, however the inputs' messages interleaved.
        """
        if self._count and stamp >= self.last:
            return self.newest_frame  # the usual case: no search
        times, frames = self.view()
        return frames[max(int(times.searchsorted(stamp, side='right')) - 1, 0)]
