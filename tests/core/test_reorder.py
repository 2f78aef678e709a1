# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Messages of several inputs go on in stamp order once they are the allowance old."""

import math

import pytest

from desk_ros.core.reorder import StampOrder, input_order

pytestmark = pytest.mark.runtime


def test_a_message_waits_until_one_the_allowance_newer_arrives_then_all_go_in_stamp_order():
    order = StampOrder(0.005, 4)
    order.add(10.003, 3, 'right pose')  # sent first, stamped later: another writer
    order.add(10.001, 2, 'left pose')
    assert order.release() == []
    order.add(10.007, 2, 'next left pose')
    assert order.release() == ['left pose']
    order.add(10.0085, 0, 'gripper')
    assert order.release() == ['right pose']
    assert order.flush() == ['next left pose', 'gripper'] and len(order) == 0


def test_a_message_goes_at_once_when_every_input_has_sent_one_as_new():
    """A robot that stamps its four inputs alike: nothing is waited for, no latency added."""
    order = StampOrder(0.005, 4)
    order.add(10.0, 3, 'left pose')  # the reference arm's pose, sent first
    order.add(10.0, 0, 'left gripper')
    order.add(10.0, 1, 'right gripper')
    assert order.release() == []  # the right pose of 10.0 may still come
    order.add(10.0, 2, 'right pose')
    assert order.release() == ['left gripper', 'right gripper', 'right pose', 'left pose']


def test_messages_of_one_stamp_go_in_the_tie_order():
    order = StampOrder(0.0, 4)
    for tie in (3, 0, 2, 1):
        order.add(5.0, tie, tie)
    assert order.release() == [0, 1, 2, 3]


def test_no_allowance_hands_on_every_message_as_it_comes():
    order = StampOrder(0.0, 4)
    order.add(2.0, 0, 'a')
    assert order.release() == ['a']
    order.add(1.0, 0, 'older')
    assert order.release() == ['older']


def test_a_message_that_waited_the_allowance_on_the_wall_clock_goes_without_a_newer_one():
    """A 10 Hz stream: the next message is 100 ms away; the last before a pause never comes."""
    order = StampOrder(0.005, 4)
    order.add(1.0, 0, 'a', now=50.0)
    order.add(1.0, 1, 'b', now=50.001)
    assert order.release(now=50.004) == []
    assert order.release(now=50.0051) == ['a', 'b']  # 'b' is no newer than 'a', which is due
    assert len(order) == 0


def test_a_message_older_than_one_handed_on_goes_on_at_once_for_the_recognizer_to_judge():
    order = StampOrder(0.005, 4)
    order.add(1.0, 0, 'a')
    order.add(1.01, 0, 'b')
    assert order.release() == ['a']
    order.add(0.9, 1, 'straggler')
    assert order.release() == ['straggler']


def test_unreadable_messages_have_no_stamp_and_go_first():
    order = StampOrder(0.005, 4)
    order.add(1.0, 0, 'a')
    order.add(-math.inf, 3, 'unreadable')
    assert order.release() == ['unreadable']


def test_grippers_go_before_poses_and_the_reference_arms_pose_last():
    assert input_order('left') == (
        ('left', 'gripper'),
        ('right', 'gripper'),
        ('right', 'pose'),
        ('left', 'pose'),
    )
    assert input_order('right')[-1] == ('right', 'pose')
