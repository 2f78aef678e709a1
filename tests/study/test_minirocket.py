# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""MiniRocket: the convolutional features of resampled segments, and their classifier."""

import numpy as np
import pytest

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.study.classifiers import make_classifier
from desk_ros.study.dataset import build
from desk_ros.study.experiments import leave_one_subject_out
from desk_ros.study.minirocket import KERNELS, MiniRocket, _convolve, _taps
from desk_ros.train import DEFAULT_SEQUENCE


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


def test_minirocket_recognises_segments_of_an_unseen_yumi_operator(yumi):
    trials = yumi.trials
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration(trials)))
    held = data.subjects == 'S2'
    train, test = data.subset(~held), data.subset(held)
    model = make_classifier('minirocket').fit(train.features, train.labels)
    proba = model.predict_proba(test.features)
    np.testing.assert_allclose(proba.sum(axis=1), 1.0)
    # the probabilities rank the classes as the ridge scores do
    np.testing.assert_array_equal(
        model.classes_[proba.argmax(axis=1)], model.predict(test.features)
    )
    # measured 0.975 on S2 (0.929 pooled over five held-out subjects, README)
    assert np.mean(model.predict(test.features) == test.labels) >= 0.93


def test_sequence_only_classifiers_are_scored_by_the_study_protocols(yumi):
    trials = [t for t in yumi.trials if t.subject in ('S2', 'S3')]
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration(trials)))
    results = leave_one_subject_out(data, 'sequence', 'minirocket')
    assert [str(r.fold) for r in results] == ['S2', 'S3']
    assert all(r.accuracy > 0.8 for r in results)
