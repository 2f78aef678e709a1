# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""How densely an arm is sampled, and whether that is like the data a model was trained on.

A window's features interpolate each arm's samples onto a fixed grid. An arm that
arrives far sparser than in training (another rate), or a window that still holds
an outage, gives features the model never saw, and labels that differ from what
the same motion at the usual rate would give. The training side records
(:class:`SpacingLimits`) the arm's recent step (the median of its last
:data:`RECENT_STEPS` steps: its rate, which one gap does not move; the
:data:`TRAINING_QUANTILE` over the training frames, since real recordings have
slow stretches) and each window's longest step (the longest any training window
held: recordings have their own gaps, and a label across a gap the model has
seen is as good as the model; and never less than :data:`GAP_TOLERANCE_STEPS`
recent steps, so that a few lost samples in clean training data's model do not
silence it). The recognizer withholds a label whose windows go beyond either and
says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from itertools import pairwise
from typing import Literal, Optional

import numpy as np

__all__ = [
    'GAP_TOLERANCE_STEPS',
    'RECENT_STEPS',
    'STATISTIC_STEP_S',
    'SpacingLimits',
    'SpacingProblem',
    'TRAINING_QUANTILE',
    'beyond_training',
    'longest_step',
    'recent_step',
    'training_limits',
]

RECENT_STEPS = 9  # an arm's rate: the median of this many of its newest steps
# a window may always hold a step of this many recent-step limits (a few lost samples), however
# clean the training data was: one lost message must not silence the longest window's length
GAP_TOLERANCE_STEPS = 10
TRAINING_QUANTILE = 99.5  # percentile of the training frames' recent step a live one may reach
STATISTIC_STEP_S = 0.1  # training frames are sampled this far apart for the statistics


@dataclass(frozen=True)
class SpacingLimits:
    """What a model's training data held, in seconds.

    The recent step (its :data:`TRAINING_QUANTILE` over the frames), and the longest
    step of each window (the main one, then the extra ones; the longest any held).
    """

    recent_step_s: float
    longest_step_s: tuple[float, ...]

    @cached_property
    def tolerated_step_s(self) -> tuple[float, ...]:
        """Each window's step limit: the longest held, at least GAP_TOLERANCE_STEPS recent."""
        return tuple(
            max(held, GAP_TOLERANCE_STEPS * self.recent_step_s) for held in self.longest_step_s
        )


@dataclass(frozen=True)
class SpacingProblem:
    """How an arm goes beyond the limits: ``sparse`` input, or a ``gap`` in a window."""

    kind: Literal['sparse', 'gap']
    text: str


def _past(time: np.ndarray, end: float) -> int:
    """Return the index past the last sample at or before ``end`` (increasing ``time``)."""
    if len(time) and time[-1] <= end:
        return len(time)  # the newest sample is not after end: the usual case, no search
    return int(np.searchsorted(time, end, 'right'))


def recent_step(time: np.ndarray, end: float) -> float:
    """Return the median of the last :data:`RECENT_STEPS` steps of samples up to ``end``."""
    stop = _past(time, end)
    recent = time[max(stop - RECENT_STEPS - 1, 0) : stop].tolist()  # a few: in Python
    steps = sorted(b - a for a, b in pairwise(recent))
    if not steps:
        return np.inf
    middle = len(steps) // 2  # the median as statistics.median takes it, without its checks
    return steps[middle] if len(steps) % 2 else (steps[middle - 1] + steps[middle]) / 2


def longest_step(time: np.ndarray, end: float, seconds: float) -> float:
    """Return the longest step between samples in the ``seconds`` before ``end``.

    ``time`` is increasing. The step from the last sample before the window into it
    and the one from the window's last sample to ``end`` count: an outage that began
    before the window or has not ended is part of it.
    """
    start = max(int(np.searchsorted(time, end - seconds, side='right')) - 1, 0)
    stop = _past(time, end)
    inside = time[start:stop]
    if len(inside) == 0:
        return np.inf
    last = end - float(inside[-1])
    return max(float(np.max(np.diff(inside))), last) if len(inside) > 1 else last


def training_limits(
    arm_times: list[list[np.ndarray]], references: list[np.ndarray], windows: tuple[float, ...]
) -> Optional[SpacingLimits]:
    """Return the limits that frames ending at reference-arm samples show, over all arms.

    ``arm_times[trial]`` holds each arm's stamps of one trial, ``references[trial]`` its
    reference arm's; ``windows`` the window lengths, main first. Frames whose longest
    window reaches before the trial's start are left out. None when no frame has the history.
    """
    recent, longest = [], [[] for _ in windows]
    for times, ref in zip(arm_times, references, strict=True):
        ends = ref[ref >= max(t[0] for t in times) + max(windows)]
        if len(ends) == 0:
            continue
        grid = np.arange(ends[0], ends[-1] + STATISTIC_STEP_S / 2, STATISTIC_STEP_S)
        ends = ends[np.unique(np.minimum(np.searchsorted(ends, grid), len(ends) - 1))]
        for time in times:
            for end in ends:
                recent.append(recent_step(time, end))
                for i, seconds in enumerate(windows):
                    longest[i].append(longest_step(time, end, seconds))
    if not recent:
        return None
    return SpacingLimits(
        float(np.percentile(recent, TRAINING_QUANTILE)), tuple(float(max(v)) for v in longest)
    )


def beyond_training(
    time: np.ndarray,
    end: float,
    *,
    limits: SpacingLimits,
    windows: tuple[float, ...],
    steps_within: bool = False,
) -> Optional[SpacingProblem]:
    """Say how an arm's samples ``time`` go beyond ``limits`` at ``end``; or None.

    ``steps_within``: the caller knows that no step in the longest window is longer than the
    shortest of the windows' limits (``min(limits.tolerated_step_s)``), so the windows are
    not scanned.
    """
    step = recent_step(time, end)
    if step > limits.recent_step_s:
        return SpacingProblem(
            'sparse',
            f'arrives every {step:.3f} s (median of its last {RECENT_STEPS} steps), sparser '
            f'than in {TRAINING_QUANTILE:g} % of the training frames '
            f'({limits.recent_step_s:.3f} s)',
        )
    if steps_within:
        return None
    tolerated = limits.tolerated_step_s
    # the windows end together: none holds a longer step than the longest window does
    if longest_step(time, end, max(windows)) <= min(tolerated):
        return None
    for seconds, limit in zip(windows, tolerated, strict=True):
        longest = longest_step(time, end, seconds)
        if longest > limit:
            return SpacingProblem(
                'gap',
                f'has a {longest:.2f} s step between samples in the {seconds:g} s window, '
                f'longer than any training window held and than {GAP_TOLERANCE_STEPS} recent '
                f'steps ({limit:.2f} s): labels resume once it has left the window',
            )
    return None
