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
from typing import Optional

import numpy as np

from desk_ros.core.decoder import TaskDecoder, TaskModel, blend


@dataclass(frozen=True)
class Confirmed:
    """A frame's confirmed probabilities, and the stamp of the frame that confirmed it."""

    stamp: float  # the confirmed frame's
    probabilities: np.ndarray  # published: the model's blend of smoothed and raw
    confirmed_at: float


@dataclass
class _Pending:
    stamp: float
    forward: np.ndarray  # the causal filter's sub-state belief at the frame
    emission: np.ndarray  # the frame's emission score per sub-state
    raw: np.ndarray  # the causal classifier's probabilities, summing to 1


class FixedLagSmoother:
    """Push frames in order; get back each frame once it is ``lag_s`` seconds old, smoothed."""

    def __init__(self, model: TaskModel, lag_s: float):
        if not lag_s > 0:
            raise ValueError(f'lag must be positive, got {lag_s!r}')
        self.lag_s = float(lag_s)
        self.causal = TaskDecoder(model)
        self.lagged = TaskDecoder(model)  # forward over the lagged classifier's probabilities
        self.pending: deque[_Pending] = deque()

    def reset(self) -> None:
        """Forget every frame: nothing pending is confirmed."""
        self.causal.reset()
        self.lagged.reset()
        self.pending.clear()

    def step(
        self, stamp: float, probabilities: np.ndarray, lagged: Optional[np.ndarray] = None
    ) -> list[Confirmed]:
        """Push a frame's causal probabilities; return the frames it confirms, oldest first.

        ``lagged``: probabilities of the classifier of the label ``lag_s`` back, from this
        frame's window; with them, each frame confirmed here starts from their forward filter.
        """
        done: list[Confirmed] = []
        if self.causal.restarts(stamp) and self.pending:
            # a long gap: nothing after it speaks of the frames before it, and no lagged
            # classifier saw them; they are confirmed by the frames they had
            done = self._confirm(len(self.pending), self.pending[-1].stamp, None)
        self.causal.step(stamp, probabilities)
        emission, raw = self.causal.likelihood(probabilities)
        self.pending.append(_Pending(stamp, self.causal.belief, emission, raw))
        due = sum(1 for p in self.pending if p.stamp <= stamp - self.lag_s)
        return done + self._confirm(due, stamp, lagged)

    def flush(self) -> list[Confirmed]:
        """Confirm every pending frame with what followed it so far (the end of a recording)."""
        if not self.pending:
            return []
        return self._confirm(len(self.pending), self.pending[-1].stamp, None)

    def _confirm(self, due: int, now: float, lagged: Optional[np.ndarray]) -> list[Confirmed]:
        """Smooth and drop the ``due`` oldest pending frames (the newest pending is ``now``)."""
        if due == 0:
            return []
        frames = list(self.pending)
        message = np.ones_like(frames[-1].forward)
        backward = [message] * len(frames)
        for j in range(len(frames) - 1, 0, -1):
            after, before = frames[j], frames[j - 1]
            message = self.causal.back(after.stamp - before.stamp, after.emission * message)
            message = message / message.sum()
            backward[j - 1] = message
        confirmed = []
        for frame, message in zip(frames[:due], backward[:due]):
            forward = frame.forward
            if lagged is not None:
                self.lagged.step(frame.stamp, lagged)
                forward = self.lagged.belief
            smoothed = forward * message
            smoothed /= smoothed.sum()
            published = blend(self.causal.surgemes(smoothed), frame.raw, self.causal.model.blend)
            confirmed.append(Confirmed(frame.stamp, published, now))
        for _ in range(due):
            self.pending.popleft()
        return confirmed
