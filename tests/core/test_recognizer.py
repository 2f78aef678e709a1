# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free OnlineRecognizer: what it says, when it stays quiet, and why."""

import statistics

from model_files import forest_model
import numpy as np
import pytest

from desk_ros.core.arm_buffer import ArmBuffer
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.model import default_model_path, load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.recognizer_status import Health
from desk_ros.core.spacing import RECENT_STEPS, recent_step
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.replay import replay
from desk_ros.study.dataset import trigger_times

IDENTITY = (0.0, 0.0, 0.0, 1.0)
T0 = 10_000.0  # stamps start here: a stamp at 0 is an unset header


@pytest.fixture(scope='module')
def model(yumi, tmp_path_factory):
    return forest_model(
        FeatureSpec(
            'rfft_phase', coefficients=8, window_seconds=1.5, **domain_calibration(yumi.trials[:3])
        ),
        tmp_path_factory.mktemp('model') / 'plain.json',
        yumi.trials[:3],
    )


@pytest.fixture(scope='module')
def extra_windows_model(yumi, tmp_path_factory):
    return forest_model(
        FeatureSpec(
            'rfft_phase',
            coefficients=8,
            window_seconds=1.5,
            extra_windows=((6.0, 4), (0.5, 4)),
            **domain_calibration(yumi.trials[:3]),
        ),
        tmp_path_factory.mktemp('model') / 'extra.json',
        yumi.trials[:3],
    )


def feed(
    recognizer,
    stamps,
    arms=('left', 'right'),
    position=(0.3, 0.0, 0.1),
    gripper=0.5,
    grippers=True,
):
    """Push poses (a gripper reading before each) of still arms at ``stamps``; return results."""
    out = []
    for stamp in stamps:
        for arm in arms:
            if grippers:
                recognizer.push_gripper(arm, stamp, gripper)
            result = recognizer.push_pose(arm, stamp, position, IDENTITY)
            if result is not None:
                out.append(result)
    return out


def test_ring_buffer_keeps_the_newest_samples_in_order():
    buffer = ArmBuffer(4)
    for i in range(10):
        buffer.push(float(i), np.full(7, i))
    time, frame = buffer.view()
    assert time.tolist() == [6.0, 7.0, 8.0, 9.0]
    assert frame[:, 0].tolist() == [6, 7, 8, 9]
    assert buffer.first == 6.0 and buffer.last == 9.0


def test_says_nothing_until_the_window_is_full_then_labels_every_reference_pose(model):
    recognizer = OnlineRecognizer(model)
    results = feed(recognizer, T0 + np.arange(0, 3.0, 0.1))
    assert results and results[0].stamp >= T0 + 1.5 - 1e-9
    counter, reason = OnlineRecognizer(model).why_not_ready(T0)
    assert counter == 'skipped_window_not_full' and 'window not full' in reason
    assert recognizer.counts['skipped_window_not_full'] == 15
    assert [r.stamp for r in results] == pytest.approx(T0 + np.arange(1.5, 3.0, 0.1))
    assert results[0].probabilities.sum() == pytest.approx(1.0)


def test_a_window_already_labelled_is_not_labelled_again(model):
    recognizer = OnlineRecognizer(model, trigger='rate')
    feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    first = recognizer.classify()
    assert first is not None and first.stamp == pytest.approx(T0 + 1.9)
    # no newer reference pose
    assert recognizer.classify() is None and recognizer.classify(T0 + 1.5) is None
    assert recognizer.counts['skipped_no_new_input'] == 2
    assert recognizer.last_reason == 'classifying'
    feed(recognizer, [T0 + 2.0])
    assert recognizer.classify().stamp == pytest.approx(T0 + 2.0)


def test_a_stale_arm_silences_the_recognizer_and_says_which(model):
    recognizer = OnlineRecognizer(model, staleness_limit_s=0.5)
    feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    # right still fresh until 2.4
    assert feed(recognizer, T0 + np.arange(2.0, 3.0, 0.1), arms=('left',)) != []
    assert recognizer.classify(T0 + 3.0) is None
    assert 'right arm is stale' in recognizer.last_reason
    assert recognizer.counts['skipped_stale'] > 0
    assert recognizer.status().health == Health.ERROR


def test_a_silent_gripper_silences_the_recognizer_while_its_poses_still_arrive(model):
    recognizer = OnlineRecognizer(model, staleness_limit_s=0.5)
    assert feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    quiet = feed(recognizer, T0 + np.arange(2.0, 5.0, 0.1), grippers=False)
    # until the limit
    assert [r.stamp for r in quiet] == pytest.approx(T0 + np.arange(2.0, 2.45, 0.1))
    status = recognizer.status()
    assert status.health == Health.ERROR and 'left gripper is silent' in status.reason
    assert recognizer.counts['skipped_gripper_silent'] == 25
    # labelled again at once, under a WARN while the windows still hold the silence
    assert feed(recognizer, [T0 + 5.0, T0 + 5.1])
    status = recognizer.status()
    assert status.health == Health.WARN
    assert status.reason.startswith(
        'labelled over an outage (a 3.1 s silence of the left gripper; a 3.1 s silence of the '
        'right gripper)'
    )


def test_time_jumping_back_on_every_input_resets_the_window_once_the_new_timeline_is_confirmed(
    model,
):
    recognizer = OnlineRecognizer(model)
    assert feed(recognizer, np.arange(100.0, 102.0, 0.1))
    assert feed(recognizer, np.arange(10.0, 11.0, 0.1)) == []  # the window refills first
    assert recognizer.counts['resets'] == recognizer.counts['time_jumps'] == 1
    # 10.0 and 10.1, before the 0.2 s proof
    assert recognizer.counts['rejected_stamp_outlier_left_pose'] == 2
    assert feed(recognizer, np.arange(11.0, 12.0, 0.1))
    assert sum(v for k, v in recognizer.counts.items() if k.startswith('missing')) == 0


def labels_of(results):
    return [(r.stamp, r.index) for r in results]


def test_a_single_sample_stamped_zero_or_far_away_is_rejected_and_changes_no_label(model):
    stamps = T0 + np.arange(0, 4.0, 0.1)
    clean = labels_of(feed(OnlineRecognizer(model), stamps))
    recognizer = OnlineRecognizer(model)
    out = feed(recognizer, stamps[:20])
    for stamp in (0.0, T0 + 3600.0, T0 - 7200.0):  # unset, an hour ahead, two hours back
        out += feed(recognizer, [stamp])
    out += feed(recognizer, stamps[20:])
    assert labels_of(out) == clean
    counts = recognizer.counts
    assert (
        counts['rejected_unset_stamp_left_pose']
        == counts['rejected_unset_stamp_right_gripper']
        == 1
    )
    assert counts['rejected_stamp_outlier_left_pose'] == 2 and counts['resets'] == 0
    assert sum(v for k, v in counts.items() if k.startswith('missing')) == 0


def test_every_input_jumping_forward_by_hours_is_one_jump_not_a_million_missing_samples(model):
    recognizer = OnlineRecognizer(model)
    assert feed(recognizer, T0 + np.arange(0, 2.0, 0.01))
    assert feed(recognizer, T0 + 3 * 3600 + np.arange(0, 2.0, 0.01))
    counts = recognizer.counts
    # the step between the last stamp before and the first after (not the evidence's end)
    assert counts['time_jumps'] == 1
    assert recognizer.last_time_jump_s == pytest.approx(3 * 3600 - 1.99, abs=1e-6)
    assert sum(v for k, v in counts.items() if k.startswith('missing')) == 0
    # held across the jump: not stuck
    assert not any('stuck' in w for w in recognizer.status().unlike_training)


def test_one_input_whose_clock_disagrees_is_rejected_alone_and_cannot_move_the_others(model):
    recognizer = OnlineRecognizer(model)
    assert feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    for stamp in T0 + np.arange(2.0, 4.0, 0.1):
        # the right gripper's clock runs 30 s ahead
        recognizer.push_gripper('right', stamp + 30.0, 0.5)
        recognizer.push_gripper('left', stamp, 0.5)
        recognizer.push_pose('right', stamp, (0.3, 0.0, 0.1), IDENTITY)
        recognizer.push_pose('left', stamp, (0.3, 0.0, 0.1), IDENTITY)
    assert (
        recognizer.counts['rejected_stamp_outlier_right_gripper'] == 20
        and recognizer.counts['time_jumps'] == 0
    )
    assert 'right gripper is silent' in recognizer.last_reason


def test_an_input_a_little_ahead_of_the_others_stops_the_labels_as_a_clock_disagreement(model):
    recognizer = OnlineRecognizer(model)
    assert feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    recognizer.push_gripper('right', T0 + 4.0, 0.5)  # 2 s ahead: within the jump limit
    assert feed(recognizer, [T0 + 2.0]) == []
    assert (
        recognizer.status().health == Health.ERROR and 'clocks disagree' in recognizer.last_reason
    )


def test_malformed_and_out_of_order_samples_are_rejected_and_counted(model):
    recognizer = OnlineRecognizer(model)
    feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    before = recognizer.counts['classified']
    t = T0 + 2.1
    assert recognizer.push_pose('left', t, (np.nan, 0, 0), IDENTITY) is None
    assert recognizer.push_pose('left', t, (0, 0, 0), (0, 0, 0, 0)) is None
    assert recognizer.push_pose('left', t, (0, 0, 0), (0, 0, 0, 2.0)) is None
    assert recognizer.push_pose('left', float('inf'), (0, 0, 0), IDENTITY) is None
    assert recognizer.push_pose('left', t, (1e6, 0, 0), IDENTITY) is None  # a million metres away
    assert recognizer.push_pose('left', t, (300.0, 0, 0), IDENTITY) is None  # millimetres
    for reading in (float('nan'), float('inf'), -float('inf'), 1e9, -1e9, 1.5):
        assert recognizer.push_gripper('left', t, reading) is False
    assert recognizer.push_gripper('left', t, 1.05) is True  # within 10 %: clipped, counted
    assert recognizer.opening['left'] == 1.0
    # 0.05 s back: out of order
    assert recognizer.push_pose('left', T0 + 1.85, (0, 0, 0), IDENTITY) is None
    counts = recognizer.counts
    assert counts['rejected_nonfinite_left_pose'] == 2
    assert counts['rejected_non_unit_quaternion_left_pose'] == 2
    assert counts['rejected_implausible_position_left_pose'] == 2
    assert (
        counts['rejected_nonfinite_left_gripper'] == 3
        and counts['rejected_out_of_range_left_gripper'] == 3
    )
    assert counts['clipped_left_gripper'] == 1
    assert counts['rejected_out_of_order_left_pose'] == 1
    assert counts['resets'] == 0 and counts['classified'] == before
    assert feed(recognizer, [T0 + 2.2])  # and it carries on


def test_samples_missing_from_an_input_are_counted_per_arm_and_kind(model):
    recognizer = OnlineRecognizer(model)
    feed(recognizer, np.round(T0 + np.arange(0, 4.0, 0.05), 3))
    for i, stamp in enumerate(np.round(T0 + np.arange(4.0, 6.0, 0.05), 3)):
        # 3 right samples lost
        feed(recognizer, [stamp], arms=('left',) if 1 <= i <= 3 else ('left', 'right'))
    counts = recognizer.counts
    assert (counts['gaps_right_pose'], counts['missing_right_pose']) == (1, 3)
    assert (counts['gaps_right_gripper'], counts['missing_right_gripper']) == (1, 3)
    assert counts['gaps_left_pose'] == counts['gaps_left_gripper'] == 0
    assert counts['classified'] > 0


@pytest.mark.parametrize('which', ['model', 'extra_windows_model'])
def test_online_features_equal_the_training_rows_on_a_real_trial(
    real_trial, which, request, tmp_path
):
    """Training and inference share one feature path: a replayed real trial gives its rows."""
    model = request.getfixturevalue(which)
    write_bag(real_trial, tmp_path / 'bag')
    contents = read_bag(tmp_path / 'bag')
    captured = {}
    recognizer = OnlineRecognizer(model)
    predict = model.predict_proba
    model_proxy = recognizer.model

    class Capture:
        def __getattr__(self, name):
            return getattr(model_proxy, name)

        def predict_proba(self, features):
            captured[recognizer.buffers['left'].last] = features[0]
            return predict(features)

    recognizer.model = Capture()
    stamps = replay(contents, recognizer).stamps
    # bag stamps are whole nanoseconds; at epoch scale a float second is only good to 0.24 us
    times = trigger_times(real_trial, model.spec)
    nearest = times[np.abs(times[None, :] - stamps[:, None]).argmin(axis=1)]
    assert np.abs(nearest - stamps).max() < 1e-6
    assert len(stamps) > 0.95 * len(times)
    expected = causal_features(real_trial.arms, nearest, model.spec)
    got = np.array([captured[s] for s in stamps])
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-4)


def test_extra_windows_wait_only_for_the_main_window_and_buffers_hold_the_longest(
    extra_windows_model,
):
    recognizer = OnlineRecognizer(extra_windows_model)
    results = feed(recognizer, T0 + np.arange(0, 3.0, 0.1))
    # the 6 s context does not delay the first label
    assert results[0].stamp == pytest.approx(T0 + 1.5)
    assert recognizer.buffers['left'].capacity >= 6.5 * 1000


def test_task_decoding_is_on_when_the_model_carries_a_task_model_and_keeps_the_raw_label(
    model, yumi
):
    from dataclasses import replace as with_field

    from desk_ros.core.decoder import learn_task_model

    with pytest.raises(ValueError, match='no task model'):
        OnlineRecognizer(model, decode=True)
    decoded = OnlineRecognizer(
        with_field(
            model, manifest=with_field(model.manifest, task_model=learn_task_model(yumi.trials))
        )
    )
    plain = OnlineRecognizer(model)
    assert decoded.labels.decoder is not None and plain.labels.decoder is None
    a, b = feed(decoded, T0 + np.arange(0, 4.0, 0.1)), feed(plain, T0 + np.arange(0, 4.0, 0.1))
    assert [r.raw_index for r in a] == [r.index for r in b]  # the classifier's own label survives
    assert all(r.probabilities.sum() == pytest.approx(1.0) for r in a)
    assert all(r.raw_index == r.index for r in b)


def test_the_shipped_model_tells_segments_and_their_outcome_on_a_real_trial(real_trial, tmp_path):
    from desk_ros.core.model import default_model_path, load_model
    from desk_ros.core.scoring import runs
    from desk_ros.core.segments import LOOK_AHEAD_S, gated

    write_bag(real_trial, tmp_path / 'bag')
    contents = read_bag(tmp_path / 'bag')
    shipped = load_model(default_model_path(), row_kind='online')
    result = replay(contents, OnlineRecognizer(shipped))
    ends = [e for e in result.events if e.kind == 'end']
    # every end event is one run of the published labels (the last run is still open)
    expected = [
        (shipped.classes[k], result.stamps[a], result.stamps[b - 1])
        for k, a, b in runs(result.labels)
    ][:-1]
    assert [(e.surgeme, e.start, e.end) for e in ends] == expected
    starts = [e for e in result.events if e.kind == 'start']
    assert [(e.surgeme, e.start) for e in starts[:-1]] == [(e.surgeme, e.start) for e in ends]
    outcomes = {(e.surgeme, e.start): e for e in result.events if e.kind == 'outcome'}
    assert len(outcomes) >= len(ends) - 2  # the last ones wait for their look-ahead
    for end in ends:
        judged = outcomes.get((end.surgeme, end.start))
        if judged is not None:
            assert judged.stamp >= end.end + LOOK_AHEAD_S
            assert 0.0 <= judged.failure_probability <= 1.0
            assert judged.failed == (
                judged.failure_probability >= shipped.manifest.outcome_model.threshold
            )

    gated_run = replay(contents, OnlineRecognizer(shipped, gate=True))
    ungated, published = OnlineRecognizer(shipped), []
    for message in contents.messages:
        if (
            r := ungated.push(message.arm, message.kind, message.stamp, message.values)
        ) is not None:
            published.append(r.probabilities)
    thresholds = shipped.manifest.gate_thresholds
    assert list(gated_run.labels) == list(gated(thresholds, np.array(published)))
    # the gate only ever switches to the label published at that frame: it can hold flicker back,
    # never split a run (on this trial the shipped model's labels have none to hold back)
    assert len(runs(gated_run.labels)) <= len(runs(result.labels))


def test_the_gate_is_refused_for_a_model_without_thresholds(model):
    with pytest.raises(ValueError, match='carries no thresholds'):
        OnlineRecognizer(model, gate=True)


def test_a_recognition_holds_each_arms_frame_at_its_stamp_however_the_inputs_interleaved(model):
    recognizer = OnlineRecognizer(model)
    feed(recognizer, T0 + np.arange(0, 2.0, 0.1))
    # the right arm's next pose (moved) arrives before the left pose that ends the window
    recognizer.push_gripper('right', T0 + 2.05, 0.5)
    recognizer.push_pose('right', T0 + 2.05, (0.5, 0.0, 0.1), IDENTITY)
    recognizer.push_gripper('left', T0 + 2.0, 0.5)
    result = recognizer.push_pose('left', T0 + 2.0, (0.3, 0.0, 0.1), IDENTITY)
    assert result is not None and result.stamp == T0 + 2.0
    assert result.arm_frames[1][0] == pytest.approx(0.3)  # the right arm as it was at T0 + 2.0
    assert recognizer.buffers['right'].newest_frame[0] == pytest.approx(0.5)


def test_input_faster_than_max_rate_grows_the_buffers_and_labels_as_a_roomy_recognizer(
    model, yumi
):
    """At 100 Hz with buffers sized for 20 Hz the window kept a fifth of its history (before)."""
    trial = yumi.trials[0]
    stamps = np.arange(trial.start, trial.start + 20.0, 0.01)  # the real motion, resampled
    roomy, tight = (
        OnlineRecognizer(model, max_rate_hz=1000.0),
        OnlineRecognizer(model, max_rate_hz=20.0),
    )
    labels = {}
    for name, recognizer in (('roomy', roomy), ('tight', tight)):
        out = []
        for stamp in stamps:
            for arm in ('right', 'left'):
                series = trial.arms[arm]
                i = max(int(np.searchsorted(series.time, stamp, side='right')) - 1, 0)
                recognizer.push_gripper(arm, stamp, series.frame[i, 6])
                result = recognizer.push_pose(arm, stamp, series.frame[i, :3], IDENTITY)
                if result is not None:
                    out.append(result.raw_index)
        labels[name] = out
    assert len(labels['tight']) == len(labels['roomy']) > 1000
    assert labels['tight'] == labels['roomy']
    assert tight.counts['buffer_grown_left'] >= 2 and not roomy.counts['buffer_grown_left']


def test_an_arm_far_sparser_than_in_training_is_not_labelled_and_says_why(model):
    limits = model.manifest.envelope.spacing
    assert 0.1 <= limits.recent_step_s < 0.2  # YuMi's files: about 10 Hz
    recognizer = OnlineRecognizer(model)
    labels = []
    for i in range(400):  # the left arm at 100 Hz, the right at 5 Hz, for 4 s
        stamp = T0 + i / 100
        arms = ('left', 'right') if i % 20 == 0 else ('left',)
        labels += feed(recognizer, [stamp], arms=arms[::-1])
    assert labels == [] and recognizer.counts['skipped_sparse_input'] > 200
    status = recognizer.status()
    assert status.health == Health.ERROR
    assert status.reason.startswith('the right arm arrives every 0.200 s (median of its last 9')


def test_a_few_steps_sparser_than_in_training_withhold_labels_under_a_warning_not_an_error(model):
    """A recording's own slow stretch: an error only once it lasts the staleness limit."""
    recognizer = OnlineRecognizer(model)
    feed(recognizer, T0 + np.arange(0, 8.0, 0.1))  # both arms at 10 Hz, as in training
    slow = T0 + 8.0 + np.arange(1, 20) * 0.2  # 5 Hz from here on
    for stamp in slow:
        feed(recognizer, [stamp])
        if recognizer.last_reason.startswith('the left arm arrives every'):
            break
    started = stamp
    assert recognizer.status().health == Health.WARN
    for stamp in slow[slow > started]:
        feed(recognizer, [stamp])
        if stamp - started < recognizer.staleness_limit_s:
            assert recognizer.status().health == Health.WARN
    assert recognizer.status().health == Health.ERROR
    assert recognizer.last_reason.startswith('the left arm arrives every 0.200 s')


def test_after_an_outage_labels_wait_until_the_outage_has_left_every_window(extra_windows_model):
    recognizer = OnlineRecognizer(extra_windows_model)
    before = feed(recognizer, T0 + np.arange(0, 8.0, 0.1))
    assert before  # labelled with both arms at 10 Hz
    outage = T0 + np.arange(8.0, 13.0, 0.1)
    # 5 s without the right arm: labels for the staleness limit's 0.5 s, then an error
    assert all(r.stamp < T0 + 8.5 for r in feed(recognizer, outage, arms=('left',)))
    assert recognizer.status().health == Health.ERROR
    after = feed(recognizer, T0 + np.arange(13.0, 22.0, 0.1))
    # silent while the 6 s window still holds the 5 s step, with the reason, as a warning
    assert after[0].stamp == pytest.approx(T0 + 13.0 + 6.0, abs=0.11)
    assert 55 <= recognizer.counts['skipped_window_gap'] <= 60  # about 6 s of poses at 10 Hz
    assert recognizer.status().health == Health.OK
    quiet = OnlineRecognizer(extra_windows_model)
    feed(quiet, T0 + np.arange(0, 8.0, 0.1))
    feed(quiet, outage, arms=('left',))
    feed(quiet, T0 + np.arange(13.0, 15.0, 0.1))
    assert quiet.status().health == Health.WARN
    assert 'right arm has a 5.10 s step between samples in the 6 s window' in quiet.last_reason
    assert 'longer than any training window held' in quiet.last_reason
    assert quiet.last_reason.endswith('labels resume once it has left the window')


def test_a_model_without_spacing_limits_labels_a_sparse_arm_as_before(model):
    from dataclasses import replace

    manifest = replace(model.manifest, envelope=replace(model.manifest.envelope, spacing=None))
    recognizer = OnlineRecognizer(replace(model, manifest=manifest))
    labels = feed(recognizer, T0 + np.arange(0, 4.0, 0.5))  # both arms at 2 Hz
    assert labels and recognizer.counts['skipped_sparse_input'] == 0


def test_a_few_lost_samples_do_not_silence_a_model_trained_on_gapless_data(model):
    from dataclasses import replace

    from desk_ros.core.spacing import SpacingLimits

    gapless = SpacingLimits(recent_step_s=0.11, longest_step_s=(0.11,))  # never a gap in training
    envelope = replace(model.manifest.envelope, spacing=gapless)
    recognizer = OnlineRecognizer(
        replace(model, manifest=replace(model.manifest, envelope=envelope))
    )
    stamps = np.concatenate([np.arange(0, 3.0, 0.1), np.arange(3.3, 5.0, 0.1)])  # 2 lost at 10 Hz
    labels = feed(recognizer, T0 + stamps)
    assert recognizer.counts['skipped_window_gap'] == 0
    assert [r.stamp for r in labels] == pytest.approx(T0 + stamps[stamps >= 1.5])
    # an outage of more than 10 recent steps is still one
    feed(recognizer, T0 + np.arange(6.2, 7.0, 0.1))
    assert recognizer.counts['skipped_window_gap'] > 0
    assert 'than 10 recent steps (1.10 s)' in recognizer.last_reason


def test_with_a_lag_every_frame_is_confirmed_lag_seconds_later_and_the_causal_labels_stay(
    real_trial, tmp_path
):
    from desk_ros.core.confirmed import FixedLagSmoother
    from desk_ros.core.decoder import TaskDecoder
    from desk_ros.core.model import default_model_path, load_model

    write_bag(real_trial, tmp_path / 'bag')
    contents = read_bag(tmp_path / 'bag')
    shipped = load_model(default_model_path(), row_kind='online')
    causal = replay(contents, OnlineRecognizer(shipped))
    lagged = OnlineRecognizer(shipped, lag_s=1.0)
    waited = replay(contents, lagged)
    np.testing.assert_array_equal(waited.labels, causal.labels)  # the causal stream does not wait
    assert len(causal.confirmed_stamps) == 0
    # every frame but those of the last second, once, in order
    np.testing.assert_array_equal(
        waited.confirmed_stamps, causal.stamps[causal.stamps <= causal.stamps[-1] - 1.0]
    )
    assert lagged.status().running['confirmed_labels'].startswith('1 s back')
    # the smoother over the raw probabilities the recognizer classified, frame by frame, at
    # the smoothed share the model confirms with (it says: the causal source)
    own = shipped.manifest.confirmed.setting
    assert own.source == 'causal' and lagged.labels.confirming == own
    smoother = FixedLagSmoother(TaskDecoder(shipped.task_model), 1.0, own.blend)
    expected = []
    recognizer = OnlineRecognizer(shipped)
    for message in contents.messages:
        if (
            r := recognizer.push(message.arm, message.kind, message.stamp, message.values)
        ) is not None:
            expected += smoother.step(r.stamp, r.raw_probabilities)[1]
    assert list(waited.confirmed_labels) == [int(np.argmax(c.probabilities)) for c in expected]
    n = len(waited.confirmed_labels)
    assert np.any(waited.confirmed_labels != causal.labels[:n])  # what followed changed some


def test_a_lag_without_task_decoding_confirms_nothing_and_a_negative_lag_is_refused(model):
    assert (
        OnlineRecognizer(model, lag_s=1.0).labels.smoother is None
    )  # no task model: nothing to smooth
    assert OnlineRecognizer(model, lag_s=1.0).status().running['confirmed_labels'] == 'off'
    with pytest.raises(ValueError, match='lag must be 0'):
        OnlineRecognizer(model, lag_s=-1.0)


@pytest.fixture(scope='module')
def lagged_model(tmp_path_factory):
    from model_files import shipped_with_lagged_graph

    from desk_ros.core.model import load_model

    return load_model(shipped_with_lagged_graph(tmp_path_factory.mktemp('lagged')))


def test_at_the_models_lag_each_confirming_frame_brings_the_lagged_classifiers_probabilities(
    real_trial, tmp_path, lagged_model
):
    from desk_ros.core.confirmed import FixedLagSmoother
    from desk_ros.core.decoder import TaskDecoder

    write_bag(real_trial, tmp_path / 'bag')
    contents = read_bag(tmp_path / 'bag')
    recognizer = OnlineRecognizer(lagged_model, lag_s=1.0)
    assert recognizer.status().running['confirmed_labels'] == (
        '1 s back, lagged classifier, smoothed share 0.5'
    )
    waited = replay(contents, recognizer)
    # the lagged graph is the causal one here: the smoother fed the raw probabilities twice
    smoother = FixedLagSmoother(TaskDecoder(lagged_model.task_model), 1.0, 0.5)
    expected, plain = [], OnlineRecognizer(lagged_model)
    for message in contents.messages:
        if (r := plain.push(message.arm, message.kind, message.stamp, message.values)) is not None:
            expected += smoother.step(r.stamp, r.raw_probabilities, r.raw_probabilities)[1]
    assert list(waited.confirmed_labels) == [int(np.argmax(c.probabilities)) for c in expected]


def test_at_another_lag_the_confirmed_labels_smooth_the_causal_classifier(lagged_model):
    recognizer = OnlineRecognizer(lagged_model, lag_s=0.5)
    assert recognizer.labels.lagged is None
    blend = lagged_model.task_model.blend
    assert recognizer.status().running['confirmed_labels'] == (
        f'0.5 s back, causal classifier, smoothed share {blend:g}'
    )


def test_segment_events_can_follow_the_confirmed_labels(real_trial, tmp_path, lagged_model):
    from desk_ros.core.scoring import runs

    write_bag(real_trial, tmp_path / 'bag')
    contents = read_bag(tmp_path / 'bag')
    recognizer = OnlineRecognizer(lagged_model, lag_s=1.0, segments_from='confirmed')
    assert recognizer.status().running['segment_events_from'] == 'confirmed labels'
    result = replay(contents, recognizer)
    starts = [e for e in result.events if e.kind == 'start']
    confirmed_runs = runs(result.confirmed_labels)
    assert len(starts) == len(confirmed_runs) > 10
    for event, (label, first, _) in zip(starts, confirmed_runs, strict=True):
        assert event.surgeme == lagged_model.classes[label]
        assert event.start == result.confirmed_stamps[first]
    with pytest.raises(ValueError, match='need them: a lag above 0'):
        OnlineRecognizer(lagged_model, segments_from='confirmed')


def test_the_recent_step_is_the_median_of_the_last_steps_before_the_end():
    rng = np.random.default_rng(4)
    time = np.cumsum(rng.uniform(0.005, 0.2, 40))
    for end_index in range(1, 40):  # 1 to RECENT_STEPS steps, odd and even counts
        end = float(time[end_index]) + 0.001
        recent = time[max(end_index - RECENT_STEPS, 0) : end_index + 1]
        assert recent_step(time, end) == statistics.median(np.diff(recent).tolist())
    assert recent_step(time[:1], 1.0) == np.inf


def test_a_step_over_a_pause_is_a_silence_not_samples_missing():
    recognizer = OnlineRecognizer(
        load_model(default_model_path(), row_kind='online'), staleness_limit_s=0.5
    )
    recognizer.push_gripper('right', 99.9, 0.5)
    for k in range(40):
        recognizer.push_pose('right', 100 + k / 20, (0.3, 0, 0.1), (0, 0, 0, 1))
    recognizer.push_pose('right', 100 + 39 / 20 + 0.2, (0.3, 0, 0.1), (0, 0, 0, 1))  # 3 missed
    recognizer.push_pose('right', 100 + 39 / 20 + 2.0, (0.3, 0, 0.1), (0, 0, 0, 1))  # paused
    counts = recognizer.counts
    assert counts['gaps_right_pose'] == 1 and counts['missing_right_pose'] == 3
    assert counts['silences_right_pose'] == 1
