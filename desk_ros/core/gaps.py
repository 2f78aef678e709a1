# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Gaps in a stream of time stamps: where samples went missing.

A robot driver stamps its samples at a steady rate, so a step between two
consecutive stamps much longer than the usual one means samples are
missing: lost in transport (a full input queue), never sent (a stalled
publisher) or absent from a recording. :class:`GapDetector` learns the
usual step as the stream goes and counts such gaps; the recognizer runs one
per input and the readers one per arm file, so both say how much input was
missing, by the same rule. A step longer than ``silence_s`` (the recognizer's staleness
limit, :data:`SILENCE_S` by default) is a silence instead: the stream paused (a Taurus's pedal
released, a logger stopped), which the node reports while it lasts; it is counted apart, not
as samples missing.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np

__all__ = [
    'GAP_FACTOR',
    'GapDetector',
    'Gaps',
    'RATE_CHANGE_RUN',
    'SILENCE_S',
    'SMOOTHING',
    'SequenceGaps',
    'WARM_UP_STEPS',
    'count_gaps',
]

GAP_FACTOR = 1.75  # a step longer than this many usual steps is a gap (one lost sample makes it 2)
SMOOTHING = 0.05  # weight of each new ordinary step in the usual step
RATE_CHANGE_RUN = 3  # this many gaps in a row: the rate itself changed, learn the new step
# the usual step starts as the median of this many steps (gaps among them are not counted)
WARM_UP_STEPS = 8
SILENCE_S = 0.5  # a longer step is a silence (the node's default staleness limit)


class GapDetector:
    """Counts gaps in stamps pushed one at a time.

    A stamp not after the previous one is left out, unless it lies more
    than ``jump_back_s`` before it: then time jumped back (a reset, a
    looping bag) and the stream starts over, keeping the usual step.
    """

    def __init__(self, jump_back_s: float = 0.5, silence_s: float = SILENCE_S):
        self.jump_back_s = jump_back_s
        self.silence_s = silence_s
        self.step: Optional[float] = None  # the usual step between stamps, seconds
        self.last: Optional[float] = None
        self.gaps = 0
        self.missing = 0
        self.silences = 0
        self._run = 0
        self._first_steps = []

    def restart(self) -> None:
        """Start the stream over (time was re-based): the next stamp opens it; the step stays."""
        self.last = None
        self._run = 0

    def push(self, stamp: float, lost: int = 0) -> int:
        """Record the next stamp; returns the samples estimated missing just before it (0: none).

        ``lost`` is how many messages the transport says were lost just
        before this one (publisher sequence numbers): the estimate is at
        least that, and such a step is not taken for a change of rate.
        """
        last = self.last
        if last is not None and stamp <= last:
            if stamp < last - self.jump_back_s:
                self.last = stamp
            return 0
        self.last = stamp
        if last is None:
            return 0
        step = stamp - last
        if step > self.silence_s and not lost:
            self.silences += 1  # a pause of the stream: no sample was due
            return 0
        if self.step is None:
            self._first_steps.append(step)
            if len(self._first_steps) == WARM_UP_STEPS:
                self.step = float(np.median(self._first_steps))
            return 0
        if step <= GAP_FACTOR * self.step and not lost:
            self.step += SMOOTHING * (step - self.step)
            self._run = 0
            return 0
        missing = max(1, int(round(step / self.step)) - 1, lost)
        if lost:
            self._run = 0
        else:
            self._run += 1
            if self._run >= RATE_CHANGE_RUN:
                self.step, self._run = step, 0
        self.gaps += 1
        self.missing += missing
        return missing


class SequenceGaps:
    """Messages lost in transport, from the publisher's sequence numbers.

    Exact when one publisher feeds the topic; a number at or below the
    previous one means another (or a restarted) publisher, and the count
    starts over without counting anything.
    """

    def __init__(self):
        self.last: Optional[int] = None
        self.lost = 0

    def push(self, sequence: Optional[int]) -> int:
        """Record the next message's sequence number (None or 0: unknown); return how many lost.

        The count is of the messages lost just before this one.
        """
        if not sequence:
            return 0
        last, self.last = self.last, sequence
        if last is None or sequence <= last:
            return 0
        lost = sequence - last - 1
        self.lost += lost
        return lost


class Gaps(NamedTuple):
    """What a series of stamps lacks: gaps, the samples missing in them, and silences."""

    gaps: int
    missing: int
    silences: int


def count_gaps(stamps: np.ndarray, silence_s: float = SILENCE_S) -> Gaps:
    """Return the gaps, samples estimated missing and silences of a series of increasing stamps."""
    detector = GapDetector(silence_s=silence_s)
    for stamp in np.asarray(stamps, dtype=float):
        detector.push(float(stamp))
    return Gaps(detector.gaps, detector.missing, detector.silences)
