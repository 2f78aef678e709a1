# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""MiniRocket: the convolutional features of resampled segments, and their classifier."""

import numpy as np
import pytest

from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.model import load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.replay import replay
from desk_ros.study import classifiers
from desk_ros.study.classifiers import make_classifier
from desk_ros.study.dataset import build
from desk_ros.study.experiments import leave_one_subject_out, run_folds
from desk_ros.study.grids import DEFAULT_SEQUENCE, NESTED_GRID
from desk_ros.study.minirocket import KERNELS, MiniRocket, _convolve, _taps
from desk_ros.study.model_export import ModelParts, write_model
from desk_ros.study.selection import scored_times


def test_the_84_kernels_weigh_six_positions_minus_one_and_three_two():
    assert len(KERNELS) == 84 and len({tuple(k) for k in KERNELS}) == 84
    rng = np.random.default_rng(0)
    series = rng.normal(size=(2, 3, 30))
    dilation, kernel, channels = 2, KERNELS[17], np.array([0, 2])
    got = _convolve(_taps(series, dilation), kernel, channels)
    weights = np.full(9, -1.0)
    weights[kernel] = 2.0
    padded = np.pad(series[:, channels].sum(axis=1), ((0, 0), (8, 8)))
    expected = np.array(
        [[weights @ row[t : t + 17 : dilation] for t in range(30)] for row in padded]
    )
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_features_are_proportions_fixed_by_the_seed():
    rng = np.random.default_rng(1)
    rows = rng.normal(size=(40, 40 * 14))  # 40 frames of 14 channels, frame by frame
    a = MiniRocket(14, seed=3).fit(rows).transform(rows)
    b = MiniRocket(14, seed=3).fit(rows).transform(rows)
    c = MiniRocket(14, seed=4).fit(rows).transform(rows)
    assert 9_000 <= a.shape[1] <= 10_000 and a.shape[0] == 40
    assert a.min() >= 0.0 and a.max() <= 1.0
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_row_that_is_not_whole_frames_is_refused_with_its_shape():
    with pytest.raises(ValueError, match=r'14 channels, got shape \(3, 50\)'):
        MiniRocket(14).fit(np.zeros((3, 50)))


@pytest.fixture(scope='module')
def segments_of_s2_apart(yumi):
    """Return the real YuMi's segment rows: the other subjects' (to train on), and S2's."""
    trials = yumi.trials
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration(trials)))
    held = data.subjects == 'S2'
    return data.subset(~held), data.subset(held)


def test_minirocket_recognises_segments_of_an_unseen_yumi_operator(segments_of_s2_apart):
    train, test = segments_of_s2_apart
    model = make_classifier('minirocket').fit(train.features, train.labels)
    proba = model.predict_proba(test.features)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    # the probabilities rank the classes as the ridge scores do
    np.testing.assert_array_equal(
        model.classes_[proba.argmax(axis=1)], model.predict(test.features)
    )
    # measured 0.975 on S2 (0.929 pooled over five held-out subjects, docs/results.md)
    assert np.mean(model.predict(test.features) == test.labels) >= 0.93


def test_minirocket_beyond_its_row_cap_trains_on_that_many_random_rows_fixed_by_the_seed(
    segments_of_s2_apart, monkeypatch
):
    # its leave-one-out ridge costs the rows squared (docs/benchmark.md); the real cap, 4000, is
    # above the real YuMi's 652 segments, so a smaller one here shows the rule
    assert classifiers.MAX_TRAIN_ROWS['minirocket'] == 4000
    monkeypatch.setitem(classifiers.MAX_TRAIN_ROWS, 'minirocket', 300)
    train, test = segments_of_s2_apart
    model, n_train = classifiers.fit('minirocket', train, seed=0, n_jobs=1)
    again, _ = classifiers.fit('minirocket', train, seed=0, n_jobs=1)
    assert n_train == 300 < len(train)
    np.testing.assert_array_equal(model.predict(test.features), again.predict(test.features))
    # measured 0.983 on S2 (seeds 1 and 2: 0.950, 0.942; on all 531 rows 0.95 to 0.98)
    assert np.mean(model.predict(test.features) == test.labels) >= 0.9


def test_sequence_only_classifiers_are_scored_by_the_study_protocols(yumi):
    trials = [t for t in yumi.trials if t.subject in ('S2', 'S3')]
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration(trials)))
    results = run_folds(leave_one_subject_out(data, 'sequence', classifier='minirocket'))
    assert [str(r.fold) for r in results] == ['S2', 'S3']
    assert all(r.accuracy > 0.8 for r in results)


@pytest.fixture(scope='module')
def online_model(yumi, tmp_path_factory):
    """MiniRocket on S3's raw 8 s windows (every 8th frame), written as a runtime model."""
    train = [t for t in yumi.trials if t.subject == 'S3']
    spec = FeatureSpec(**NESTED_GRID.features['raw 8 s'], **domain_calibration(train))
    rows = build(train, 'online', spec, stride=8)
    estimator = make_classifier('minirocket').fit(rows.features, rows.labels)
    path = tmp_path_factory.mktemp('minirocket') / 'minirocket.json'
    write_model(
        path,
        ModelParts(
            estimator=estimator,
            classifier='minirocket',
            spec=spec,
            reference_arm='left',
            envelope=input_envelope(train, spec),
            provenance={'data_source': 'S3 of the real YuMi files, every 8th frame'},
            classes=rows.classes,
        ),
        check_rows=rows.features,
    )
    return path, estimator, spec


def test_the_onnx_graph_answers_as_minirocket_on_an_unseen_operators_windows(yumi, online_model):
    path, estimator, spec = online_model
    trial = next(t for t in yumi.trials if t.subject == 'S2')
    # from 3 s on, as nested selection scores: the 8 s window's start holds the first sample, a
    # constant stretch whose outputs equal training outputs exactly (the ties the margin settles)
    windows = causal_features(trial.arms, scored_times(trial, 3.0), spec)
    graph = load_model(path).predict_proba(windows)
    expected = estimator.predict_proba(windows)
    assert len(windows) > 1000
    assert np.mean(graph.argmax(axis=1) == expected.argmax(axis=1)) >= 0.999
    assert np.abs(graph - expected).max() <= 1e-2


def test_a_still_window_gives_the_same_features_in_float32_as_in_float64():
    rng = np.random.default_rng(2)
    moving = rng.normal(size=(30, 40, 14))
    still = np.repeat(moving[:, :1], 40, axis=1)  # every frame the first: outputs repeat exactly
    rows = np.concatenate([moving, still]).reshape(60, -1)
    rocket = MiniRocket(14, seed=0).fit(rows)
    np.testing.assert_array_equal(
        rocket.transform(rows.astype(np.float32).astype(np.float64)), rocket.transform(rows)
    )


def test_the_recognizer_runs_a_minirocket_model_on_a_real_trial_as_offline(
    yumi, online_model, tmp_path
):
    path, estimator, spec = online_model
    trial = next(t for t in yumi.trials if t.subject == 'S2')
    write_bag(trial, tmp_path / 'bag')
    result = replay(read_bag(tmp_path / 'bag'), OnlineRecognizer(load_model(path)))
    offline = estimator.predict_proba(causal_features(trial.arms, result.stamps, spec))
    assert len(result.stamps) > 1000
    assert np.mean(result.raw_labels == estimator.classes_[offline.argmax(axis=1)]) >= 0.99
