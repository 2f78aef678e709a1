# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Whether the window ending at a stamp can be classified, and if not, why.

Each answer is a (counter, reason) pair: the counter the recognizer adds one to (its level in
:data:`~desk_ros.core.recognizer_status.NOT_READY_LEVEL`) and the reason its diagnostics
give. Checked in order, each arm in turn: a full window, fresh poses and gripper readings,
clocks that agree, then sampling like the training data's.
"""

from __future__ import annotations

import math
from typing import Mapping, Optional

from desk_ros.core.arm_buffer import ArmBuffer
from desk_ros.core.features import FeatureSpec
from desk_ros.core.spacing import SpacingLimits, beyond_training
from desk_ros.core.trial import ARMS

__all__ = ['spacing_problem', 'window_problem']

_SPACING_COUNTERS = {'sparse': 'skipped_sparse_input', 'gap': 'skipped_window_gap'}


def window_problem(
    buffers: Mapping[str, ArmBuffer],
    gripper_stamps: Mapping[str, float],
    stamp: float,
    *,
    spec: FeatureSpec,
    staleness_limit_s: float,
    reference_arm: str,
    spacing: Optional[SpacingLimits],
) -> Optional[tuple[str, str]]:
    """Return (counter, reason) of what stops a window ending at ``stamp``; None if nothing.

    ``gripper_stamps``: each arm's newest accepted gripper stamp; ``spacing``: the model's
    limits (None: not checked).
    """
    for arm in ARMS:
        buffer = buffers[arm]
        if gripper_stamps[arm] == -math.inf:  # its poses wait for a first reading
            return ('skipped_window_not_full', f'window not full: no {arm} gripper reading yet')
        if len(buffer) == 0 or buffer.first > stamp - spec.window_seconds:
            return (
                'skipped_window_not_full',
                f'window not full: the {arm} arm has less than {spec.window_seconds:g} '
                's of samples',
            )
        if buffer.last < stamp - staleness_limit_s:
            return (
                'skipped_stale',
                f'the {arm} arm is stale: newest pose {stamp - buffer.last:.3f} s old',
            )
        if gripper_stamps[arm] < stamp - staleness_limit_s:
            return (
                'skipped_gripper_silent',
                f'the {arm} gripper is silent: newest reading '
                f'{stamp - gripper_stamps[arm]:.3f} s older than the newest pose',
            )
        ahead = max(buffer.last, gripper_stamps[arm]) - stamp
        if ahead > staleness_limit_s:
            return (
                'skipped_clock_skew',
                f'clocks disagree: the {arm} arm has samples {ahead:.3f} s ahead of '
                f"the window's end ({reference_arm} pose)",
            )
    return spacing_problem(buffers, stamp, spec=spec, spacing=spacing)


def spacing_problem(
    buffers: Mapping[str, ArmBuffer],
    stamp: float,
    *,
    spec: FeatureSpec,
    spacing: Optional[SpacingLimits],
) -> Optional[tuple[str, str]]:
    """Return (counter, reason) when an arm's window is sampled unlike the training's."""
    if spacing is None:
        return None
    for arm in ARMS:
        buffer = buffers[arm]
        problem = beyond_training(
            buffer.view()[0],
            stamp,
            limits=spacing,
            windows=spec.window_lengths,
            steps_within=buffer.steps_within(stamp - spec.history_seconds, stamp),
        )
        if problem is not None:
            return _SPACING_COUNTERS[problem.kind], f'the {arm} arm {problem.text}'
    return None
