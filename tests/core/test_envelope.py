# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Live input unlike the training data is named in plain words; real held-out operators are not."""

import numpy as np
import pytest

from desk_ros.core.envelope import EnvelopeMonitor, input_envelope
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import default_model_path, read_manifest
from desk_ros.core.trial import ARMS


def watch(monitor, trials, invert=False, period_s=1.0):
    """Feed trials one after the other (a session), samples in stamp order, grippers first.

    Returns the warnings of each period.
    """
    events, offset = [], 0.0
    for trial in trials:
        start = min(trial.arms[arm].time[0] for arm in ARMS)
        events += sorted(
            (
                (s.time[i] - start + offset, arm, s.frame[i])
                for arm in ARMS
                for s in [trial.arms[arm]]
                for i in range(len(s))
            ),
            key=lambda e: (e[0], e[1] != 'right'),
        )
        offset = events[-1][0] + 1.0
    periods, next_end = [], events[0][0] + period_s
    for stamp, arm, frame in events:
        frame = frame.copy()
        if invert:
            frame[6] = 1.0 - frame[6]
        monitor.push_gripper(arm, stamp, frame[6])
        monitor.push_frame(arm, stamp, frame)
        if stamp >= next_end:
            periods.append(monitor.warnings(stamp))
            next_end += period_s
    periods.append(monitor.warnings(events[-1][0]))
    return periods


@pytest.fixture(scope='module')
def folds(yumi):
    """Per held-out subject: its trials and a monitor factory built from the other subjects."""
    out = {}
    for subject in sorted({t.subject for t in yumi.trials}):
        train = [t for t in yumi.trials if t.subject != subject]
        spec = FeatureSpec(
            'rfft_phase', coefficients=8, window_seconds=1.5, **domain_calibration(train)
        )
        envelope = input_envelope(train, spec)
        out[subject] = (
            [t for t in yumi.trials if t.subject == subject],
            lambda e=envelope, s=spec: EnvelopeMonitor(
                e, s.angle_centres, arms=ARMS, reference_arm='left'
            ),
        )
    return out


def test_real_held_out_operators_raise_no_warning_in_any_second_of_their_session(folds):
    warned = [
        (subject, w)
        for subject, (trials, monitor) in folds.items()
        for w in watch(monitor(), trials)
        if w
    ]
    assert warned == []


def test_inverted_grippers_are_named_on_every_held_out_subject_from_the_fifth_minute(folds):
    for subject, (trials, monitor) in folds.items():
        periods = watch(monitor(), trials, invert=True)
        swapped = ['gripper_open and gripper_closed swapped' in ' '.join(p) for p in periods]
        assert not any(swapped[:235]), subject  # 4 min of evidence first
        assert all(swapped[245:]) and len(swapped) > 900, subject


def test_another_robots_frame_is_named_by_channel_every_second(taurus):
    manifest = read_manifest(default_model_path())
    periods = watch(
        EnvelopeMonitor(
            manifest.envelope, manifest.spec.angle_centres, arms=ARMS, reference_arm='left'
        ),
        taurus.trials[:1],
    )
    assert all(any(w.startswith('left_roll: 100 %') for w in p) for p in periods)


def test_a_range_warning_clears_in_the_first_period_without_the_cause(yumi):
    manifest = read_manifest(default_model_path())
    monitor = EnvelopeMonitor(
        manifest.envelope, manifest.spec.angle_centres, arms=ARMS, reference_arm='left'
    )
    series = yumi.trials[0].arms['left']
    for i in range(50):
        shifted = series.frame[i] + np.array([1.0, 0, 0, 0, 0, 0, 0])  # a metre off in x
        monitor.push_frame('left', series.time[i], shifted)
    assert [w.split(':')[0] for w in monitor.warnings(series.time[49])] == ['left_x']
    for i in range(50, 100):
        monitor.push_frame('left', series.time[i], series.frame[i])
    assert monitor.warnings(series.time[99]) == []


def test_a_gripper_that_never_changes_is_called_stuck_after_longer_than_any_training_hold(yumi):
    manifest = read_manifest(default_model_path())
    monitor = EnvelopeMonitor(
        manifest.envelope, manifest.spec.angle_centres, arms=ARMS, reference_arm='left'
    )
    limit = 1.5 * manifest.envelope.gripper_hold_max_s
    for stamp in np.arange(0.0, limit + 2.0, 0.5):
        monitor.push_gripper('right', 100 + stamp, 1.0)
        assert not any('stuck' in w for w in monitor.warnings(100 + stamp)) or stamp > limit
    assert any(
        w.startswith('right_gripper: reading 1.00 unchanged')
        for w in monitor.warnings(100 + limit + 2)
    )
