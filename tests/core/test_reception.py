# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the transport shows is judged before the recognizer: publishers, sequence numbers."""

import pytest

from desk_ros.core.model import default_model_path, load_model
from desk_ros.core.reception import INTERLEAVED_WINDOW_S, Reception, Sample, Taken
from desk_ros.core.recognizer import OnlineRecognizer

pytestmark = pytest.mark.runtime
POSE = (0.3, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0)


@pytest.fixture(scope='module')
def model():
    return load_model(default_model_path(), row_kind='online')


@pytest.fixture
def recognizer(model):
    return OnlineRecognizer(model)


def pose(stamp: float, sequence: int, arm: str = 'left') -> Taken:
    return Taken((arm, 'pose'), Sample(stamp, POSE), sequence)


def test_a_skipped_sequence_number_of_one_publisher_is_counted_lost(recognizer):
    reception = Reception(recognizer, allowance_s=0.0, on_recognition=lambda r: None)
    reception.take([pose(10.00, 1), pose(10.01, 2), pose(10.04, 5)], now=1.0)
    assert recognizer.counts['lost_left_pose'] == 2


def test_sequence_numbers_are_judged_in_arrival_order_not_stamp_order(recognizer):
    """A batch whose inputs cross in stamp order loses nothing (received = sent)."""
    reception = Reception(recognizer, allowance_s=0.005, on_recognition=lambda r: None)
    batch = [pose(10.00 + i / 100, i + 1, 'left') for i in range(5)]
    batch += [pose(9.995 + i / 100, i + 1, 'right') for i in range(5)]
    reception.take(batch, now=1.0)
    reception.flush()
    assert recognizer.counts['received_left_pose'] == recognizer.counts['received_right_pose'] == 5
    assert not any(key.startswith('lost_') for key in recognizer.counts)


def test_with_two_publishers_a_sequence_number_stepping_back_refuses_the_input_for_a_while(
    recognizer,
):
    reception = Reception(recognizer, allowance_s=0.0, on_recognition=lambda r: None)
    two = lambda key: 2  # noqa: E731
    reception.take([pose(10.00, 7), pose(10.01, 3)], now=1.0, publishers=two)
    assert recognizer.counts['rejected_interleaved_publishers_left_pose'] == 1
    reception.take([pose(10.02, 8)], now=1.0 + INTERLEAVED_WINDOW_S / 2, publishers=two)
    assert recognizer.counts['rejected_interleaved_publishers_left_pose'] == 2
    reception.take([pose(10.03, 9)], now=2.0 + INTERLEAVED_WINDOW_S, publishers=two)
    assert recognizer.counts['rejected_interleaved_publishers_left_pose'] == 2
    assert recognizer.counts['received_left_pose'] == 2  # the first, and the one after the while


def test_an_idle_second_publisher_stops_nothing_and_losses_count_again_with_one(recognizer):
    reception = Reception(recognizer, allowance_s=0.0, on_recognition=lambda r: None)
    reception.take([pose(10.00, 1), pose(10.01, 2)], now=1.0, publishers=lambda key: 2)
    reception.take([pose(10.02, 3)], now=1.1, publishers=lambda key: 1)  # the count restarts
    reception.take([pose(10.03, 5)], now=1.2, publishers=lambda key: 1)
    assert 'rejected_interleaved_publishers_left_pose' not in recognizer.counts
    assert recognizer.counts['lost_left_pose'] == 1


def test_unreadable_and_empty_messages_are_refused_and_counted_and_the_unreadable_told(
    recognizer,
):
    told = []
    reception = Reception(
        recognizer,
        allowance_s=0.0,
        on_recognition=lambda r: None,
        on_unreadable=lambda key, problem: told.append((key, problem)),
    )
    unreadable = Taken(('right', 'pose'), None, 4, 'unknown CDR representation 0007')
    empty = Taken(('left', 'gripper'), Sample(10.0, ()), 1)
    reception.take([unreadable, empty], now=1.0)
    assert recognizer.counts['rejected_undecodable_right_pose'] == 1
    assert recognizer.counts['rejected_empty_left_gripper'] == 1
    assert told == [(('right', 'pose'), 'unknown CDR representation 0007')]
