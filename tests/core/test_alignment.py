# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Annotations timed against the gripper: which ends it marks, by how much each trial trails."""

from dataclasses import replace

import numpy as np
import pytest

from desk_ros.core.alignment import (
    Marker,
    check_offsets,
    gripper_events,
    learn_markers,
    mis_synced,
    moved_segments,
    shifted,
    trial_estimates,
)
from desk_ros.core.trial import ArmSeries, Segment, Trial
from desk_ros.core.vocabulary import Vocabulary
from desk_ros.errors import DeskError
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.sources import read_vocabulary

GRASPS = (2.0, 12.0, 22.0)  # the left gripper closes here ...
RELEASES = (7.0, 17.0, 27.0)  # ... and opens here


def gripper_trial(lag: float, *, subject: str = 'S1', name: str = 'T1') -> Trial:
    """Return a 30 s trial at 100 Hz whose grasps and placings end ``lag`` s after the events."""
    time = np.arange(0.0, 30.0, 0.01)
    opening = np.ones_like(time)
    for closes, opens in zip(GRASPS, RELEASES, strict=True):
        opening[(time > closes) & (time < opens)] = 0.0
    frame = np.zeros((len(time), 7))
    frame[:, 6] = opening
    still = frame.copy()
    still[:, 6] = 1.0
    arms = {'left': ArmSeries(time, frame), 'right': ArmSeries(time, still)}
    segments, start = [], 0.0
    for closes, opens in zip(GRASPS, RELEASES, strict=True):
        ends = (('grasp', closes + lag), ('carry', opens - 2.0), ('place', opens + lag))
        for label, end in ends:
            segments.append(Segment(label, start, end, True, len(segments) + 1, 0))
            start = end
    classes = ('carry', 'grasp', 'place')
    trial = Trial('robot', subject, name, arms, segments, classes, ())
    return trial.with_classes(classes)


def test_a_gripper_closing_and_opening_are_timed_midway_between_the_samples_around_them():
    events = gripper_events(gripper_trial(0.0))
    assert [e.kind for e in events] == ['grasp', 'release'] * 3
    assert all(e.arm == 'left' for e in events)
    midway = np.ravel(
        [(closes + 0.005, opens - 0.005) for closes, opens in zip(GRASPS, RELEASES, strict=True)]
    )
    np.testing.assert_allclose([e.time for e in events], midway, atol=1e-9)


def test_the_ends_the_gripper_marks_are_learned_and_the_unmarked_label_is_left_out():
    assert learn_markers([gripper_trial(0.3), gripper_trial(0.4, name='T2')]) == (
        Marker('grasp', 'grasp'),
        Marker('place', 'release'),
    )


def test_annotations_drawn_late_give_a_negative_offset_of_their_lateness():
    late = gripper_trial(0.8)
    (found,) = trial_estimates([late], learn_markers([late]))
    assert found.offset == pytest.approx(-0.8)  # grasps at -0.795, releases at -0.805
    assert (found.boundaries, found.missed, found.spread) == (6, 0, pytest.approx(0.005))


def test_a_trial_shifted_by_its_own_estimate_then_sits_on_its_gripper():
    late = gripper_trial(0.8)
    markers = learn_markers([late])
    (before,) = trial_estimates([late], markers)
    moved, clipped = shifted(late, before.offset)
    (after,) = trial_estimates([moved], markers)
    assert after.offset == pytest.approx(0.0, abs=1e-9)
    assert clipped == 1 and moved.segments[0].start == 0.0  # the first started with the recording
    assert len(moved.segments) == len(late.segments)
    assert late.segments[0].end == pytest.approx(GRASPS[0] + 0.8)  # the original is untouched


def test_segments_moved_past_the_recording_are_clipped_or_dropped_and_counted():
    segments = [Segment('a', 0.0, 1.0, True, 1, 0), Segment('b', 1.0, 9.5, True, 2, 0)]
    moved, clipped = moved_segments(segments, 1.0, (0.0, 10.0))
    assert [(s.start, s.end) for s in moved] == [(1.0, 2.0), (2.0, 10.0)]
    assert clipped == 1
    gone, clipped = moved_segments(segments, -2.0, (0.0, 10.0))
    assert gone[0] is None and (gone[1].start, gone[1].end) == (0.0, 7.5) and clipped == 1


def test_a_trial_a_second_and_more_off_its_operator_is_named_as_probably_mis_synced():
    trials = [gripper_trial(0.5, name=f'T{i}') for i in range(4)]
    trials.append(gripper_trial(1.9, name='T9'))
    estimates = trial_estimates(trials, learn_markers(trials))
    ((odd, operator),) = mis_synced(estimates)
    assert odd.name == 'robot/S1_T9'
    assert operator == pytest.approx(-0.505)


def test_markers_a_vocabulary_gives_are_used_instead_of_learned_ones():
    given = (Marker('place', 'release'),)
    check = check_offsets([gripper_trial(0.3)], markers=given)
    assert check.markers == given and not check.learned
    assert check.trials[0].boundaries == 3


def test_a_vocabulary_file_names_the_gripper_event_that_ends_a_label(tmp_path):
    path = tmp_path / 'vocabulary.txt'
    path.write_text('reach\ngrasp,close on the peg,grasp\nplace,,release\n', encoding='utf-8')
    vocabulary = read_vocabulary(path)
    assert vocabulary.classes == ('reach', 'grasp', 'place')
    assert dict(vocabulary.gripper_ends) == {'grasp': 'grasp', 'place': 'release'}
    assert vocabulary.name('grasp') == 'close on the peg'
    path.write_text('reach\ngrasp,,squeeze\n', encoding='utf-8')
    with pytest.raises(DeskFormatError, match=r'vocabulary.txt:2: .*gripper event'):
        read_vocabulary(path)
    with pytest.raises(DeskError, match='not in the vocabulary'):
        Vocabulary(('a', 'b'), gripper_ends={'c': 'grasp'})


def test_on_the_real_yumi_trials_the_grasp_and_the_two_releases_mark_their_ends(yumi):
    check = check_offsets(yumi.trials)
    assert check.markers == (
        Marker('S2', 'grasp'),
        Marker('S5', 'release'),
        Marker('S7', 'release'),
    )
    operators = {e.subject: e.offset for e in check.operators}
    # every operator's annotations trail the gripper; S6's the most, by over a second
    assert all(offset < 0 for offset in operators.values())
    assert min(operators, key=operators.get) == 'S6' and operators['S6'] < -1.0
    assert not check.mis_synced


def test_a_real_yumi_trial_moved_a_second_and_a_half_is_named_mis_synced(yumi):
    trials = [t for t in yumi.trials if t.subject == 'S4']
    late, _ = shifted(trials[2], 1.5)
    check = check_offsets([*trials[:2], late, *trials[3:]])
    assert [e.name for e, _ in check.mis_synced] == [late.name]


def test_on_the_real_taurus_trials_the_offsets_rest_on_the_derived_labels(taurus):
    check = check_offsets(taurus.trials)
    assert Marker('S2', 'grasp') in check.markers
    assert [e.name for e in check.trials] == [t.name for t in taurus.trials if t.segments]
    assert all(e.boundaries >= 4 for e in check.trials)


def test_a_trial_without_a_gripper_event_near_its_ends_has_no_offset():
    still = gripper_trial(0.3)
    arms = {a: replace(s, frame=np.ones_like(s.frame)) for a, s in still.arms.items()}
    (found,) = trial_estimates([replace(still, arms=arms)], (Marker('grasp', 'grasp'),))
    assert found.offset is None and found.spread is None and found.missed == 3
