# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""One wake-up of the node takes every input message waiting, read, each queue's in its order.

The node then puts them in stamp order (tests/core/test_reorder.py, tests/ros/test_node.py).
"""

import math
import time

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.node import Node
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from desk_ros.core.inputs import input_topic
from desk_ros.ros.intake import SLOT_S, SPACED_ABOVE_HZ, Intake, take_waiting

pytestmark = pytest.mark.runtime
KEYS = (('left', 'gripper'), ('right', 'gripper'), ('left', 'pose'), ('right', 'pose'))


def raw_subscriptions(graph) -> dict:
    """Return the four inputs subscribed raw by a node nobody spins (their messages wait)."""
    node = Node('intake_under_test', context=graph.context)
    graph.nodes.append(node)  # destroyed with the graph; deliberately not in its executor
    subscriptions = {
        (arm, kind): node.create_subscription(
            JointState if kind == 'gripper' else PoseStamped,
            '/' + input_topic(arm, kind),
            lambda *_: None,
            qos_profile_sensor_data,
            raw=True,
        )
        for arm, kind in KEYS
    }
    graph.wait_connected()
    return subscriptions


def test_a_batch_holds_every_waiting_message_each_queues_in_the_order_it_received_them(graph):
    subscriptions = raw_subscriptions(graph)
    graph.send('right', 10.2)  # queued first, stamped last
    graph.send('left', 10.0)
    graph.send('right', 10.0)
    graph.send('left', 10.1)
    time.sleep(0.5)  # delivered into the queues, not taken
    intake = Intake(subscriptions)
    first = next(take_waiting(subscriptions['right', 'pose']))  # what the executor would take
    batch = intake.batch(('right', 'pose'), *first)
    assert [(t.key, t.stamp) for t in batch] == [
        (('right', 'pose'), 10.2),
        (('left', 'gripper'), 10.0),
        (('left', 'gripper'), 10.1),
        (('right', 'gripper'), 10.2),
        (('right', 'gripper'), 10.0),
        (('left', 'pose'), 10.0),
        (('left', 'pose'), 10.1),
        (('right', 'pose'), 10.0),
    ]
    assert all(t.sequence for t in batch)  # the publisher's sequence numbers, to judge losses by
    assert all(next(take_waiting(s), None) is None for s in subscriptions.values())  # all taken


def test_unreadable_bytes_are_taken_with_what_was_wrong_and_the_rest_still_read(graph):
    subscriptions = raw_subscriptions(graph)
    graph.send('left', 10.0)
    good = serialize_message(PoseStamped())
    graph.pose_pub['right'].publish(b'\x00\x07' + good[2:])  # bytes, as a raw publisher sends
    time.sleep(0.5)
    intake = Intake(subscriptions)
    first = next(take_waiting(subscriptions['left', 'gripper']))
    batch = intake.batch(('left', 'gripper'), *first)
    assert [t.key for t in batch] == [('left', 'gripper'), ('left', 'pose'), ('right', 'pose')]
    unreadable = batch[-1]
    assert unreadable.sample is None and unreadable.stamp == -math.inf  # goes first in stamp order
    assert 'unknown CDR representation 0007' in unreadable.problem


def test_fast_input_spaces_the_wake_ups_a_slot_apart_and_says_how_long_it_waited(graph):
    subscriptions = raw_subscriptions(graph)
    intake = Intake(subscriptions)
    data = serialize_message(PoseStamped())
    intake.batch(('left', 'pose'), data, {})
    assert intake.waited_s == 0.0  # the input rate is not known to be high yet
    intake.rate_hz = 2 * SPACED_ABOVE_HZ  # as measured over the last period
    started = time.perf_counter()
    intake.batch(('left', 'pose'), data, {})
    assert 0.0 < intake.waited_s <= SLOT_S
    assert time.perf_counter() - started >= intake.waited_s


def test_what_waits_can_be_taken_without_a_message_of_the_executors(graph):
    subscriptions = raw_subscriptions(graph)
    graph.send('right', 10.1)
    graph.send('left', 10.0)
    time.sleep(0.5)
    batch = Intake(subscriptions).waiting()
    assert [(t.key, t.stamp) for t in batch] == [
        (('left', 'gripper'), 10.0),
        (('right', 'gripper'), 10.1),
        (('left', 'pose'), 10.0),
        (('right', 'pose'), 10.1),
    ]
    assert Intake(subscriptions).waiting() == []


def test_a_wait_for_the_slot_never_outlasts_the_time_until_other_work_is_due(graph):
    """The label timer's next call (trigger: rate): a longer wait would delay or drop labels."""
    subscriptions = raw_subscriptions(graph)
    intake = Intake(subscriptions, slot_s=1.0, until_due=lambda: 0.01)
    data = serialize_message(PoseStamped())
    intake.rate_hz = 2 * SPACED_ABOVE_HZ
    intake.batch(('left', 'pose'), data, {})
    intake.batch(('left', 'pose'), data, {})
    assert intake.waited_s == pytest.approx(0.01)
    intake.until_due = lambda: -0.002  # overdue
    intake.batch(('left', 'pose'), data, {})
    assert intake.waited_s == 0.0
