# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Confirmed labels: each frame once, ``lag`` seconds late, smoothed by what followed it."""

import numpy as np
import pytest

from desk_ros.core.confirmed import FixedLagSmoother, confirmed_frames
from desk_ros.core.decoder import TaskDecoder, TaskModel

pytestmark = pytest.mark.runtime

MODEL = TaskModel(
    transitions=np.array([[0.1, 0.8, 0.1], [0.1, 0.1, 0.8], [0.6, 0.2, 0.2]]),
    mean_duration=np.array([1.0, 2.0, 0.7]),
    stages=np.array([1, 2, 3]),
    occupancy=np.array([0.3, 0.5, 0.2]),
    weight=0.8,
)


def frames(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Irregular stamps (about 8 Hz) and noisy class probabilities."""
    rng = np.random.default_rng(seed)
    stamps = np.cumsum(rng.uniform(0.08, 0.16, n))
    probabilities = rng.dirichlet(np.ones(3) * 0.7, n)
    return stamps, probabilities


def transition_matrix(decoder: TaskDecoder, dt: float) -> np.ndarray:
    """Return the matrix of the decoder's ``predict``: column i is where sub-state i goes."""
    size = len(decoder.owner)
    columns = []
    for i in range(size):
        decoder.belief = np.eye(size)[i]
        columns.append(decoder.predict(dt))
    return np.stack(columns, axis=1)


def forward_backward(stamps, probabilities, upto: int) -> np.ndarray:
    """Sub-state posteriors of frames 0..upto given frames 0..upto, by explicit matrices."""
    decoder = TaskDecoder(MODEL)
    emissions = [decoder.likelihood(p)[0] for p in probabilities[: upto + 1]]
    alphas = [decoder.start * emissions[0]]
    alphas[0] /= alphas[0].sum()
    for k in range(1, upto + 1):
        a = transition_matrix(decoder, stamps[k] - stamps[k - 1]) @ alphas[-1] * emissions[k]
        alphas.append(a / a.sum())
    betas = [np.ones_like(alphas[0])]
    for k in range(upto, 0, -1):
        b = transition_matrix(decoder, stamps[k] - stamps[k - 1]).T @ (emissions[k] * betas[0])
        betas.insert(0, b / b.sum())
    posteriors = np.array(alphas) * np.array(betas)
    return posteriors / posteriors.sum(axis=1, keepdims=True)


def surgemes(posterior: np.ndarray) -> np.ndarray:
    return np.bincount(TaskDecoder(MODEL).owner, weights=posterior, minlength=3)


def test_each_frame_is_confirmed_once_in_order_by_the_first_frame_lag_seconds_after_it():
    stamps, probabilities = frames()
    smoother, confirmed = FixedLagSmoother(TaskDecoder(MODEL), 0.5), []
    for stamp, p in zip(stamps, probabilities, strict=True):
        confirmed += smoother.step(stamp, p)[1]
    assert [c.stamp for c in confirmed] == list(stamps[stamps <= stamps[-1] - 0.5])
    for c in confirmed:
        assert c.confirmed_at == stamps[np.argmax(stamps >= c.stamp + 0.5)]
    assert [c.stamp for c in confirmed + smoother.flush()] == list(stamps)


def test_a_confirmed_frame_is_the_forward_backward_posterior_given_the_frames_until_then():
    stamps, probabilities = frames()
    smoother = FixedLagSmoother(TaskDecoder(MODEL), 1.0)
    for n, (stamp, p) in enumerate(zip(stamps, probabilities, strict=True)):
        for c in smoother.step(stamp, p)[1]:
            k = int(np.flatnonzero(stamps == c.stamp)[0])
            expected = surgemes(forward_backward(stamps, probabilities, n)[k])
            np.testing.assert_allclose(c.probabilities, expected, rtol=1e-9, atol=1e-12)


def test_many_frames_waiting_are_confirmed_as_forward_backward_does():
    """About 80 frames pending at once (40 Hz, lag 2 s): the steps' rows move and grow."""
    rng = np.random.default_rng(3)
    stamps = np.cumsum(rng.uniform(0.02, 0.03, 400))
    probabilities = rng.dirichlet(np.ones(3) * 0.7, 400)
    smoother, checked = FixedLagSmoother(TaskDecoder(MODEL), 2.0), 0
    for n, (stamp, p) in enumerate(zip(stamps, probabilities, strict=True)):
        for c in smoother.step(stamp, p)[1]:
            k = int(np.flatnonzero(stamps == c.stamp)[0])
            if k % 10 == 0:
                expected = surgemes(forward_backward(stamps, probabilities, n)[k])
                np.testing.assert_allclose(c.probabilities, expected, rtol=1e-9, atol=1e-12)
                checked += 1
    assert len(smoother.pending) > 70 and checked >= 30


def test_waiting_changes_labels_and_the_causal_label_is_what_it_is_without_waiting():
    stamps, probabilities = frames(200, seed=1)
    smoother, decoder = FixedLagSmoother(TaskDecoder(MODEL), 1.0), TaskDecoder(MODEL)
    causal, confirmed = [], []
    for stamp, p in zip(stamps, probabilities, strict=True):
        expected = decoder.step(stamp, p)
        published, now = smoother.step(stamp, p)
        np.testing.assert_array_equal(published, expected)  # the causal label does not wait
        causal.append(expected.argmax())
        confirmed += now
    later = [int(c.probabilities.argmax()) for c in confirmed]
    assert later != causal[: len(later)]  # the frames after a frame speak of it


def test_a_long_gap_confirms_what_waited_before_it_without_what_follows():
    stamps, probabilities = frames(20)
    stamps[10:] += 30.0  # beyond the decoder's restart gap
    smoother, confirmed = FixedLagSmoother(TaskDecoder(MODEL), 2.0), []
    for stamp, p in zip(stamps, probabilities, strict=True):
        confirmed += smoother.step(stamp, p)[1]
    before = [c for c in confirmed if c.stamp < stamps[10]]
    assert [c.stamp for c in before] == list(stamps[:10])
    expected = forward_backward(stamps[:10], probabilities[:10], 9)
    np.testing.assert_allclose(
        [c.probabilities for c in before], [surgemes(e) for e in expected], atol=1e-12
    )


def test_lagged_probabilities_start_each_confirmed_frame_from_their_own_forward_filter():
    stamps, probabilities = frames()
    lagged = np.roll(probabilities, -4, axis=0)  # what a classifier of the label 4 back says
    plain, informed = (
        FixedLagSmoother(TaskDecoder(MODEL), 0.5),
        FixedLagSmoother(TaskDecoder(MODEL), 0.5),
    )
    a, b = [], []
    for stamp, p, q in zip(stamps, probabilities, lagged, strict=True):
        a += plain.step(stamp, p)[1]
        b += informed.step(stamp, p, q)[1]
    assert [c.stamp for c in a] == [c.stamp for c in b]
    assert not np.allclose([c.probabilities for c in a], [c.probabilities for c in b])


def test_the_confirmed_share_blends_the_smoothed_with_the_source_classifiers_own():
    stamps, probabilities = frames()
    lagged = np.roll(probabilities, -4, axis=0)
    alone = FixedLagSmoother(TaskDecoder(MODEL), 0.5, blend=0.0)
    half = FixedLagSmoother(TaskDecoder(MODEL), 0.5, blend=0.5)
    for n, (stamp, p, q) in enumerate(zip(stamps, probabilities, lagged, strict=True)):
        for a, h in zip(alone.step(stamp, p, q)[1], half.step(stamp, p, q)[1], strict=True):
            # share 0: the lagged classifier's own probabilities at the confirming frame
            np.testing.assert_allclose(a.probabilities, q / q.sum())
            np.testing.assert_allclose(h.probabilities, 0.5 * h.smoothed + 0.5 * q / q.sum())
            assert a.confirmed_at == stamp


def test_offline_confirmation_is_the_smoother_frame_by_frame():
    stamps, probabilities = frames(120, seed=2)
    lagged = np.roll(probabilities, -3, axis=0)
    smoothed, by = confirmed_frames(
        TaskDecoder(MODEL), stamps, probabilities=probabilities, lag_s=1.0, lagged=lagged
    )
    smoother, online = FixedLagSmoother(TaskDecoder(MODEL), 1.0, 1.0), []
    for stamp, p, q in zip(stamps, probabilities, lagged, strict=True):
        online += smoother.step(stamp, p, q)[1]
    confirmed = by >= 0
    assert int(confirmed.sum()) == len(online) and np.isnan(smoothed[~confirmed]).all()
    np.testing.assert_array_equal(smoothed[confirmed], [c.smoothed for c in online])
    np.testing.assert_array_equal(stamps[by[confirmed]], [c.confirmed_at for c in online])
    assert np.all(stamps[by[confirmed]] >= stamps[confirmed] + 1.0)


def test_a_lag_must_be_positive():
    with pytest.raises(ValueError, match='lag must be positive'):
        FixedLagSmoother(TaskDecoder(MODEL), 0.0)
