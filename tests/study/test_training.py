# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A smaller run of the study's experiments on the real YuMi files, with floors."""

import argparse
from dataclasses import replace
from pathlib import Path
import shutil
import subprocess
import sys

from ament_index_python.packages import get_package_prefix
from conftest import TEAM_RUN
import numpy as np
import pytest

from desk_ros.core.decoder import held_out_task_models
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import load_model
from desk_ros.io import synthetic
from desk_ros.io.readers import load_folder
from desk_ros.study.config import TrainConfig
from desk_ros.study.dataset import build, fingerprint
from desk_ros.study.experiments import (
    leave_one_subject_out,
    random_splits,
    run_folds,
    shared_segments,
    summarise,
    transfer_sweep,
)
from desk_ros.study.grids import DEFAULT_SEQUENCE, nested_grid
from desk_ros.study.names import DEFAULT_ONLINE
from desk_ros.study.report import transfer_verdicts
from desk_ros.study.run import train
from desk_ros.train import main
from desk_ros.train_options import DEFAULTS, extra_windows, parse_args


@pytest.fixture(scope='module')
def real(yumi):
    trials = yumi.trials
    return trials, domain_calibration(trials)


def test_sequence_wise_accuracy_on_real_yumi_clears_the_floors(real):
    trials, calibration = real
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **calibration))
    assert len(data) == 652
    jobs = random_splits(data, 'sequence', 'extra_trees', repeats=2)
    jobs += leave_one_subject_out(
        data,
        'sequence',
        classifier='extra_trees',
        task_models=held_out_task_models(trials),
    )
    results = run_folds(jobs)
    table = summarise(results)
    assert table[('sequence', 'extra_trees', 'random')]['mean'] >= 0.95
    assert table[('sequence', 'extra_trees', 'loso')]['pooled'] >= 0.93  # measured 0.951
    # measured 0.982
    assert table[('sequence', 'extra_trees', 'loso, order-decoded')]['pooled'] >= 0.96
    # the held-out subject's rows never appear in training
    assert all(r.n_train + r.n_test == 652 for r in results if r.scheme.startswith('loso'))


def test_rows_built_side_by_side_are_the_rows_built_in_turn(real):
    trials, calibration = real
    spec = FeatureSpec(**DEFAULT_ONLINE, **calibration)
    rows = build(trials[:6], 'online', spec, stride=8)
    side_by_side = build(trials[:6], 'online', spec, stride=8, jobs=2)
    np.testing.assert_array_equal(side_by_side.features, rows.features)
    np.testing.assert_array_equal(side_by_side.trials, rows.trials)


def test_online_accuracy_on_unseen_subjects_clears_the_floor(real):
    trials, calibration = real
    spec = FeatureSpec(**DEFAULT_ONLINE, **calibration)
    data = build(trials, 'online', spec, stride=4)
    results = run_folds(leave_one_subject_out(data, 'online', classifier='extra_trees'))
    # measured 0.830 (3 s + 8 s + 0.5 s windows)
    assert summarise(results)[('online', 'extra_trees', 'loso')]['pooled'] >= 0.80
    # another seed is another forest (train --seed N says how far chance moves the figure)
    reseeded = run_folds(leave_one_subject_out(data, 'online', classifier='extra_trees', seed=1))
    assert [r.accuracy for r in reseeded] != [r.accuracy for r in results]


def test_train_writes_report_figures_and_a_loadable_model_on_synthetic_data(tmp_path, capsys):
    out = tmp_path / 'report'
    assert (
        main(
            [
                '--out',
                str(out),
                '--classifiers',
                'extra_trees',
                'mlp',
                '--repeats',
                '2',
                '--protocols',
                'sequence',
                'online',
                'transfer',
                '--model',
                str(out / 'm.json'),
                '--synthetic-subjects',
                '3',
                '--synthetic-trials',
                '2',
            ]
        )
        == 0
    )
    report = (out / 'report.md').read_text()
    assert 'SYNTHETIC data' in report
    assert 'Domain transfer' in report and (out / 'transfer_sweep.png').stat().st_size > 1000
    assert list(out.glob('confusion_*_loso.png'))
    rows = (out / 'results.csv').read_text().splitlines()
    assert rows[0].startswith('protocol,classifier,scheme')
    assert any(',transfer,' in row for row in rows) and any(
        ',"transfer, shared calibration",' in row for row in rows
    )
    assert '| online, extra_trees, transfer, shared calibration | ' in report
    model = load_model(out / 'm.json', row_kind='online')
    assert 'SYNTHETIC' in model.manifest.provenance['data_source']
    assert 'experiments [' in capsys.readouterr().err


def test_train_returns_what_it_ran_and_counts_progress_by_its_stages(tmp_path, capsys):
    config = TrainConfig(
        out=tmp_path / 'report',
        classifiers=('extra_trees',),
        protocols=('sequence', 'online', 'nested'),
        repeats=2,
        synthetic_subjects=2,
        synthetic_trials=2,
    )
    result = train(config)
    err = capsys.readouterr().err
    # nested needs three subjects: left out, and said so
    assert result.config.protocols == ('sequence', 'online')
    assert 'nested needs three subjects' in err
    assert result.config.data == tmp_path / 'report' / 'data' / 'yumi'
    assert result.findings.nested is None and result.findings.segments is None
    assert result.model is None
    # sequence: 2 random splits, 2 held-out subjects scored raw and order-decoded; online: 2
    assert [(r.row_kind, r.scheme, str(r.fold)) for r in result.findings.folds] == [
        ('sequence', 'random', '0'),
        ('sequence', 'random', '1'),
        ('sequence', 'loso', 'S1'),
        ('sequence', 'loso, order-decoded', 'S1'),
        ('sequence', 'loso', 'S2'),
        ('sequence', 'loso, order-decoded', 'S2'),
        ('online', 'loso', 'S1'),
        ('online', 'loso', 'S2'),
    ]
    assert len((result.report.parent / 'results.csv').read_text().splitlines()) == 1 + 8
    progress = [line for line in err.splitlines() if 'experiments [' in line]
    # one step per split or held-out subject, and the total is what ran; without a terminal a
    # line as each stage starts (and every few seconds), and one at the end
    assert progress[0].startswith('experiments [  1/6]') and ' sequence ' in progress[0]
    assert any(' online ' in line for line in progress) and '[  6/6]' in progress[-1]


def series_classifier_config(out) -> TrainConfig:
    """Return a small run asking a series classifier for frame rows, which it cannot score."""
    return TrainConfig(
        out=out,
        classifiers=('minirocket',),
        protocols=('sequence', 'frame'),
        repeats=1,
        synthetic_subjects=2,
        synthetic_trials=2,
    )


def test_a_series_classifier_is_left_out_of_the_study_frame_rows_and_says_so(tmp_path, capsys):
    config = series_classifier_config(tmp_path / 'report')
    result = train(config)
    assert {r.row_kind for r in result.findings.folds} == {'sequence'}
    assert 'train: minirocket scored sequence-wise only, not frame' in capsys.readouterr().err
    assert 'minirocket scored sequence-wise only' in result.report.read_text()


def test_a_command_that_runs_training_is_told_what_the_run_could_not_do(tmp_path, capsys):
    """``pipeline`` names itself: its training notes do not read as a ``train`` run's."""
    config = series_classifier_config(tmp_path / 'report')
    told = []
    train(config, tell=told.append)
    assert any(note.startswith('minirocket scored sequence-wise only') for note in told)
    assert 'train:' not in capsys.readouterr().err


def test_the_command_line_is_a_train_config():
    assert parse_args([]) == replace(DEFAULTS, command='train ')
    config = parse_args(['--protocols', 'online', '--model-holdout', 'S2', '--extra-windows', ''])
    assert config.protocols == ('online',) and config.model_holdout == ('S2',)
    assert config.extra_windows == () and config.command == (
        "train --protocols online --model-holdout S2 --extra-windows ''"
    )


def test_a_runs_settings_are_plain_data_and_train_help_loads_no_learning_library(tmp_path):
    """Python -X importtime of ``train --help`` before this: joblib, scipy and scikit-learn."""
    code = (
        'import sys\n'
        'from desk_ros.train_options import parse_args\n'
        "parse_args(['--protocols', 'online', '--jobs', '2'])\n"
        'from desk_ros.train import main\n'
        'try:\n'
        "    main(['--help'])\n"
        'except SystemExit:\n'
        '    pass\n'
        "libraries = ('sklearn', 'joblib', 'scipy', 'onnx', 'onnxruntime', 'skl2onnx')\n"
        'print(sorted(set(libraries) & {name.split(".")[0] for name in sys.modules}))\n'
    )
    run = subprocess.run(
        [sys.executable, '-c', code], capture_output=True, text=True, cwd=tmp_path, check=True
    )
    assert run.stdout.strip().splitlines()[-1] == '[]'


def test_nested_families_choose_the_grid_and_a_series_family_takes_the_raw_window():
    assert nested_grid(DEFAULTS).families == ('extra_trees', 'lightgbm')
    grid = nested_grid(parse_args(['--nested-families', 'extra_trees', 'minirocket']))
    assert [c.name for c in grid.candidates()][-1] == 'minirocket, raw 8 s'
    assert grid.lead_seconds() == 3.0 and grid.deployable == ('extra_trees',)


def test_installed_executables_are_where_ros2_run_looks():
    prefix = Path(get_package_prefix('desk_ros'))
    # make test runs the installed package; colcon test imports the source tree beside it
    if TEAM_RUN:
        assert Path(sys.modules['desk_ros'].__file__).resolve().is_relative_to(prefix.resolve())
    for exe in ('train', 'generate', 'convert', 'recognizer', 'evaluate', 'pipeline'):
        assert (prefix / 'lib/desk_ros' / exe).is_file()
    help_text = subprocess.run(
        [str(prefix / 'lib/desk_ros/train'), '--help'], capture_output=True, text=True
    )
    assert help_text.returncode == 0 and '--data' in help_text.stdout


def test_the_transfer_sweep_holds_each_target_subject_out_beside_the_target_alone(real, tmp_path):
    trials, calibration = real
    synthetic.generate(tmp_path, 'yumi', subjects=2, trials=2, seed=5)
    source = [t for t in load_folder(tmp_path).trials if t.segments]
    spec = FeatureSpec(**DEFAULT_SEQUENCE, **calibration)
    sweep = {'row_kind': 'sequence', 'classifier': 'extra_trees', 'spec': spec}
    sweep.update(shares=(0.0, 1.0), seeds=(0, 1), calibrations=('per-domain', 'shared'))
    results = run_folds(transfer_sweep(source, trials, **sweep))
    subjects = ['S2', 'S3', 'S4', 'S5', 'S6']
    assert {(r.fold.held_out, r.fold.seed, r.fold.share, r.scheme) for r in results} == {
        (s, seed, share, scheme)
        for s in subjects
        for seed in (0, 1)
        for share, schemes in (
            (0.0, ('transfer', 'transfer, shared calibration')),
            (1.0, ('transfer', 'transfer, shared calibration', 'target only')),
        )
        for scheme in schemes
    }
    source_segments = sum(len(t.segments) for t in source)
    for r in results:
        held_out = sum(len(t.segments) for t in trials if t.subject == r.fold.held_out)
        pool = 652 - held_out if r.fold.share == 1 else 0
        assert r.n_test == held_out
        assert r.n_train == pool + (source_segments if r.scheme != 'target only' else 0)
    everything = [r for r in results if r.fold.share == 1 and r.scheme == 'transfer']
    assert np.mean([r.accuracy for r in everything]) >= 0.85  # measured 0.92
    with pytest.raises(ValueError, match='unknown calibration'):
        transfer_sweep(source, trials, **{**sweep, 'calibrations': ('none',)})


def test_the_transfer_verdict_compares_the_source_with_the_target_alone_share_by_share():
    curves = {
        ('online', 'et', 'transfer'): [
            (0.0, 0.2, 0),
            (0.1, 0.5, 0),
            (0.25, 0.6, 0),
            (1.0, 0.8, 0),
        ],
        ('online', 'et', 'target only'): [(0.1, 0.4, 0), (0.25, 0.65, 0), (1.0, 0.9, 0)],
        ('sequence', 'et', 'transfer'): [(0.1, 0.5, 0)],
        ('sequence', 'et', 'target only'): [(0.1, 0.4, 0)],
    }
    assert transfer_verdicts(curves) == [
        '- online, et: the source domain helps at some shares, not at others, up to 0.25 '
        'against the target alone (0.1: +10.0, 0.25: -5.0 points)',
        '- sequence, et: the source domain helps at every share up to 0.25 against the target '
        'alone (0.1: +10.0 points)',
    ]


def test_a_share_of_the_target_is_whole_segments_for_that_share_of_its_seconds(real):
    trials, _ = real
    pool = [t for t in trials if t.subject != 'S2']
    seconds = sum(s.end - s.start for t in pool for s in t.segments)
    picks = {}
    for seed in (0, 1):
        kept = shared_segments(pool, 0.1, seed)
        ordered = [s for t in kept for s in t.segments]
        share = sum(s.end - s.start for s in ordered) / seconds
        assert 0.1 <= share < 0.1 + max(s.end - s.start for s in ordered) / seconds
        assert all(
            len(k.arms['left']) == len(t.arms['left']) for k, t in zip(kept, pool, strict=True)
        )
        picks[seed] = {(k.name, s.start) for k in kept for s in k.segments}
    assert picks[0] != picks[1]
    assert sum(len(t.segments) for t in shared_segments(pool, 0.0, 0)) == 0
    assert sum(len(t.segments) for t in shared_segments(pool, 1.0, 0)) == sum(
        len(t.segments) for t in pool
    )


def test_extra_windows_are_given_as_seconds_and_coefficients_pairs():
    assert extra_windows('8:4, 0.5:2') == ((8.0, 4), (0.5, 2))
    assert extra_windows('') == ()
    with pytest.raises(argparse.ArgumentTypeError, match='SECONDS:COEFFICIENTS'):
        extra_windows('8')


def test_train_refuses_to_write_a_model_as_anything_but_a_json_manifest(tmp_path, capsys):
    with pytest.raises(SystemExit) as refused:
        main(['--out', str(tmp_path), '--model', str(tmp_path / 'm.joblib')])
    assert refused.value.code == 2 and 'a .json file' in capsys.readouterr().err


def test_nested_selection_heads_the_report_and_chooses_the_written_models_setting(
    tmp_path, recwarn
):
    out = tmp_path / 'report'
    args = ['--out', str(out), '--protocols', 'nested', 'confirmed', 'segments']
    args += ['--model', str(out / 'm.json'), '--confirmed-lags', '1']
    args += ['--synthetic-subjects', '3', '--synthetic-trials', '2', '--jobs', '2']
    assert main(args) == 0
    # every parallel stage takes all its jobs' results, also a stage with none (no fold
    # protocol here): joblib has no unfinished work to warn of
    assert [str(w.message) for w in recwarn if w.category is UserWarning] == []
    report = (out / 'report.md').read_text()
    opening = report.split('## Reader report')[0]  # what a reader sees first
    assert '## Headline' in opening and 'nested leave-one-subject-out' in opening
    assert f'model written: `{out / "m.json"}`' in opening
    assert 'angle_centres' not in report  # calibration floats belong in the manifest
    assert '## Nested selection: what a new operator gets (headline)' in report
    assert all(f'\n| S{i} | ' in report for i in (1, 2, 3)) and '| **pooled** |' in report
    assert 'Chosen on the reporting folds instead' in report
    manifest = load_model(out / 'm.json', row_kind='online').manifest
    setting = manifest.metrics['setting']
    assert f'blend={manifest.task_model.blend:g}' in setting
    assert f'w={manifest.task_model.weight:g}' in setting
    assert setting.startswith(manifest.classifier + ', ')
    assert (
        'every setting chosen inside the training subjects'
        in (manifest.metrics['online nested loso, every frame'])
    )
    # the confirmed labels: chosen on the same outer folds, the model confirms at 1 s
    assert '## Confirmed labels: accuracy against waiting (nested)' in report
    table = report.split('## Confirmed labels')[1]
    assert '\n| 0 | ' in table and '\n| 1 | ' in table
    confirmed = manifest.confirmed.setting
    assert confirmed.lag_s == 1.0 and confirmed.describe() in manifest.metrics['confirmed setting']
    model = load_model(out / 'm.json', row_kind='online')
    assert (model.lagged is not None) == (confirmed.source == 'lagged')
    # the segment study scores the same outer folds; the model carries what it chose
    assert '## Segment events and their outcome, on unseen operators' in report
    assert all(f'\n| S{i} | ' in report.split('## Segment events')[1] for i in (1, 2, 3))
    assert '| gated |' in report and '| all |' in report
    assert len(manifest.gate_thresholds) == 7
    assert all(0.0 <= t <= 1.0 for t in manifest.gate_thresholds)
    outcome = manifest.outcome_model
    assert outcome.segments > 50 and outcome.failures > 0 and 0.0 <= outcome.threshold <= 1.0


def test_the_segment_study_needs_nested_selection_in_the_same_run(tmp_path, capsys):
    out = tmp_path / 'report'
    args = ['--out', str(out), '--protocols', 'online', 'segments', '--classifiers', 'rf']
    args += ['--synthetic-subjects', '2', '--synthetic-trials', '1']
    assert main(args) == 0
    assert 'segments needs the nested protocol in the same run' in capsys.readouterr().err
    assert '## Segment events' not in (out / 'report.md').read_text()


@pytest.mark.parametrize(
    ('holdout', 'reason'),
    [
        (['S9'], 'no trials of S9 in'),
        (['S1', 'S2'], 'a model chosen by nested selection can leave out one subject, not 2'),
    ],
)
def test_a_model_holdout_the_run_cannot_honour_is_refused_before_any_experiment(
    tmp_path, capsys, holdout, reason
):
    out = tmp_path / 'report'
    args = ['--out', str(out), '--protocols', 'nested', '--model', str(out / 'm.json')]
    args += ['--model-holdout', *holdout, '--synthetic-subjects', '3', '--synthetic-trials', '1']
    assert main(args) == 2
    err = capsys.readouterr().err
    assert f'--model-holdout: {reason}' in err and 'experiments [' not in err
    assert not (out / 'report.md').exists()


def test_the_data_fingerprint_hashes_the_files_read_not_the_floats_computed(tmp_path):
    synthetic.generate(tmp_path / 'a', 'yumi', subjects=1, trials=2, seed=7)
    shutil.copytree(tmp_path / 'a', tmp_path / 'b')
    first, again = load_folder(tmp_path / 'a').trials, load_folder(tmp_path / 'b').trials
    assert fingerprint(first) == fingerprint(again)  # the same bytes elsewhere
    left = first[0].arms['left']
    moved = replace(left, frame=left.frame + np.spacing(left.frame))  # the last digit moved
    nudged = [replace(first[0], arms={**first[0].arms, 'left': moved}), *first[1:]]
    assert fingerprint(nudged) == fingerprint(again)  # another CPU's arithmetic: the same data
    path = next((tmp_path / 'b').rglob('*_yumi_left.txt'))
    path.write_text(path.read_text().replace('0', '1', 1))
    assert fingerprint(load_folder(tmp_path / 'b').trials) != fingerprint(first)
