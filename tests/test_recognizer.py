"""The ROS-free OnlineRecognizer: what it says, when it stays quiet, and why."""
import numpy as np
import pytest

from desk_ros.bag import read_bag, write_bag
from desk_ros.dataset import trigger_times
from desk_ros.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.recognizer import ArmBuffer, OnlineRecognizer
from desk_ros.replay import replay
from model_files import forest_model

IDENTITY = (0.0, 0.0, 0.0, 1.0)


@pytest.fixture(scope='module')
def real_trial(yumi):
    return next(t for t in yumi.trials if t.segments)


@pytest.fixture(scope='module')
def model(yumi, tmp_path_factory):
    return forest_model(FeatureSpec('rfft_phase', coefficients=8, window_seconds=1.5,
                                    **domain_calibration(yumi.trials[:3])),
                        tmp_path_factory.mktemp('model') / 'plain.json', yumi.trials[:3])


@pytest.fixture(scope='module')
def extra_windows_model(yumi, tmp_path_factory):
    return forest_model(FeatureSpec('rfft_phase', coefficients=8, window_seconds=1.5,
                                    extra_windows=((6.0, 4), (0.5, 4)), **domain_calibration(yumi.trials[:3])),
                        tmp_path_factory.mktemp('model') / 'extra.json', yumi.trials[:3])


def feed(recognizer, stamps, arms=('left', 'right'), position=(0.3, 0.0, 0.1)):
    """Poses (and a gripper reading before each) of still arms at ``stamps``; returns the recognitions."""
    out = []
    for stamp in stamps:
        for arm in arms:
            recognizer.push_gripper(arm, stamp, 0.5)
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
    results = feed(recognizer, np.arange(0, 3.0, 0.1))
    assert results and results[0].stamp >= 1.5 - 1e-9
    counter, reason = OnlineRecognizer(model).ready(0.0)
    assert counter == 'skipped_window_not_full' and 'window not full' in reason
    assert recognizer.counts['skipped_window_not_full'] == 15
    assert [r.stamp for r in results] == pytest.approx(np.arange(1.5, 3.0, 0.1))
    assert results[0].probabilities.sum() == pytest.approx(1.0)


def test_a_window_already_labelled_is_not_labelled_again(model):
    recognizer = OnlineRecognizer(model, trigger='rate')
    feed(recognizer, np.arange(0, 2.0, 0.1))
    first = recognizer.classify()
    assert first is not None and first.stamp == pytest.approx(1.9)
    assert recognizer.classify() is None and recognizer.classify(1.5) is None   # no newer reference pose
    assert recognizer.counts['skipped_no_new_input'] == 2
    assert recognizer.last_reason == 'classifying'
    feed(recognizer, [2.0])
    assert recognizer.classify().stamp == pytest.approx(2.0)


def test_a_stale_arm_silences_the_recognizer_and_says_which(model):
    recognizer = OnlineRecognizer(model, staleness_limit_s=0.5)
    feed(recognizer, np.arange(0, 2.0, 0.1))
    assert feed(recognizer, np.arange(2.0, 3.0, 0.1), arms=('left',)) != []  # right still fresh until 2.4
    assert recognizer.classify(3.0) is None
    assert 'right arm is stale' in recognizer.last_reason
    assert recognizer.counts['skipped_stale'] > 0


def test_time_jumping_back_resets_the_window(model):
    recognizer = OnlineRecognizer(model)
    assert feed(recognizer, np.arange(100.0, 102.0, 0.1))
    assert feed(recognizer, np.arange(10.0, 11.0, 0.1)) == []   # the window refills first
    assert recognizer.counts['resets'] == 1
    assert feed(recognizer, np.arange(11.0, 12.0, 0.1))


def test_malformed_and_out_of_order_samples_are_rejected_and_counted(model):
    recognizer = OnlineRecognizer(model)
    feed(recognizer, np.arange(0, 2.0, 0.1))
    before = recognizer.counts['classified']
    assert recognizer.push_pose('left', 2.1, (np.nan, 0, 0), IDENTITY) is None
    assert recognizer.push_pose('left', 2.1, (0, 0, 0), (0, 0, 0, 0)) is None
    assert recognizer.push_pose('left', float('inf'), (0, 0, 0), IDENTITY) is None
    assert recognizer.push_gripper('left', 2.1, float('nan')) is False
    assert recognizer.push_pose('left', 1.85, (0, 0, 0), IDENTITY) is None  # 0.05 s back: out of order
    assert recognizer.counts['rejected_nonfinite_left_pose'] == 2
    assert recognizer.counts['rejected_zero_quaternion_left_pose'] == 1
    assert recognizer.counts['rejected_nonfinite_left_gripper'] == 1
    assert recognizer.counts['rejected_out_of_order_left_pose'] == 1
    assert recognizer.counts['resets'] == 0 and recognizer.counts['classified'] == before
    assert feed(recognizer, [2.2])  # and it carries on


def test_samples_missing_from_an_input_are_counted_per_arm_and_kind(model):
    recognizer = OnlineRecognizer(model)
    stamps = np.round(np.arange(0, 4.0, 0.05), 3)
    feed(recognizer, stamps)
    feed(recognizer, np.round(np.arange(4.0, 6.0, 0.05), 3)[np.r_[0, 4:40]], arms=('right',))  # 3 lost
    feed(recognizer, np.round(np.arange(4.0, 6.0, 0.05), 3), arms=('left',))
    counts = recognizer.counts
    assert (counts['gaps_right_pose'], counts['missing_right_pose']) == (1, 3)
    assert (counts['gaps_right_gripper'], counts['missing_right_gripper']) == (1, 3)
    assert counts['gaps_left_pose'] == counts['gaps_left_gripper'] == 0
    assert counts['classified'] > 0


@pytest.mark.parametrize('which', ['model', 'extra_windows_model'])
def test_online_features_equal_the_training_rows_on_a_real_trial(real_trial, which, request, tmp_path):
    """Training and inference share one feature path: replaying a real trial reproduces its rows."""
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


def test_extra_windows_wait_only_for_the_main_window_and_buffers_hold_the_longest(extra_windows_model):
    recognizer = OnlineRecognizer(extra_windows_model)
    results = feed(recognizer, np.arange(0, 3.0, 0.1))
    assert results[0].stamp == pytest.approx(1.5)      # the 6 s context does not delay the first label
    assert recognizer.buffers['left'].capacity >= 6.5 * 1000


def test_task_decoding_is_on_when_the_model_carries_a_task_model_and_keeps_the_raw_label(model, yumi):
    from dataclasses import replace as with_field
    from desk_ros.decoder import learn_task_model
    with pytest.raises(ValueError, match='no task model'):
        OnlineRecognizer(model, decode=True)
    decoded = OnlineRecognizer(with_field(model, manifest=with_field(model.manifest,
                                                                     task_model=learn_task_model(yumi.trials, 7))))
    plain = OnlineRecognizer(model)
    assert decoded.decoder is not None and plain.decoder is None
    a, b = feed(decoded, np.arange(0, 4.0, 0.1)), feed(plain, np.arange(0, 4.0, 0.1))
    assert [r.raw_index for r in a] == [r.index for r in b]           # the classifier's own label survives
    assert all(r.probabilities.sum() == pytest.approx(1.0) for r in a)
    assert all(r.raw_index == r.index for r in b)
