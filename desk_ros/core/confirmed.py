# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Confirmed labels: the task decoder's belief about a frame ``lag`` seconds back.

The causal label of a frame is what its past allows. A frame ``lag`` seconds old has been
followed by ``lag`` seconds of frames, and under the task model (:mod:`desk_ros.core.decoder`)
what came after says something about it: a fixed-lag smoother combines the forward belief at
the frame with a backward message from every frame since (forward-backward over the last
``lag`` seconds). Each frame is confirmed once, by the first frame at least ``lag`` seconds
after it; the smoother gives the same answer online and offline because it sees the frames
in the same order.

The forward belief at a confirmed frame is either the causal filter's (frames scored by the
causal classifier) or, when each confirming frame brings ``lagged`` probabilities (a
classifier that saw the window ending at the confirming frame and was trained on the label of
the frame it confirms), a second forward filter over those.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

from desk_ros.core.decoder import TaskDecoder, blend
from desk_ros.core.errors import CoreError

__all__ = [
    'Confirmed',
    'ConfirmedSetting',
    'DEFAULT_LAG_S',
    'FixedLagSmoother',
    'SOURCES',
    'Source',
    'confirmed_frames',
]

DEFAULT_LAG_S = 1.0  # the node's ``lag``; an offline replay confirms alike
# what the forward belief at a confirmed frame comes from: the causal classifier's frames, or
# a lagged classifier's (one that saw ``lag`` seconds past the frame)
Source = Literal['causal', 'lagged']
SOURCES: tuple[Source, ...] = ('causal', 'lagged')


@dataclass(frozen=True)
class ConfirmedSetting:
    """How a model confirms: at which lag, from which classifier, blended how.

    ``blend`` is the share of the smoothed probabilities in the confirmed ones, the rest the
    source classifier's own (the causal classifier's at the frame, or the lagged classifier's
    at the confirming frame).
    """

    lag_s: float
    source: Source
    blend: float

    def describe(self) -> str:
        """Say it in one line (diagnostics, the model card)."""
        return f'{self.lag_s:g} s back, {self.source} classifier, smoothed share {self.blend:g}'


@dataclass(frozen=True)
class Confirmed:
    """A frame's confirmed probabilities, and the stamp of the frame that confirmed it."""

    stamp: float  # the confirmed frame's
    probabilities: np.ndarray  # published: the blend of ``smoothed`` and the source's own
    confirmed_at: float
    smoothed: np.ndarray  # the smoother's surgeme probabilities, before blending


@dataclass
class _Pending:
    stamp: float
    forward: np.ndarray  # the causal filter's sub-state belief at the frame
    raw: np.ndarray  # the causal classifier's probabilities, summing to 1


class _Steps:
    """The backward steps of the frames after the oldest pending one, oldest first.

    Row by row, each frame's chance that a sub-state is left over its time step and its
    emission scores, kept contiguous for the compiled backward pass: the rows in use slide
    along two arrays, moved to their start (or into arrays twice as long) when they reach the
    end, so a frame is copied a bounded number of times.
    """

    def __init__(self, size: int):
        self.leave, self.emission = np.empty((64, size)), np.empty((64, size))
        self.start = self.end = 0

    def __len__(self) -> int:
        return self.end - self.start

    def clear(self) -> None:
        self.start = self.end = 0

    def push(self, decoder: TaskDecoder, dt: float, emission: np.ndarray) -> None:
        """Add the step of a frame ``dt`` after the one before it."""
        if self.end == len(self.leave):
            used, rows = len(self), len(self.leave)
            capacity = 2 * rows if 2 * used > rows else rows
            self.leave = _to_start(self.leave, self.start, self.end, capacity)
            self.emission = _to_start(self.emission, self.start, self.end, capacity)
            self.start, self.end = 0, used
        decoder.leaving(dt, self.leave[self.end])
        self.emission[self.end] = emission
        self.end += 1

    def pop(self) -> None:
        """Drop the oldest step."""
        self.start += 1

    def rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the steps' leave and emission rows, oldest first."""
        return self.leave[self.start : self.end], self.emission[self.start : self.end]


def _to_start(rows: np.ndarray, start: int, end: int, capacity: int) -> np.ndarray:
    """Move ``rows[start:end]`` to the start of ``rows``, or of a new array if it is too short.

    The new array holds ``capacity`` rows; ``rows`` is kept when it holds at least as many.
    """
    moved = rows if len(rows) >= capacity else np.empty((capacity, rows.shape[1]))
    moved[: end - start] = rows[start:end]  # numpy copies overlapping rows as through a buffer
    return moved


class FixedLagSmoother:
    """Push frames in order; get back each frame once it is ``lag_s`` seconds old, smoothed.

    Each frame is confirmed by a backward pass over the frames after it, in compiled code and
    linear in the sub-states (the task model's chains are sparse): a confirmation costs in
    proportion to the frames ``lag_s`` holds, with no frame paying for others.
    """

    def __init__(self, decoder: TaskDecoder, lag_s: float, blend: Optional[float] = None):
        """Smooth behind ``decoder``, the causal filter, which :meth:`step` steps.

        ``blend``: the share of the smoothed probabilities in the confirmed ones (None: the
        task model's, as the causal labels blend).
        """
        if not lag_s > 0:
            raise CoreError(f'lag must be positive, got {lag_s!r}')
        self.lag_s = float(lag_s)
        self.blend = decoder.model.blend if blend is None else float(blend)
        self.causal = decoder
        # forward over the lagged classifier's probabilities
        self.lagged = TaskDecoder(decoder.model)
        self.pending: deque[_Pending] = deque()
        # the backward step of each pending frame but the oldest: what follows the oldest
        self.steps = _Steps(len(decoder.owner))

    def reset(self) -> None:
        """Forget every frame: nothing pending is confirmed."""
        self.causal.reset()
        self.lagged.reset()
        self.pending.clear()
        self.steps.clear()

    def step(
        self, stamp: float, probabilities: np.ndarray, lagged: Optional[np.ndarray] = None
    ) -> tuple[np.ndarray, list[Confirmed]]:
        """Push a frame's causal probabilities; return the published ones and those confirmed.

        The first are the causal decoder's for this frame; the second the frames this one
        confirms, oldest first.

        ``lagged``: probabilities of the classifier of the label ``lag_s`` back, from this
        frame's window; with them, each frame confirmed here starts from their forward filter.
        """
        done: list[Confirmed] = []
        if self.causal.restarts(stamp) and self.pending:
            # a long gap: nothing after it speaks of the frames before it, and no lagged
            # classifier saw them; they are confirmed by the frames they had
            done = self._confirm(len(self.pending), self.pending[-1].stamp, None)
        previous = self.causal.stamp
        emission, raw = self.causal.likelihood(probabilities)
        published = self.causal.update(stamp, emission, raw)
        if self.pending:
            self.steps.push(self.causal, stamp - previous, emission)
        self.pending.append(_Pending(stamp, self.causal.belief, raw))
        due = 0
        for frame in self.pending:
            if frame.stamp > stamp - self.lag_s:
                break
            due += 1
        return published, done + self._confirm(due, stamp, lagged)

    def flush(self) -> list[Confirmed]:
        """Confirm every pending frame with what followed it so far (the end of a recording)."""
        if not self.pending:
            return []
        return self._confirm(len(self.pending), self.pending[-1].stamp, None)

    def _confirm(self, due: int, now: float, lagged: Optional[np.ndarray]) -> list[Confirmed]:
        """Smooth and drop the ``due`` oldest pending frames (the newest pending is ``now``)."""
        confirmed = []
        for _ in range(due):
            frame = self.pending.popleft()
            forward, raw = frame.forward, frame.raw
            if lagged is not None:
                emission, raw = self.lagged.likelihood(lagged)
                self.lagged.update(frame.stamp, emission, raw)
                forward = self.lagged.belief
            smoothed = self.causal.smoothed(forward, *self.steps.rows())
            if len(self.steps):
                self.steps.pop()
            published = blend(smoothed, raw, self.blend)
            confirmed.append(Confirmed(frame.stamp, published, now, smoothed))
        return confirmed


def confirmed_frames(
    decoder: TaskDecoder,
    stamps: np.ndarray,
    *,
    probabilities: np.ndarray,
    lag_s: float,
    lagged: Optional[np.ndarray] = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Confirm one trial's frames in order, as the node does; the offline counterpart.

    Return each frame's smoothed surgeme probabilities (n, k) and the index of the frame that
    confirmed it (n,); frames no later frame confirms (the last ``lag_s`` seconds) are NaN
    and -1. ``lagged``: the lagged classifier's probabilities at every frame (n, k).
    """
    stamps = np.asarray(stamps, dtype=float)
    smoothed = np.full((len(stamps), len(decoder.model.stages)), np.nan)
    by = np.full(len(stamps), -1, dtype=np.int64)
    smoother = FixedLagSmoother(decoder, lag_s, 1.0)
    for n, stamp in enumerate(stamps):
        done = smoother.step(stamp, probabilities[n], None if lagged is None else lagged[n])[1]
        for confirmed in done:
            i = int(np.searchsorted(stamps, confirmed.stamp))
            smoothed[i], by[i] = (
                confirmed.smoothed,
                int(np.searchsorted(stamps, confirmed.confirmed_at)),
            )
    return smoothed, by
