# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Segment events, the confidence gate and the outcome model: what the node says about segments."""

import json

import numpy as np
import pytest

from desk_ros.core.errors import SegmentEventError
from desk_ros.core.segments import (
    LOOK_AHEAD_S,
    OUTCOME_FEATURES,
    SEGMENT_GAP_S,
    ConfidenceGate,
    OutcomeModel,
    SegmentEvent,
    SegmentTracker,
    gated,
    outcome_features,
    parse_segment_event,
)
from desk_ros.core.vocabulary import DESK_SURGEMES

pytestmark = pytest.mark.runtime

K, F = len(DESK_SURGEMES), len(OUTCOME_FEATURES)
STILL = np.zeros((2, 7))


def one_hot(k: int, p: float = 0.9) -> np.ndarray:
    out = np.full(K, (1 - p) / (K - 1))
    out[k] = p
    return out


def run(tracker, stamps, labels, frames=None):
    events = []
    for i, (t, k) in enumerate(zip(stamps, labels, strict=True)):
        events += tracker.push(
            t, k, probabilities=one_hot(k), frames=STILL if frames is None else frames[i]
        )
    return events


def constant_model(probability_logit: float, threshold: float = 0.5) -> OutcomeModel:
    """Return an outcome model of constant score: zero weights, one term per surgeme."""
    return OutcomeModel(
        np.zeros((K, F)), np.ones((K, F)), np.zeros(F), np.full(K, probability_logit), threshold
    )


def test_a_segment_starts_at_its_first_frame_and_ends_when_the_label_changes():
    stamps = 100 + 0.1 * np.arange(6)
    events = run(SegmentTracker(DESK_SURGEMES), stamps, [0, 0, 0, 1, 1, 1])
    assert [(e.kind, e.surgeme) for e in events] == [
        ('start', 'S1'),
        ('end', 'S1'),
        ('start', 'S2'),
    ]
    start, end, second = events
    assert start.start == stamps[0] and start.end is None and start.stamp == stamps[0]
    assert end.start == stamps[0] and end.end == stamps[2] and end.stamp == stamps[3]
    assert end.frames == 3 and end.confidence == pytest.approx(0.9)
    assert second.start == stamps[3]


def test_a_pause_or_an_interruption_ends_the_open_segment():
    tracker = SegmentTracker(DESK_SURGEMES)
    events = run(tracker, [100.0, 100.1, 100.2 + SEGMENT_GAP_S + 0.01], [3, 3, 3])
    assert [e.kind for e in events] == ['start', 'end', 'start']
    assert events[1].end == 100.1
    tracker.interrupt()
    events = run(tracker, [110.0], [3])
    assert [e.kind for e in events] == ['end', 'start']


def test_without_an_outcome_model_no_outcome_events_are_issued():
    events = run(SegmentTracker(DESK_SURGEMES), 100 + 0.1 * np.arange(40), [1] * 10 + [2] * 30)
    assert {e.kind for e in events} == {'start', 'end'}


def test_the_outcome_comes_look_ahead_seconds_after_the_segment_with_the_model_probability():
    tracker = SegmentTracker(DESK_SURGEMES, constant_model(np.log(0.8 / 0.2), threshold=0.7))
    stamps = 100 + 0.1 * np.arange(30)
    events = run(tracker, stamps, [1] * 10 + [2] * 20)
    outcome = [e for e in events if e.kind == 'outcome']
    assert len(outcome) == 1
    (judged,) = outcome
    assert judged.surgeme == 'S2' and judged.start == stamps[0] and judged.end == stamps[9]
    assert judged.stamp == pytest.approx(stamps[9] + LOOK_AHEAD_S)
    assert judged.failure_probability == pytest.approx(0.8) and judged.failed is True
    # issued after the end of S2's segment and the start of S3's
    kinds = [(e.kind, e.surgeme) for e in events]
    assert kinds.index(('outcome', 'S2')) > kinds.index(('start', 'S3'))


def test_flush_ends_the_open_segment_and_issues_the_waiting_outcomes():
    tracker = SegmentTracker(DESK_SURGEMES, constant_model(-2.0))
    run(tracker, [100.0, 100.1, 100.2], [0, 0, 4])
    flushed = tracker.flush(100.3)
    assert [(e.kind, e.surgeme) for e in flushed] == [
        ('end', 'S5'),
        ('outcome', 'S1'),
        ('outcome', 'S5'),
    ]
    assert all(not e.failed for e in flushed if e.kind == 'outcome')


def test_the_outcome_features_do_not_depend_on_which_arm_carries_the_peg():
    rng = np.random.default_rng(0)
    stamps = 100 + 0.05 * np.arange(30)
    frames = rng.normal(size=(30, 2, 7)) * 0.01
    frames[:, 0, :3] += np.linspace(0, 0.2, 30)[:, None]  # the left arm travels
    after = rng.normal(size=(10, 2, 7)) * 0.01
    after_stamps = stamps[-1] + 0.05 * np.arange(1, 11)
    left_active = outcome_features(stamps, frames, after_stamps=after_stamps, after_frames=after)
    right_active = outcome_features(
        stamps, frames[:, ::-1], after_stamps=after_stamps, after_frames=after[:, ::-1]
    )
    assert left_active.shape == (F,)
    assert np.allclose(left_active, right_active)


def test_the_outcome_features_see_a_gripper_that_reopens_after_a_grasp():
    stamps = 100 + 0.1 * np.arange(10)
    frames = np.zeros((10, 2, 7))
    frames[:, 0, 0] = np.linspace(0, 0.1, 10)
    frames[:, :, 6] = 1.0
    frames[5:, 0, 6] = 0.0  # closes on the peg
    after_stamps = stamps[-1] + 0.1 * np.arange(1, 6)
    held, reopened = np.zeros((5, 2, 7)), np.zeros((5, 2, 7))
    held[:, 1, 6] = reopened[:, 1, 6] = 1.0
    reopened[2:, 0, 6] = 1.0
    names = list(OUTCOME_FEATURES)
    kept = outcome_features(stamps, frames, after_stamps=after_stamps, after_frames=held)
    lost = outcome_features(stamps, frames, after_stamps=after_stamps, after_frames=reopened)
    i = names.index('after_active_gripper_max')
    assert kept[i] == 0.0 and lost[i] == 1.0
    assert lost[names.index('after_active_gripper_reversals')] == 1


def test_an_event_survives_its_json_and_the_parser_names_what_is_wrong():
    event = SegmentEvent('outcome', 'S2', 100.0, 101.5, 102.5, 16, 0.83, 0.71, True)
    assert parse_segment_event(event.to_json()) == event
    assert json.loads(event.to_json())['failed'] is True
    start = SegmentEvent('start', 'S3', 100.0, None, 100.0, 1, 0.5)
    assert parse_segment_event(start.to_json()) == start
    good = json.loads(event.to_json())
    for change, message in (
        ({'kind': 'middle'}, "'event.kind' is 'middle', expected one of"),
        ({'end': None}, "'event.end' is null for a start event and a stamp for the others"),
        ({'failure_probability': None}, 'failure_probability and failed on an outcome event'),
        ({'failed': 'yes'}, "'event.failed' expected true, false or null"),
        ({'frames': 0}, "'event.frames' is 0, expected 1 to"),
        ({'stamp': 'soon'}, "'event.stamp' expected a number, got a string"),
        ({'confidence': True}, "'event.confidence' expected a number, got a boolean"),
    ):
        with pytest.raises(SegmentEventError, match=message):
            parse_segment_event(json.dumps({**good, **change}), '/recognizer/segment_events')
    with pytest.raises(SegmentEventError, match=r"'event' lacks fields \['confidence'\]"):
        parse_segment_event(json.dumps({k: v for k, v in good.items() if k != 'confidence'}))
    with pytest.raises(SegmentEventError, match='segment event: not JSON'):
        parse_segment_event('{kind: start')
    with pytest.raises(SegmentEventError, match='NaN is not a JSON number'):
        parse_segment_event(json.dumps({**good, 'stamp': float('nan')}))
    with pytest.raises(SegmentEventError, match="^/recognizer/segment_events: field 'event.kind'"):
        parse_segment_event(json.dumps({**good, 'kind': 'middle'}), '/recognizer/segment_events')


def test_the_gate_holds_the_label_until_another_surgeme_is_confident_enough():
    thresholds = np.zeros(K)
    thresholds[1] = 0.8
    probabilities = np.array([one_hot(0), one_hot(1, 0.6), one_hot(1, 0.85), one_hot(2, 0.3)])
    assert list(gated(thresholds, probabilities)) == [0, 0, 1, 2]
    assert list(gated(np.zeros(K), probabilities)) == list(probabilities.argmax(axis=1))
    gate = ConfidenceGate(thresholds)
    gate.step(one_hot(0))
    gate.reset()
    assert gate.step(one_hot(1, 0.5)) == 1  # after a reset the first frame is taken as it is
