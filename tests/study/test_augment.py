# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Augmented trials are other operators of the same task: labels follow the motion they stretch."""

from dataclasses import replace

import numpy as np
import pytest

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.frames import matrix_from_rpy
from desk_ros.core.trial import label_at
from desk_ros.study.augment import Augmentation, augmented, mirrored
from desk_ros.study.dataset import build
from desk_ros.study.grids import DEFAULT_SEQUENCE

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
    for a, b in zip(first[1:], again[1:], strict=True):
        np.testing.assert_array_equal(a.arms['left'].frame, b.arms['left'].frame)


def test_a_copy_stretches_time_and_annotations_together(trial):
    copy = augmented([trial], Augmentation(copies=1, pace=(1.4, 1.4)), seed=0)[1]
    start = min(float(a.time[0]) for a in trial.arms.values())
    times = trial.arms['left'].time
    warped = start + (times - start) / 1.4
    # epoch seconds (1.5e9): assert_allclose's relative 1e-7 would pass 150 s off
    np.testing.assert_allclose(copy.arms['left'].time, warped, rtol=0, atol=1e-6)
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


def test_a_mirrored_trial_is_the_other_transfer_direction_and_twice_is_the_trial(trial):
    copy = mirrored(trial)
    assert copy.trial == f'{trial.trial}~mirrored' and copy.segments == trial.segments
    left, right = trial.arms['left'], trial.arms['right']
    middle = (left.frame[:, 1].mean() + right.frame[:, 1].mean()) / 2
    np.testing.assert_array_equal(copy.arms['left'].time, right.time)
    np.testing.assert_allclose(copy.arms['left'].frame[:, 1], 2 * middle - right.frame[:, 1])
    np.testing.assert_array_equal(
        copy.arms['left'].frame[:, [0, 2, 4, 6]], right.frame[:, [0, 2, 4, 6]]
    )
    np.testing.assert_array_equal(copy.arms['left'].frame[:, [3, 5]], -right.frame[:, [3, 5]])
    # M R M with M = diag(1, -1, 1), the reflection in the x-z plane, is the rotation mirrored
    flip = np.diag([1.0, -1.0, 1.0])
    reflected = flip @ matrix_from_rpy(right.frame[:, 3:6]) @ flip
    np.testing.assert_allclose(
        matrix_from_rpy(copy.arms['left'].frame[:, 3:6]), reflected, atol=1e-12
    )
    back = mirrored(copy)
    for arm in ('left', 'right'):
        np.testing.assert_allclose(back.arms[arm].frame, trial.arms[arm].frame, atol=1e-12)


def test_mirrored_rows_follow_the_recorded_ones_in_a_calibration_of_their_own(trial):
    spec = FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration([trial]))
    plain = build([trial], 'sequence', spec)
    both = build([trial], 'sequence', spec, mirror=True)
    assert len(both) == 2 * len(plain)
    np.testing.assert_array_equal(both.features[: len(plain)], plain.features)
    np.testing.assert_array_equal(both.labels[len(plain) :], plain.labels)
    copy = mirrored(trial)
    own = build([copy], 'sequence', replace(spec, **domain_calibration([copy])))
    np.testing.assert_array_equal(both.features[len(plain) :], own.features)
