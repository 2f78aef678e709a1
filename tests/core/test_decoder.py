# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Task-aware decoding: learned from annotations, causal, and steadier than the raw classifier."""

from dataclasses import replace

from buffers import unaligned
import numpy as np
import pytest

from desk_ros.core.decoder import TaskDecoder, decode, decode_segments, learn_task_model
from desk_ros.core.scoring import edit_score
from desk_ros.core.trial import label_at
from desk_ros.core.vocabulary import DESK_SURGEMES

pytestmark = pytest.mark.runtime

S = {name: i for i, name in enumerate(DESK_SURGEMES)}


@pytest.fixture(scope='module')
def task(yumi):
    trials = [t for t in yumi.trials if t.segments]
    return learn_task_model(trials), trials


def test_the_peg_transfer_order_and_retries_are_learned_from_the_real_annotations(task):
    model, _ = task
    t = model.transitions
    assert np.allclose(t.sum(axis=1), 1.0)
    for a, b in [
        ('S1', 'S2'),
        ('S2', 'S3'),
        ('S3', 'S4'),
        ('S4', 'S5'),
        ('S5', 'S6'),
        ('S6', 'S7'),
    ]:
        assert t[S[a]].argmax() == S[b], f'{a} is mostly followed by {b}'
    assert t[S['S2'], S['S2']] > 0.01  # a failed grasp is retried
    assert model.segments == 652
    assert np.all((model.stages >= 1) & (model.stages <= 8)) and np.all(model.mean_duration > 0.3)


def noisy_probabilities(truth: np.ndarray, rng, boost: float = 0.25) -> np.ndarray:
    """Classifier-like output: Dirichlet noise, ``boost`` added to the true class.

    The raw argmax is right about half the time.
    """
    proba = rng.dirichlet(np.full(7, 0.7), size=len(truth))
    proba[np.arange(len(truth)), truth] += boost
    return proba / proba.sum(axis=1, keepdims=True)


def noisy_trial(trial, seed: int) -> tuple:
    """Return (times, truth, noisy probabilities) of ``trial``'s annotated frames every 0.1 s."""
    times = np.arange(trial.segments[0].start, trial.segments[-1].end, 0.1)
    truth = label_at(trial.segments, times)
    times, truth = times[truth >= 0], truth[truth >= 0]
    return times, truth, noisy_probabilities(truth, np.random.default_rng(seed))


def test_decoding_a_noisy_classifier_is_more_accurate_and_far_less_fragmented(task):
    model, trials = task
    times, truth, proba = noisy_trial(trials[0], seed=0)
    raw, decoded = proba.argmax(axis=1), decode(model, times, proba)
    assert 0.3 < np.mean(raw == truth) < 0.7
    assert np.mean(decoded == truth) > np.mean(raw == truth) + 0.15
    assert edit_score(truth, decoded) > edit_score(truth, raw) + 20


def test_the_decoder_never_looks_ahead(task):
    model, _ = task
    rng = np.random.default_rng(1)
    times = np.arange(0, 60, 0.1)
    proba = rng.dirichlet(np.ones(7), size=len(times))
    short, full = decode(model, times[:300], proba[:300]), decode(model, times, proba)
    np.testing.assert_array_equal(short, full[:300])


def test_a_long_pause_or_time_going_back_restarts_the_belief(task):
    model, _ = task
    decoder = TaskDecoder(model)
    first = decoder.step(0.0, np.eye(7)[3])
    decoder.step(0.1, np.eye(7)[3])
    np.testing.assert_allclose(decoder.step(100.0, np.eye(7)[3]), first)
    np.testing.assert_allclose(decoder.step(50.0, np.eye(7)[3]), first)
    # an impossible frame is survived
    assert decoder.step(50.1, np.zeros(7)).sum() == pytest.approx(1.0)


def test_segment_order_decoding_corrects_a_segment_the_order_rules_out_and_never_looks_ahead(task):
    model, _ = task
    order = [S[s] for s in ('S1', 'S2', 'S3', 'S4', 'S5', 'S6', 'S7')] * 2
    proba = np.full((len(order), 7), 0.02)
    proba[np.arange(len(order)), order] = 0.88
    proba[9] = 0.02
    proba[9, S['S4']], proba[9, S['S3']] = 0.5, 0.38  # the classifier prefers S4 right after S2
    assert proba.argmax(axis=1)[9] == S['S4']
    decoded = decode_segments(model, proba / proba.sum(axis=1, keepdims=True))
    assert decoded.tolist() == order
    later = proba.copy()
    # changing later segments changes nothing before them
    later[10:] = np.roll(later[10:], 3, axis=1)
    assert decode_segments(model, later)[:10].tolist() == decoded[:10].tolist()


def test_the_blend_publishes_between_the_classifier_and_the_decoder(task):
    model, trials = task
    times, truth, proba = noisy_trial(trials[0], seed=1)
    published = {
        share: decode(replace(model, blend=share), times, proba) for share in (0.0, 0.5, 1.0)
    }
    np.testing.assert_array_equal(published[0.0], proba.argmax(axis=1))
    np.testing.assert_array_equal(published[1.0], decode(model, times, proba))
    runs = {share: len(np.flatnonzero(np.diff(labels))) for share, labels in published.items()}
    assert runs[1.0] < runs[0.5] < runs[0.0]


def test_shorter_expected_durations_let_the_decoder_follow_a_change_sooner(task):
    model, trials = task
    times, truth, proba = noisy_trial(trials[0], seed=2)
    runs = {
        scale: len(
            np.flatnonzero(np.diff(decode(replace(model, duration_scale=scale), times, proba)))
        )
        for scale in (0.5, 1.0)
    }
    assert runs[0.5] > runs[1.0]


def numpy_filter_step(decoder: TaskDecoder, belief, dt: float, probabilities) -> tuple:
    """One frame of the forward filter in plain numpy (desk_ros's own code before 2026-12-21)."""
    p = np.asarray(probabilities, dtype=float)
    total = p.sum()
    if not (np.isfinite(total) and total > 0):
        p, total = np.ones(len(p)), len(p)
    emission = ((p + 1e-3) ** decoder.model.weight)[decoder.owner]
    if belief is None:
        prior = decoder.start
    else:
        leave = -np.expm1(-decoder.rate * dt) * belief
        prior = belief - leave
        prior[decoder.inner_next] += leave[decoder.inner]
        prior[decoder.first] += leave[decoder.last] @ decoder.model.transitions
    posterior = prior * emission
    posterior /= posterior.sum()
    return posterior, p / total


def test_the_compiled_filter_gives_the_numpy_filter_to_rounding_on_real_task_models(task):
    model, _ = task
    rng = np.random.default_rng(7)
    for weight in (0.5, 1.0, 2.0):
        decoder = TaskDecoder(replace(model, weight=weight))
        belief = None
        stamps = np.cumsum(rng.uniform(0.001, 0.5, 400))
        stamps[200:] += 20.0  # a pause that restarts the belief
        probabilities = rng.dirichlet(np.full(len(DESK_SURGEMES), 0.3), 400)
        probabilities[::37] = 0.0  # a frame that says nothing
        probabilities[5, 2] = np.nan
        for n, (stamp, p) in enumerate(zip(stamps, probabilities, strict=True)):
            restart = n in (0, 200)
            expected, raw = numpy_filter_step(
                decoder, None if restart else belief, stamp - stamps[n - 1], p
            )
            published = decoder.step(stamp, p)
            assert np.allclose(decoder.belief, expected, rtol=1e-12, atol=1e-300)
            assert np.allclose(
                published, model.blend * decoder.surgemes(expected) + (1 - model.blend) * raw
            )
            belief = expected


def test_the_compiled_filter_refuses_arrays_of_the_wrong_size(task):
    decoder = TaskDecoder(task[0])
    with pytest.raises(ValueError, match='sizes do not fit'):
        decoder.likelihood(np.ones(3))
    steps = np.ones((2, len(decoder.owner)))
    with pytest.raises(ValueError, match='smooth: sizes do not fit'):
        decoder.smoothed(np.ones(3), steps, steps)
    with pytest.raises(ValueError, match='smooth: sizes do not fit'):
        decoder.smoothed(decoder.start, steps, steps[:1])


def test_a_task_model_and_frames_from_unaligned_buffers_decode_as_the_aligned_ones(task):
    model, _ = task
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.01, 0.2, 200))
    proba = rng.dirichlet(np.ones(len(DESK_SURGEMES)), size=len(times))
    moved = replace(model, transitions=unaligned(model.transitions))
    np.testing.assert_array_equal(
        decode(moved, times, unaligned(proba)), decode(model, times, proba)
    )
    decoder = TaskDecoder(model)
    steps = rng.uniform(0, 1, (3, len(decoder.owner)))
    np.testing.assert_array_equal(
        decoder.smoothed(unaligned(decoder.start), unaligned(steps), unaligned(steps)),
        decoder.smoothed(decoder.start, steps, steps),
    )
