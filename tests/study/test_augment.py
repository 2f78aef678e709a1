# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Augmented trials are other operators of the same task: labels follow the motion they stretch."""

import numpy as np
import pytest

from desk_ros.core.trial import label_at
from desk_ros.study.augment import Augmentation, augmented

pytestmark = pytest.mark.runtime


@pytest.fixture(scope='module')
def trial(real_trial):
    return real_trial


def test_each_trial_gets_its_copies_after_the_originals_and_the_same_seed_gives_the_same(trial):
    first = augmented([trial], Augmentation(copies=3), seed=5)
    again = augmented([trial], Augmentation(copies=3), seed=5)
    assert first[0] is trial and [t.trial for t in first[1:]] == [
        f'{trial.trial}~aug{k}' for k in range(3)
    ]
    for a, b in zip(first[1:], again[1:]):
        np.testing.assert_array_equal(a.arms['left'].frame, b.arms['left'].frame)


def test_a_copy_stretches_time_and_annotations_together(trial):
    copy = augmented([trial], Augmentation(copies=1, pace=(1.4, 1.4)), seed=0)[1]
    start = min(float(a.time[0]) for a in trial.arms.values())
    times = trial.arms['left'].time
    warped = start + (times - start) / 1.4
    np.testing.assert_allclose(copy.arms['left'].time, warped)
    np.testing.assert_array_equal(label_at(copy.segments, warped), label_at(trial.segments, times))
    assert copy.segments[-1].end - start == pytest.approx((trial.segments[-1].end - start) / 1.4)


def test_a_copy_moves_the_workspace_a_little_and_keeps_grippers_in_range(trial):
    copy = augmented([trial], Augmentation(copies=1), seed=1)[1]
    for arm in ('left', 'right'):
        before, after = trial.arms[arm].frame, copy.arms[arm].frame
        moved = np.linalg.norm(after[:, :2] - before[:, :2], axis=1)
        assert 0 < np.median(moved) < 0.03  # a 5 degree turn and a 1 cm shift of a small workspace
        assert np.all((after[:, 6] >= before[:, 6].min()) & (after[:, 6] <= before[:, 6].max()))
        assert np.abs(after[:, 2] - before[:, 2]).max() < 0.005  # height: noise only
