# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Augmented training trials for operator variety: pace, workspace placement, timing, noise.

Each copy of a trial is one operator the recordings do not have: faster or slower (its time
axis and annotations stretched together), the whole workspace turned about the vertical axis
and shifted, the grippers closing a little earlier or later than the arms move, and sensor
noise on positions and angles. :func:`mirrored` is the same trial in the task's other transfer
direction (the peg passed right to left instead of left to right): the arms swap roles. Only
training rows are augmented; calibration and every score use the recordings as they are.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from desk_ros.core.trial import ArmSeries, Trial

__all__ = ['Augmentation', 'augmented', 'mirrored']

X, Y, ROLL, YAW, GRIPPER = 0, 1, 3, 5, 6


@dataclass(frozen=True)
class Augmentation:
    """How many copies of each training trial, and how far each may move from the original."""

    copies: int = 2
    pace: tuple[float, float] = (0.7, 1.4)  # the copy's operator is this many times as fast
    turn_rad: float = np.radians(5.0)  # about the vertical axis, around the trial's centre
    shift_m: float = 0.01  # horizontal, the same for both arms
    gripper_lag_s: float = 0.1  # the grippers' readings move this much in time
    position_noise_m: float = 0.0005
    angle_noise_rad: float = 0.005


def augmented(trials: list[Trial], augmentation: Augmentation, seed: int) -> list[Trial]:
    """Return ``trials`` followed by ``augmentation.copies`` altered copies of each."""
    rng = np.random.default_rng([seed, 7919])
    copies = [
        _altered(trial, augmentation, rng=rng, k=k)
        for k in range(augmentation.copies)
        for trial in trials
    ]
    return [*trials, *copies]


def _altered(trial: Trial, a: Augmentation, *, rng: np.random.Generator, k: int) -> Trial:
    pace = float(np.exp(rng.uniform(np.log(a.pace[0]), np.log(a.pace[1]))))
    turn = rng.uniform(-a.turn_rad, a.turn_rad)
    shift = rng.uniform(-a.shift_m, a.shift_m, size=2)
    lag = rng.uniform(-a.gripper_lag_s, a.gripper_lag_s)
    start = min(float(arm.time[0]) for arm in trial.arms.values())
    centre = np.mean([arm.frame[:, [X, Y]].mean(axis=0) for arm in trial.arms.values()], axis=0)
    c, s = np.cos(turn), np.sin(turn)
    arms = {}
    for name, arm in trial.arms.items():
        frame = arm.frame.copy()
        xy = frame[:, [X, Y]] - centre
        frame[:, X] = c * xy[:, 0] - s * xy[:, 1] + centre[0] + shift[0]
        frame[:, Y] = s * xy[:, 0] + c * xy[:, 1] + centre[1] + shift[1]
        frame[:, YAW] += turn  # roll-pitch-yaw about fixed axes: a turn about z adds to yaw
        frame[:, GRIPPER] = np.interp(arm.time - lag, arm.time, arm.frame[:, GRIPPER])
        frame[:, :3] += rng.normal(0.0, a.position_noise_m, size=(len(frame), 3))
        frame[:, 3:6] += rng.normal(0.0, a.angle_noise_rad, size=(len(frame), 3))
        arms[name] = ArmSeries(start + (arm.time - start) / pace, frame, arm.joints)
    segments = [
        replace(
            seg, start=start + (seg.start - start) / pace, end=start + (seg.end - start) / pace
        )
        for seg in trial.segments
    ]
    return replace(trial, trial=f'{trial.trial}~aug{k}', arms=arms, segments=segments)


def mirrored(trial: Trial) -> Trial:
    """Return ``trial`` mirrored in the vertical x-z plane between its arms, arms swapped.

    What the other arm would have done in the other transfer direction: each arm's series
    becomes the other arm's, y reflected about the middle of the two arms' mean y, and the
    orientation ``M R M`` (``M`` = diag(1, -1, 1)), which for roll-pitch-yaw about fixed axes
    negates roll and yaw and keeps pitch.
    """
    middle = float(np.mean([arm.frame[:, Y].mean() for arm in trial.arms.values()]))
    arms = {}
    for name, other in (('left', 'right'), ('right', 'left')):
        source = trial.arms[other]
        frame = source.frame.copy()
        frame[:, Y] = 2.0 * middle - frame[:, Y]
        frame[:, ROLL] = -frame[:, ROLL]
        frame[:, YAW] = -frame[:, YAW]
        arms[name] = ArmSeries(source.time, frame, source.joints)
    return replace(trial, trial=f'{trial.trial}~mirrored', arms=arms)
