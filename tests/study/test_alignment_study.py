# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Training labels aligned to the gripper against as annotated, on the real YuMi trials."""

from pathlib import Path

import numpy as np
import pytest

from desk_ros.annotate import main as annotate
from desk_ros.core.alignment import learn_markers, trial_estimates
from desk_ros.io.bag import write_bag
from desk_ros.study.alignment_study import (
    NESTED_SCHEMES,
    SCHEMES,
    aligned_trials,
    alignment_folds,
)
from desk_ros.study.config import TrainConfig
from desk_ros.study.run import train


@pytest.fixture(scope='module')
def aligned_run(desk_root, tmp_path_factory):
    """One real run: the online protocol and the alignment study, extra trees."""
    out = tmp_path_factory.mktemp('aligned')
    config = TrainConfig(
        data=desk_root / 'yumi',
        out=out,
        classifiers=('extra_trees',),
        protocols=('online', 'alignment'),
        jobs=2,
    )
    return train(config, tell=lambda note: None)


def test_the_baseline_scheme_is_the_online_protocols_own_fold_for_fold(aligned_run):
    folds = aligned_run.findings.folds
    online = {str(r.fold): r for r in folds if r.scheme == 'loso'}
    as_annotated = SCHEMES['as annotated', 'as annotated']
    baseline = {str(r.fold): r for r in folds if r.scheme == as_annotated}
    assert sorted(online) == sorted(baseline) == ['S2', 'S3', 'S4', 'S5', 'S6']
    for subject, result in online.items():
        np.testing.assert_array_equal(baseline[subject].y_pred, result.y_pred)


def test_every_operator_is_scored_in_all_four_schemes_and_the_report_shows_them(aligned_run):
    schemes = {(str(r.fold), r.scheme) for r in aligned_run.findings.folds}
    for subject in ('S2', 'S3', 'S4', 'S5', 'S6'):
        assert all((subject, scheme) in schemes for scheme in SCHEMES.values())
    report = aligned_run.report.read_text(encoding='utf-8')
    assert '## Training labels aligned to the gripper (alignment)' in report
    table = report[report.index('## Training labels aligned') :]
    assert '| S6 | -1.' in table and '| pooled |' in table
    first_table = report[report.index('| classifier |') :].split('\n\n')[0]
    assert 'aligned' not in first_table  # the study's own table keeps to its protocols


def test_nested_chooses_the_training_labels_inside_and_scores_the_choice_outside(aligned_run):
    study = aligned_run.findings.alignment
    assert study.nested_classifier == 'extra_trees'
    folds = aligned_run.findings.folds
    for subject, chosen in study.chosen.items():
        inside = {t: study.inner[subject, t] for t in ('as annotated', 'aligned')}
        assert chosen == (
            'aligned' if inside['aligned'] > inside['as annotated'] else 'as annotated'
        )
        for scored in ('as annotated', 'aligned'):
            (nested,) = [
                r for r in folds if str(r.fold) == subject and r.scheme == NESTED_SCHEMES[scored]
            ]
            (picked,) = [
                r for r in folds if str(r.fold) == subject and r.scheme == SCHEMES[chosen, scored]
            ]
            np.testing.assert_array_equal(nested.y_pred, picked.y_pred)


def test_each_folds_markers_are_learned_without_the_held_out_operator(yumi):
    trials = [t for t in yumi.trials if t.segments]
    for fold in alignment_folds(trials):
        others = [t for t in trials if t.subject != fold.subject]
        assert fold.markers == learn_markers(others)
        assert list(fold.offsets) == trial_estimates(trials, fold.markers)
    for inner in alignment_folds(trials, outside='S6'):
        others = [t for t in trials if t.subject not in (inner.subject, 'S6')]
        assert inner.subject != 'S6' and inner.markers == learn_markers(others)


def test_an_aligned_trial_moves_by_its_own_offset_and_keeps_its_kinematics(yumi):
    trials = [t for t in yumi.trials if t.subject == 'S6']
    (fold,) = [f for f in alignment_folds(yumi.trials) if f.subject == 'S6']
    moved = aligned_trials(trials, fold.offsets)
    found = {e.name: e.offset for e in fold.offsets}  # every trial's, S6's among them
    for before, after in zip(trials, moved, strict=True):
        assert after.arms is before.arms
        # stamps are epoch seconds (1.5e9): approx's relative 1e-6 would pass 1,500 s off
        moved_by = after.segments[3].end - before.segments[3].end
        assert moved_by == pytest.approx(found[before.name], abs=1e-5)


def _bags_with_a_late_trial(yumi, folder: Path) -> Path:
    """Write S3's and S4's trials as bags under ``folder``, S4_T3's annotations 1.6 s late."""
    bags = folder / 'bags'
    for trial in (t for t in yumi.trials if t.subject in ('S3', 'S4')):
        write_bag(trial, bags / trial.subject / f'{trial.subject}_{trial.trial}')
    late = bags / 'S4' / 'S4_T3'
    assert annotate(['shift', str(late), str(folder / 'S4_T3'), '--by', '1.6']) == 0
    for part in late.iterdir():
        part.unlink()
    late.rmdir()
    (folder / 'S4_T3').rename(late)
    return bags


def test_train_warns_of_a_trial_a_second_off_its_operator_naming_it(yumi, tmp_path):
    bags = _bags_with_a_late_trial(yumi, tmp_path)
    told = []
    config = TrainConfig(
        data=bags, out=tmp_path / 'run', classifiers=('extra_trees',), protocols=('online',)
    )
    train(config, tell=told.append)
    (warning,) = [note for note in told if note.startswith('warning:')]
    assert 'desk/S4_T3: its annotations sit -2.' in warning  # its operator's about -0.6
    assert 'probably a mis-synced recording' in warning and f'annotate check {bags}' in warning


def test_train_warns_of_a_mis_synced_trial_of_the_transfer_source_too(yumi, tmp_path):
    bags = _bags_with_a_late_trial(yumi, tmp_path)
    told = []
    config = TrainConfig(
        data=bags,
        sim=bags,
        out=tmp_path / 'run',
        classifiers=('extra_trees',),
        model_classifier='extra_trees',
        protocols=('transfer',),
    )
    train(config, tell=told.append)
    warnings = [note for note in told if note.startswith('warning:')]
    (target,) = [note for note in warnings if 'transfer source' not in note]
    (source,) = [note for note in warnings if note.startswith('warning: transfer source: ')]
    assert source == target.replace('warning: ', 'warning: transfer source: ', 1)
    assert 'desk/S4_T3: its annotations sit -2.' in source and f'annotate check {bags}' in source


def test_one_operator_cannot_hold_one_out_and_the_run_says_so(desk_root, tmp_path):
    told = []
    config = TrainConfig(
        data=desk_root / 'taurus',
        out=tmp_path,
        classifiers=('extra_trees',),
        protocols=('sequence', 'alignment'),
        repeats=1,
        folds='subject',
    )
    result = train(config, tell=told.append)
    assert any('alignment needs two subjects' in note for note in told)
    assert result.findings.alignment is None
