# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Synthetic recordings are written in each robot's native files and read back as trials."""

import numpy as np
import pytest

from desk_ros.io.readers import load_folder
from desk_ros.io.synthetic import PROFILES, generate, is_synthetic

pytestmark = pytest.mark.runtime


@pytest.mark.parametrize('robot', sorted(PROFILES))
def test_each_robot_round_trips_through_its_reader(robot, tmp_path):
    generate(tmp_path, robot, subjects=2, trials=1, seed=3)
    loaded = load_folder(tmp_path)
    assert loaded.robot == robot
    assert len(loaded.trials) == 2
    assert is_synthetic(tmp_path)
    for trial in loaded.trials:
        rate = 1 / np.median(np.diff(trial.arms['left'].time))
        assert rate == pytest.approx(PROFILES[robot].rate_hz, rel=0.1)
        assert len(trial.segments) >= 21
        frame = trial.arms['right'].frame
        assert 0 <= frame[:, 6].min() < 0.1 and 0.9 < frame[:, 6].max() <= 1
        span = np.ptp(np.concatenate([trial.arms[a].frame[:, 1] for a in ('left', 'right')]))
        assert span == pytest.approx(1.6 * PROFILES[robot].scale, rel=0.35)


def test_the_generator_is_seeded(tmp_path):
    first = [
        p.read_bytes() for p in generate(tmp_path / 'a', 'dvrk', subjects=1, trials=1, seed=7)
    ]
    again = [
        p.read_bytes() for p in generate(tmp_path / 'b', 'dvrk', subjects=1, trials=1, seed=7)
    ]
    other = [
        p.read_bytes() for p in generate(tmp_path / 'c', 'dvrk', subjects=1, trials=1, seed=8)
    ]
    assert first == again
    assert first[0] != other[0]


def test_failed_attempts_are_followed_by_retries(tmp_path):
    generate(tmp_path, 'yumi', subjects=4, trials=3, seed=0)
    loaded = load_folder(tmp_path)
    assert loaded.report.counts['failed_attempts_retried'] > 5
    assert loaded.report.counts['glued_fields_split'] > 0  # the YuMi logger's quirk is reproduced
