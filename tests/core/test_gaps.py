# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Counting the samples missing from a stream of stamps."""

import numpy as np
import pytest

from desk_ros.core.gaps import GapDetector, SequenceGaps, count_gaps

pytestmark = pytest.mark.runtime


def test_a_steady_stream_with_jitter_has_no_gaps():
    rng = np.random.default_rng(0)
    stamps = np.arange(2000) * 0.01 + rng.uniform(-0.003, 0.003, 2000)
    assert count_gaps(stamps) == (0, 0, 0)


def test_each_run_of_lost_samples_is_one_gap_with_its_samples_counted():
    stamps = np.arange(1000) * 0.01
    lost = np.r_[100, 300:303, 700:710]  # 1, 3 and 10 samples in three places
    assert count_gaps(np.delete(stamps, lost)) == (3, 14, 0)


def test_a_change_of_rate_is_learned_after_a_few_long_steps():
    stamps = np.r_[np.arange(100) * 0.01, 1.0 + np.arange(1, 101) * 0.1]  # 100 Hz, then 10 Hz
    assert count_gaps(stamps).gaps == 3


def test_a_step_longer_than_the_silence_limit_is_a_silence_not_samples_missing():
    stamps = np.r_[np.arange(100) * 0.01, 0.99 + 1.84 + np.arange(100) * 0.01]  # a pedal release
    assert count_gaps(stamps) == (0, 0, 1)
    assert count_gaps(stamps, silence_s=5.0) == (1, 183, 0)  # with a longer limit: a gap


def test_time_jumping_back_starts_the_stream_over_and_a_small_step_back_is_left_out():
    detector = GapDetector(jump_back_s=0.5)
    for stamp in np.arange(10.0, 11.0, 0.01):
        detector.push(stamp)
    assert detector.push(10.95) == 0  # late by 0.04 s: left out
    assert detector.push(11.0) == 0  # the stream goes on where it was
    assert detector.push(2.0) == 0  # a looping bag starts again
    assert [detector.push(2.0 + i * 0.01) for i in range(1, 50)] == [0] * 49
    assert detector.push(2.52) == 2
    assert (detector.gaps, detector.missing) == (1, 2)


def test_samples_the_transport_reports_lost_are_counted_and_never_taken_for_a_slower_rate():
    detector = GapDetector()
    for stamp in np.arange(0, 1.0, 0.01):
        detector.push(float(stamp))
    # overload: only every 12th message gets through, the transport says 11 were lost before each
    for stamp in np.arange(1.0, 20.0, 0.12):
        detector.push(float(stamp), lost=11)
    assert detector.missing == 11 * len(np.arange(1.0, 20.0, 0.12))
    assert detector.step == pytest.approx(0.01, rel=0.1)


def test_publisher_sequence_numbers_count_lost_messages_and_start_over_for_a_new_publisher():
    gaps = SequenceGaps()
    assert [gaps.push(n) for n in (1, 2, 5, 6, 3, 4, 10, None, 0)] == [0, 0, 2, 0, 0, 0, 5, 0, 0]
    assert gaps.lost == 7
