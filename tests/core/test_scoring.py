# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Scores against annotations: frames, label runs, segment events, failure alarms."""

import numpy as np
import pytest

from desk_ros.core.scoring import (
    SegmentTally,
    Span,
    auroc,
    edit_score,
    f1_at,
    judged_attempts,
    score,
    segment_tally,
)
from desk_ros.core.segments import SegmentEvent
from desk_ros.core.trial import Segment
from desk_ros.core.vocabulary import DESK_SURGEMES

pytestmark = pytest.mark.runtime


def test_edit_score_counts_segment_edits_not_frames():
    assert edit_score(np.array([0, 0, 1, 1, 2]), np.array([0, 1, 1, 1, 2])) == 100.0
    assert edit_score(np.array([0, 1, 2]), np.array([0, 2])) == pytest.approx(100 * (1 - 1 / 3))
    assert edit_score(np.array([0, 0, 0]), np.array([0, 1, 0])) == pytest.approx(100 * (1 - 2 / 3))


def test_frames_outside_every_segment_are_not_scored():
    segments = [Segment('S1', 0.0, 1.0, True, 1, 0), Segment('S2', 2.0, 3.0, True, 2, 1)]
    result = score(
        np.array([0.5, 1.5, 2.5]), np.array([0, 4, 1]), segments=segments, classes=DESK_SURGEMES
    )
    assert result.frames_scored == 2 and result.frames_unlabelled == 1
    assert result.frame_accuracy == 1.0
    assert result.f1[50] == 100.0


def test_segmental_f1_needs_the_overlap_it_names():
    truth = np.array([0] * 10 + [1] * 10)
    shifted = np.array([0] * 14 + [1] * 6)  # run IoUs 10/14 and 6/10
    assert f1_at(truth, shifted, 0.5) == 100.0
    assert f1_at(truth, shifted, 0.65) == 50.0
    assert f1_at(truth, np.array([0, 1] * 10), 0.1) < 20


def test_segment_iou_is_measured_on_the_annotated_time():
    segments = [Segment('S1', 0.0, 2.0, True, 1, 0), Segment('S2', 4.0, 6.0, True, 2, 1)]
    # S1 recognised over the unannotated 2..4 s as well: on all time IoU 0.5, on annotated 1
    predicted = [Span(0, 0.0, 4.0), Span(1, 4.0, 6.0), Span(2, 2.5, 3.5)]
    tally = segment_tally(predicted, [4.1, 6.2, 3.6], segments)
    assert tally.predicted == 2  # the S3 span lies in unannotated time only
    assert tally.hits[0.5] == 2 and tally.f1() == pytest.approx(100.0)
    assert tally.wall_predicted == 3 and tally.wall_hits == 2
    assert tally.delays == pytest.approx([2.1, 0.2])
    assert tally.end_errors == pytest.approx([2.0, 0.0])
    total = tally + SegmentTally()
    assert total.hits == tally.hits


def test_frame_f1_at_k_follows_the_standard_matching():
    truth = np.array([0] * 10 + [1] * 10)
    assert f1_at(truth, truth, 0.5) == pytest.approx(100.0)
    split = np.array([0] * 5 + [2] + [0] * 4 + [1] * 10)  # the S1 run broken in two
    # runs 0-5 and 6-10 both overlap the S1 run; only the better one (IoU 0.5) can match it
    assert f1_at(truth, split, 0.5) == pytest.approx(100 * 2 * (2 / 4) * (2 / 2) / (2 / 4 + 1))


def test_auroc_is_the_chance_a_failure_scores_above_a_pass():
    assert auroc([True, False, False], [0.9, 0.1, 0.5]) == 1.0
    assert auroc([True, False], [0.5, 0.5]) == 0.5
    assert auroc([True, True], [0.5, 0.2]) != auroc([True, True], [0.5, 0.2])  # nan: one class
    rng = np.random.default_rng(1)
    failed, scores = rng.random(200) < 0.3, rng.random(200)
    ranks = np.argsort(np.argsort(scores)) + 1  # the rank-sum form, independently
    n1, n0 = failed.sum(), (~failed).sum()
    expected = (ranks[failed].sum() - n1 * (n1 + 1) / 2) / (n1 * n0)
    assert auroc(failed, scores) == pytest.approx(expected)


def test_a_recognised_attempt_is_judged_by_its_own_outcome_and_a_retry_after_it():
    segments = [
        Segment('S2', 0.0, 2.0, False, 1, 1),
        Segment('S1', 2.0, 3.0, True, 2, 0),
        Segment('S2', 3.0, 5.0, True, 3, 1),
    ]
    events = [
        SegmentEvent('end', 'S2', 0.0, 1.9, 2.0, 19, 0.8),
        SegmentEvent('end', 'S1', 2.0, 2.9, 3.0, 9, 0.8),
        SegmentEvent('outcome', 'S2', 0.0, 1.9, 2.9, 19, 0.8, 0.9, True),
        SegmentEvent('end', 'S2', 3.0, 5.0, 5.1, 20, 0.8),
    ]
    first, second, third = judged_attempts(events, segments)
    assert first.failed and first.outcome.failed and first.retry_delay == pytest.approx(1.0)
    assert not second.failed and second.retry_delay == float('inf')
    assert third.outcome is None  # its outcome event was not issued (the replay ended)
