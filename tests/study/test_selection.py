# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Nested selection chooses on training subjects only; its result does not depend on scheduling.

On small synthetic recordings (three subjects, two trials each) with a small grid; the real
figures are in the training report.
"""

from dataclasses import replace
import re

import numpy as np
import pytest

from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.study.choice import Candidate, Grid, Setting, Tally, best, choose, never_worse
from desk_ros.study.config import FitSettings
from desk_ros.study.segment_report import segment_lines
from desk_ros.study.segment_study import run_segment_study
from desk_ros.study.selection import (
    model_setting,
    nested_loso,
    outer_fold_keys,
    published_keys,
    published_probabilities,
)

EVERY_8TH = FitSettings(stride=8)  # frames of every 8th sample: quicker fits
SMALL = {'variant': 'rfft_phase', 'coefficients': 4, 'window_seconds': 1.5, 'frames': 20}
GRID = Grid(
    {'small': SMALL, 'small+4s': {**SMALL, 'extra_windows': ((4.0, 2),)}},
    ('extra_trees', 'rf'),
    weights=(1.0,),
    blends=(0.0, 0.5, 1.0),
)


@pytest.fixture(scope='module')
def trials(three_subjects):
    return three_subjects


@pytest.fixture(scope='module')
def serial(trials):
    return nested_loso(trials, GRID, settings=EVERY_8TH)


def test_a_parallel_run_gives_exactly_the_serial_result(trials, serial):
    parallel = nested_loso(trials, GRID, settings=FitSettings(stride=8, jobs=2, backend='loky'))
    assert parallel.tallies == serial.tallies
    assert [f.chosen for f in parallel.folds] == [f.chosen for f in serial.folds]


def test_every_subject_is_held_out_once_and_its_raw_figure_is_the_chosen_classifier_alone(serial):
    assert [f.subject for f in serial.folds] == ['S1', 'S2', 'S3']
    for fold in serial.folds:
        alone = frozenset([fold.subject])
        classifier_alone = replace(fold.chosen, blend=0.0)
        assert fold.decoded == serial.tallies[alone, fold.subject, fold.chosen]
        assert fold.raw == serial.tallies[alone, fold.subject, classifier_alone]
        assert fold.decoded.frames > 500
    assert serial.pooled().frames == sum(f.decoded.frames for f in serial.folds)
    assert set(serial.fit_seconds) == {'extra_trees', 'rf'}


@pytest.fixture(scope='module')
def relabelled(trials):
    """Run the same grid with every segment of S1 given another surgeme."""
    wrong = {s: DESK_SURGEMES[(i + 3) % len(DESK_SURGEMES)] for i, s in enumerate(DESK_SURGEMES)}
    changed = [
        t
        if t.subject != 'S1'
        else replace(
            t, segments=[replace(s, surgeme=wrong[s.surgeme]) for s in t.segments]
        ).with_classes(t.classes)
        for t in trials
    ]
    return nested_loso(changed, GRID, settings=EVERY_8TH)


def test_the_held_out_subjects_annotations_never_reach_its_choice(serial, relabelled):
    before, after = serial.folds[0], relabelled.folds[0]
    assert before.subject == after.subject == 'S1'
    assert after.chosen == before.chosen and after.inner == before.inner
    assert after.decoded.accuracy < before.decoded.accuracy - 20


def test_fewer_than_three_subjects_are_refused_with_the_count(trials):
    with pytest.raises(ValueError, match='three or more subjects; found 2'):
        nested_loso([t for t in trials if t.subject != 'S3'], GRID)


def test_only_deployable_families_are_chosen_while_the_others_are_still_scored(serial):
    grid = replace(GRID, deployable=('rf',))
    folds = choose(serial.tallies, grid.deployable_settings(), subjects=['S1', 'S2', 'S3'])
    assert all(m.family == 'rf' for f in folds for m in f.chosen.members)
    assert any(m.family == 'extra_trees' for s in serial.per_setting for m in s.members)


def test_a_written_models_setting_is_chosen_without_the_subject_it_leaves_out(serial, relabelled):
    subjects = ['S1', 'S2', 'S3']
    chosen = model_setting(serial, GRID, subjects=subjects, held_out=frozenset({'S1'}))
    assert chosen in GRID.deployable_settings()
    assert model_setting(relabelled, GRID, subjects=subjects, held_out=frozenset({'S1'})) == chosen
    with pytest.raises(ValueError, match='can leave out one subject, not 2'):
        model_setting(serial, GRID, subjects=subjects, held_out=frozenset({'S2', 'S3'}))


def test_a_series_family_is_fitted_on_raw_windows_only_and_averaged_with_the_others_features():
    grid = Grid(
        {'small': SMALL, 'raw 4 s': {'variant': 'raw', 'window_seconds': 4.0}},
        ('extra_trees', 'rf', 'minirocket'),
        lead=1.5,
    )
    assert [c.name for c in grid.candidates()] == [
        'extra_trees, small',
        'rf, small',
        'minirocket, raw 4 s',
    ]
    pairs = [tuple(c.name for c in s) for s in grid.member_sets() if len(s) == 2]
    assert pairs == [
        ('extra_trees, small', 'rf, small'),
        ('extra_trees, small', 'minirocket, raw 4 s'),
        ('rf, small', 'minirocket, raw 4 s'),
    ]
    assert grid.settings()[-1].name.startswith('rf + minirocket, small / raw 4 s, ')
    # scored after the lead, not after the longer series window
    assert grid.lead_seconds() == 1.5
    assert replace(grid, lead=None).lead_seconds() == 4.0
    assert replace(grid, families=('extra_trees',), lead=None).lead_seconds() == 1.5


def test_mirrored_training_is_a_choice_of_its_own_and_never_averaged_with_the_recorded():
    grid = Grid({'small': SMALL}, ('extra_trees', 'rf'), mirrored=(False, True), lead=1.5)
    assert [c.name for c in grid.candidates()] == [
        'extra_trees, small',
        'rf, small',
        'extra_trees, small, mirrored',
        'rf, small, mirrored',
    ]
    pairs = [tuple(c.name for c in s) for s in grid.member_sets() if len(s) == 2]
    assert pairs == [
        ('extra_trees, small', 'rf, small'),
        ('extra_trees, small, mirrored', 'rf, small, mirrored'),
    ]
    named = {s.name.split(', w=')[0] for s in grid.settings()}
    assert 'extra_trees + rf, small, mirrored' in named and 'extra_trees, small' in named


def test_a_decoder_that_cost_one_inner_subject_frame_accuracy_is_not_chosen():
    decoded, alone = (Setting((Candidate('f', 'extra_trees'),), 1.0, b) for b in (1.0, 0.0))
    fold = lambda u: frozenset({'a', u})  # noqa: E731
    tallies = {
        # b: the decoder gains 10 points; c: it loses 5; pooled it is ahead, and only it
        # reaches the edit floor
        (fold('b'), 'b', decoded): Tally(100, 90, [90.0]),
        (fold('b'), 'b', alone): Tally(100, 80, [50.0]),
        (fold('c'), 'c', decoded): Tally(100, 70, [90.0]),
        (fold('c'), 'c', alone): Tally(100, 75, [50.0]),
    }
    subjects, outer = ['a', 'b', 'c'], frozenset({'a'})
    assert not never_worse(tallies, decoded, subjects=subjects, held_out=outer)
    assert never_worse(tallies, alone, subjects=subjects, held_out=outer)
    assert (
        best(tallies, [decoded, alone], subjects=subjects, held_out=outer, guarded=False)
        == decoded
    )
    assert best(tallies, [decoded, alone], subjects=subjects, held_out=outer) == alone


def test_every_chosen_setting_cost_its_inner_subjects_no_frame_accuracy(trials, serial):
    subjects = sorted({t.subject for t in trials})
    for fold in serial.folds:
        assert never_worse(
            serial.tallies, fold.chosen, subjects=subjects, held_out=frozenset([fold.subject])
        )


def test_the_outer_folds_predictions_alone_publish_and_score_segments_as_every_fits_do(
    trials, serial
):
    subjects = ['S1', 'S2', 'S3']
    kept = serial.keeping(set().union(*(outer_fold_keys(f, subjects) for f in serial.folds)))
    assert 0 < len(kept.predictions) < len(serial.predictions)
    for fold in serial.folds:
        for u in subjects:
            held_out = frozenset({fold.subject, u})
            published = [
                published_probabilities(trials, r, setting=fold.chosen, held_out=held_out, side=u)
                for r in (kept, serial)
            ]
            assert published[0].keys() == published[1].keys() and published[0]
            for name, (times, probabilities) in published[0].items():
                np.testing.assert_array_equal(times, published[1][name][0])
                np.testing.assert_array_equal(probabilities, published[1][name][1])
    report = [
        segment_lines(run_segment_study(trials, r, settings=EVERY_8TH)) for r in (kept, serial)
    ]
    assert report[0] == report[1]


def test_a_written_models_fits_are_kept_by_its_setting_and_the_subjects_it_is_trained_without(
    serial,
):
    chosen = model_setting(serial, GRID, subjects=['S1', 'S2', 'S3'], held_out=frozenset({'S1'}))
    keys = published_keys(chosen, [frozenset({'S1', 'S2'}), frozenset({'S1', 'S3'})])
    assert len(keys) == 2 * len(chosen.members)
    assert serial.keeping(keys).predictions.keys() == keys


def test_keeping_a_fit_the_nested_run_never_made_is_refused_naming_it(serial):
    candidate = serial.folds[0].chosen.members[0]
    expected = re.escape(f'no nested fit {candidate.name} without S1+S9')
    with pytest.raises(ValueError, match=f'^{expected}$'):
        serial.keeping({(frozenset({'S1', 'S9'}), candidate)})
