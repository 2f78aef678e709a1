# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Confirmed labels are chosen on the inner folds of nested selection and scored on the outer.

On small synthetic recordings (three subjects, two trials each) with a small grid; the real
figures are in the training report and docs/results.md.
"""

import numpy as np
import pytest

from desk_ros.core.confirmed import ConfirmedSetting
from desk_ros.core.trial import Segment
from desk_ros.study.choice import Grid
from desk_ros.study.config import FitSettings
from desk_ros.study.confirmed_report import confirmed_lines
from desk_ros.study.confirmed_selection import (
    StreamTally,
    choose_confirmed,
    confirmed_study,
    table_lags,
)
from desk_ros.study.selection import nested_loso

EVERY_8TH = FitSettings(stride=8)  # frames of every 8th sample: quicker fits
SMALL = {'variant': 'rfft_phase', 'coefficients': 4, 'window_seconds': 1.5, 'frames': 20}
GRID = Grid({'small': SMALL}, ('extra_trees',), weights=(1.0,), blends=(0.0, 1.0))
LAGS = (0.5, 1.0)


@pytest.fixture(scope='module')
def nested(three_subjects):
    return nested_loso(three_subjects, GRID, settings=EVERY_8TH)


@pytest.fixture(scope='module')
def study(three_subjects, nested):
    base = nested.folds[0].chosen
    return confirmed_study(
        three_subjects,
        nested,
        grid=GRID,
        lags=LAGS,
        settings=EVERY_8TH,
        model_base=base,
        model_lag=1.0,
    )


def test_lag_zero_is_the_nested_runs_causal_outer_folds(nested, study):
    assert study.lags == (0.0, *LAGS)
    for fold, row in zip(nested.folds, study.folds[0.0], strict=True):
        assert row.subject == fold.subject and row.base == fold.chosen
        assert (row.decoded.frames, row.decoded.correct) == (
            fold.decoded.frames,
            fold.decoded.correct,
        )
        assert (row.raw.frames, row.raw.correct) == (fold.raw.frames, fold.raw.correct)


def test_every_lag_scores_each_subject_once_on_frames_that_have_a_confirming_frame(study):
    for lag in LAGS:
        folds = study.folds[lag]
        assert [f.subject for f in folds] == ['S1', 'S2', 'S3']
        for fold, causal in zip(folds, study.folds[0.0], strict=True):
            # the last lag seconds of each trial are confirmed by no frame (and may be
            # unannotated too)
            assert 0 < fold.decoded.frames <= causal.decoded.frames
            assert fold.raw.frames == fold.decoded.frames
            assert fold.chosen.lag_s == lag and fold.base == causal.base


def test_waiting_a_second_is_not_worse_than_the_causal_labels_on_these_recordings(study):
    # synthetic data: the confirmed stream pooled over the outer folds, against lag 0
    assert study.pooled(1.0).accuracy >= study.pooled(0.0).accuracy - 1.0


def test_a_written_models_setting_is_chosen_at_its_lag(study):
    assert study.model_lag == 1.0
    assert study.model_setting is not None and study.model_setting.lag_s == 1.0


def test_a_written_models_lag_joins_the_table_so_its_nested_figure_exists(three_subjects, nested):
    base = nested.folds[0].chosen
    study = confirmed_study(
        three_subjects,
        nested,
        grid=GRID,
        lags=(0.5,),
        settings=EVERY_8TH,
        model_base=base,
        model_lag=1.0,
    )
    assert study.lags == (0.0, 0.5, 1.0)
    assert study.pooled(1.0).frames > 0 and study.model_setting.lag_s == 1.0
    assert table_lags((2.0, 0.0, 0.5), None) == (0.5, 2.0)


def test_a_blend_that_cost_one_inner_subject_frame_accuracy_is_not_chosen():
    def tally(correct: int) -> StreamTally:
        return StreamTally(100, correct, [90.0], [80.0], [0.5])

    sides = {
        'S1': {('causal', 0.0): tally(80), ('lagged', 0.0): tally(80), ('lagged', 1.0): tally(99)},
        'S2': {('causal', 0.0): tally(80), ('lagged', 0.0): tally(80), ('lagged', 1.0): tally(79)},
    }
    assert choose_confirmed(sides, 1.0) == ConfirmedSetting(1.0, 'causal', 0.0)
    sides['S2']['lagged', 1.0] = tally(81)
    assert choose_confirmed(sides, 1.0) == ConfirmedSetting(1.0, 'lagged', 1.0)


def test_an_end_event_is_issued_when_the_next_segments_first_frame_is_published():
    stamps = np.arange(10.0)
    truth = np.array([0] * 5 + [1] * 5)
    predicted = np.array([0] * 6 + [1] * 4)  # the change seen one frame late
    published = stamps + 2.0  # each frame published 2 s after its stamp
    segments = [Segment('S1', 0.0, 4.5, True, 0, 0), Segment('S2', 4.5, 9.0, True, 0, 1)]
    tally = StreamTally.of_stream(
        truth, predicted, stamps=stamps, published=published, segments=segments
    )
    # the first segment (0..5) ends at 4.5 and is followed at frame 6, published at 8
    assert tally.delays[0] == pytest.approx(8.0 - 4.5)
    assert tally.accuracy == 90.0 and tally.f1s == [100.0]


def test_the_report_states_each_lag_pooled_and_per_subject_and_the_models_choice(study):
    text = '\n'.join(confirmed_lines(study))
    for lag in ('| 0 |', '| 0.5 |', '| 1 |'):
        assert lag in text
    assert 'The model confirms 1 s back' in text
    assert 'Decoded below raw on:' in text
    assert 'Chosen on the reporting folds instead' in text
    # every choice pooled over the outer folds, each outer frame once
    for lag in LAGS:
        frames = {t.frames for t in study.per_choice[lag].values()}
        assert frames == {study.pooled(lag).frames}
