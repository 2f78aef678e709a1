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

from desk_ros.core.decoder import TaskDecoder, blend

DEFAULT_LAG_S = 1.0  # the node's ``lag``; an offline replay confirms alike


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
    raw: np.ndarray  # the causal classifier's probabilities, summing to 1


class _ProductQueue:
    """Matrices in time order; the product of all of them, oldest on the left, in O(1) each.

    Two stacks: the back one keeps the running product of what was pushed since the last
    transfer, the front one each element's product through the end of its block. Each matrix
    is multiplied a bounded number of times, so a frame costs the same at 8 Hz and 1 kHz.
    Products are rescaled as they grow: only their direction matters (messages are normalised).
    """

    def __init__(self):
        self.front: list[np.ndarray] = []  # front[-1]: the oldest element's product onwards
        self.back: list[np.ndarray] = []
        self.back_product: Optional[np.ndarray] = None

    def __len__(self) -> int:
        return len(self.front) + len(self.back)

    def clear(self) -> None:
        self.front, self.back, self.back_product = [], [], None

    def push(self, matrix: np.ndarray) -> None:
        self.back.append(matrix)
        self.back_product = (
            matrix if self.back_product is None else _scaled(self.back_product @ matrix)
        )

    def pop(self) -> None:
        """Drop the oldest matrix."""
        if not self.front:
            product = None
            for matrix in reversed(self.back):
                product = matrix if product is None else _scaled(matrix @ product)
                self.front.append(product)
            self.back, self.back_product = [], None
        self.front.pop()

    def times_ones(self) -> np.ndarray:
        """Return the product of every matrix times a vector of ones (IndexError if empty)."""
        if self.back_product is None and not self.front:
            raise IndexError('no matrices')
        vector = None if self.back_product is None else self.back_product.sum(axis=1)
        if self.front:
            vector = self.front[-1].sum(axis=1) if vector is None else self.front[-1] @ vector
        return vector


def _scaled(matrix: np.ndarray) -> np.ndarray:
    return matrix / matrix.max()


class FixedLagSmoother:
    """Push frames in order; get back each frame once it is ``lag_s`` seconds old, smoothed."""

    def __init__(self, decoder: TaskDecoder, lag_s: float):
        """Smooth behind ``decoder``, the causal filter, which :meth:`step` steps."""
        if not lag_s > 0:
            raise ValueError(f'lag must be positive, got {lag_s!r}')
        self.lag_s = float(lag_s)
        self.causal = decoder
        # forward over the lagged classifier's probabilities
        self.lagged = TaskDecoder(decoder.model)
        self.pending: deque[_Pending] = deque()
        # the backward step of each pending frame but the oldest: what follows the oldest
        self.steps = _ProductQueue()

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
            self.steps.push(self.causal.back_matrix(stamp - previous, emission))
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
            forward = frame.forward
            if lagged is not None:
                self.lagged.step(frame.stamp, lagged)
                forward = self.lagged.belief
            if len(self.steps):
                smoothed = forward * self.steps.times_ones()
                self.steps.pop()
            else:
                smoothed = forward.copy()
            smoothed /= smoothed.sum()
            published = blend(self.causal.surgemes(smoothed), frame.raw, self.causal.model.blend)
            confirmed.append(Confirmed(frame.stamp, published, now))
        return confirmed
