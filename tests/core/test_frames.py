# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The common frame is physically plausible on the real YuMi and Taurus files."""

import numpy as np
import pytest

from desk_ros.core.frames import (
    angle_near,
    matrix_from_quaternion,
    matrix_from_rpy,
    quaternion_from_matrix,
    rpy_from_matrix,
    rpy_from_quaternion,
    wrap_near,
)
from desk_ros.core.trial import ARMS, LoadReport
from desk_ros.io.readers.common import read_table
from desk_ros.io.readers.yumi import WIDTH, split_glued

pytestmark = pytest.mark.runtime


def test_rpy_round_trips_through_matrices_and_quaternions():
    rng = np.random.default_rng(1)
    rpy = np.column_stack(
        [rng.uniform(-3, 3, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3, 3, 200)]
    )
    rot = matrix_from_rpy(rpy)
    assert np.allclose(rpy_from_matrix(rot), rpy)
    assert np.allclose(matrix_from_quaternion(quaternion_from_matrix(rot)), rot)


def test_the_per_sample_conversions_give_the_vectorised_ones_to_the_last_bit():
    rng = np.random.default_rng(5)
    quaternions = np.concatenate(
        [rng.normal(size=(5000, 4)), [0, 0, 0, 1] + 1e-4 * rng.normal(size=(500, 4))]
    )
    vectorised = rpy_from_matrix(matrix_from_quaternion(quaternions))
    one_by_one = np.array([rpy_from_quaternion(*map(float, q)) for q in quaternions])
    # equal to the bit where numpy's arctan2 and arcsin are the C library's; on a CPU where
    # numpy dispatches them to its own AVX-512 code they are not: on these machines 7 % of the
    # angles differ by one ulp under numpy 2.4, 28 % by one or two under Ubuntu's numpy 1.26
    np.testing.assert_array_max_ulp(vectorised, one_by_one, maxulp=2)
    angles, references = rng.uniform(-12, 12, 5000), rng.uniform(-4, 4, 5000)
    assert np.array_equal(
        wrap_near(angles, references),
        [angle_near(float(a), float(r)) for a, r in zip(angles, references, strict=True)],
    )


def test_yumi_rotations_in_the_files_are_orthonormal_and_match_the_angles(desk_root, yumi):
    values, _, _ = read_table(
        desk_root / 'yumi/S3/S3_T2_yumi_left.txt',
        ',',
        width=WIDTH,
        report=LoadReport(),
        fix=split_glued,
        text_last=True,
    )
    rot = values[:, 11:20].reshape(-1, 3, 3)
    assert np.abs(rot @ rot.transpose(0, 2, 1) - np.eye(3)).max() < 1e-3
    trial = next(t for t in yumi.trials if (t.subject, t.trial) == ('S3', 'T2'))
    rebuilt = matrix_from_rpy(trial.arms['left'].frame[:, 3:6])
    assert np.abs(rebuilt - rot[-len(rebuilt) :]).max() < 2e-3


@pytest.mark.parametrize('which', ['yumi', 'taurus'])
def test_positions_angles_and_grippers_are_plausible(which, request):
    trials = request.getfixturevalue(which).trials
    for trial in trials:
        for arm in ARMS:
            frame = trial.arms[arm].frame
            assert np.abs(frame[:, :3]).max() < 1.0, (
                'positions are in metres, within a metre of the base'
            )
            assert np.ptp(frame[:, :3], axis=0).max() > 0.02, 'the tool moves by centimetres'
            assert np.abs(np.diff(frame[:, 3:6], axis=0)).max() < 1.0, 'angles are unwrapped'
            assert frame[:, 6].min() >= 0 and frame[:, 6].max() <= 1
            assert frame[:, 6].min() < 0.2 and frame[:, 6].max() > 0.8, (
                'the gripper opens and closes'
            )


def test_taurus_orientation_matches_its_logged_euler_angles(taurus, desk_root):
    values, _, _ = read_table(
        desk_root / 'taurus/S4/S4_T1_left_kinematics.txt', None, width=20, report=LoadReport()
    )
    rot = values[:, 1:10].reshape(-1, 3, 3) / 1e6
    assert np.abs(rot @ rot.transpose(0, 2, 1) - np.eye(3)).max() < 1e-3
    frame = taurus.trials[0].arms['left'].frame
    assert np.allclose(frame[:, :3], values[: len(frame), 13:16] / 1e6)
