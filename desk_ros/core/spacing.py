# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""How densely a window is sampled, and whether that is like the windows a model was trained on.

A window's features interpolate each arm's samples onto a fixed grid. An arm that
arrives far sparser than in training (another rate), or a window that still holds
an outage, gives features the model never saw, and labels that differ from what
the same motion at the usual rate would give. The training side records what its
windows held (:class:`SpacingLimits`): the main window's median step (its
:data:`TRAINING_QUANTILE` over the training frames: the rate, with the slow
stretches real recordings have) and each window's longest step (the longest any
training window held: recordings have their own gaps, and a label across a gap
the model has seen is as good as the model). The recognizer withholds a label
whose window goes beyond either and says why.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional

import numpy as np

TRAINING_QUANTILE = 99.5  # percentile of the training windows' median step a live one may reach
STATISTIC_STEP_S = 0.1  # training frames are sampled this far apart for the statistics


@dataclass(frozen=True)
class SpacingLimits:
    """What a model's training windows held, in seconds.

    The main window's median step (its :data:`TRAINING_QUANTILE` over the frames), the
    longest step of each window (the main one, then the extra ones; the longest of all).
    """

    median_step_s: float
    longest_step_s: tuple[float, ...]


@dataclass(frozen=True)
class SpacingProblem:
    """How a window goes beyond its training limits: ``sparse`` input, or a ``gap`` in it."""

    kind: Literal['sparse', 'gap']
    text: str


def window_steps(time: np.ndarray, end: float, seconds: float) -> np.ndarray:
    """Return the steps between an arm's samples in the ``seconds`` before ``end``.

    ``time`` is increasing. The step from the last sample before the window into it
    and the one from the window's last sample to ``end`` count: an outage that began
    before the window or has not ended is part of it.
    """
    start = max(int(np.searchsorted(time, end - seconds, side='right')) - 1, 0)
    stop = int(np.searchsorted(time, end, side='right'))
    inside = time[start:stop]
    if len(inside) == 0:
        return np.array([np.inf])
    return np.diff(np.append(inside, end))


def training_limits(
    arm_times: list[list[np.ndarray]], references: list[np.ndarray], windows: tuple[float, ...]
) -> Optional[SpacingLimits]:
    """Return the limits that windows ending at reference-arm samples show, over all arms.

    ``arm_times[trial]`` holds each arm's stamps of one trial, ``references[trial]`` its
    reference arm's; ``windows`` the window lengths, main first. Frames whose longest
    window reaches before the trial's start are left out. None when no frame has the history.
    """
    medians, longest = [], [[] for _ in windows]
    history = max(windows)
    for times, ref in zip(arm_times, references):
        first = max(t[0] for t in times)
        ends = ref[ref >= first + history]
        if len(ends) == 0:
            continue
        grid = np.arange(ends[0], ends[-1] + STATISTIC_STEP_S / 2, STATISTIC_STEP_S)
        ends = ends[np.unique(np.minimum(np.searchsorted(ends, grid), len(ends) - 1))]
        for time in times:
            for end in ends:
                for i, seconds in enumerate(windows):
                    steps = window_steps(time, end, seconds)
                    longest[i].append(steps.max())
                    if i == 0:
                        medians.append(np.median(steps))
    if not medians:
        return None
    return SpacingLimits(
        float(np.percentile(medians, TRAINING_QUANTILE)), tuple(float(max(v)) for v in longest)
    )


def beyond_training(
    steps: np.ndarray, limits: SpacingLimits, window: int, seconds: float
) -> Optional[SpacingProblem]:
    """Say how the steps of window ``window`` (``seconds`` long) go beyond ``limits``; or None."""
    if window == 0 and np.median(steps) > limits.median_step_s:
        return SpacingProblem(
            'sparse',
            f'arrives every {np.median(steps):.3f} s (median in the {seconds:g} s window), '
            f'sparser than {TRAINING_QUANTILE:g} % of the training windows '
            f'({limits.median_step_s:.3f} s)',
        )
    longest = float(np.max(steps))
    if longest > limits.longest_step_s[window]:
        return SpacingProblem(
            'gap',
            f'has a {longest:.2f} s step between samples in the {seconds:g} s window, longer '
            f'than any training window held ({limits.longest_step_s[window]:.2f} s): labels '
            'resume once it has left the window',
        )
    return None
