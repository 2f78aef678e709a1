# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Sequence-wise nested selection chooses on the training subjects only."""

from dataclasses import replace

import pytest

from desk_ros.core.decoder import held_out_task_models
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.study.choice import SequenceCandidate, SequenceGrid
from desk_ros.study.errors import StudyError
from desk_ros.study.sequence_selection import nested_sequence

GRID = SequenceGrid(
    features={
        'raw': {'variant': 'raw'},
        'raw + duration': {'variant': 'raw', 'include_duration': True},
    },
    candidates=(
        SequenceCandidate('raw', ('extra_trees',)),
        SequenceCandidate('raw + duration', ('extra_trees',)),
    ),
)


@pytest.fixture(scope='module')
def four_subjects(yumi):
    return [t for t in yumi.trials if t.subject in ('S2', 'S3', 'S4', 'S5') and t.segments]


def relabelled(trials, subject):
    """Return the trials with every segment of ``subject`` given the next surgeme's label."""
    return [
        replace(
            t,
            segments=[
                replace(
                    s,
                    surgeme=DESK_SURGEMES[(s.label + 1) % len(DESK_SURGEMES)],
                    label=(s.label + 1) % len(DESK_SURGEMES),
                )
                for s in t.segments
            ],
        )
        if t.subject == subject
        else t
        for t in trials
    ]


def test_the_held_out_subjects_labels_do_not_change_what_is_chosen_for_it(four_subjects):
    ticks = []
    result = nested_sequence(
        four_subjects,
        GRID,
        task_models=held_out_task_models(four_subjects),
        tick=ticks.append,
    )
    assert len(ticks) == GRID.steps(['S2', 'S3', 'S4', 'S5']) == (4 + 6) * 2
    assert [f.subject for f in result.folds] == ['S2', 'S3', 'S4', 'S5']
    assert all(f.accuracy > 0.85 for f in result.folds)  # measured 0.95-0.99
    # S2's labels wrong: every other fold is hurt through its inner folds or its fit, S2's own
    # choice is not (its inner folds never read S2), and its outer score collapses
    wrong_labels = relabelled(four_subjects, 'S2')
    wrong = nested_sequence(wrong_labels, GRID, task_models=held_out_task_models(wrong_labels))
    assert (wrong.folds[0].chosen, wrong.folds[0].inner) == (
        result.folds[0].chosen,
        result.folds[0].inner,
    )
    assert wrong.folds[0].accuracy < 0.3
    assert all(w.inner != r.inner for w, r in zip(wrong.folds[1:], result.folds[1:], strict=True))


def test_candidates_it_cannot_fit_are_refused_when_the_grid_is_made():
    with pytest.raises(ValueError, match='minirocket take raw rows without duration'):
        SequenceGrid(
            features={'raw + duration': {'variant': 'raw', 'include_duration': True}},
            candidates=(SequenceCandidate('raw + duration', ('minirocket',)),),
        )
    with pytest.raises(ValueError, match="no feature choice 'fft'"):
        SequenceGrid(features={}, candidates=(SequenceCandidate('fft', ('extra_trees',)),))


def test_two_subjects_are_too_few(four_subjects):
    two = [t for t in four_subjects if t.subject in ('S2', 'S3')]
    with pytest.raises(StudyError, match='three or more subjects; found 2'):
        nested_sequence(two, GRID, task_models=held_out_task_models(two))
