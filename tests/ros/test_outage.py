# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""After an outage, no label under OK that differs from what a node given every message says.

An excerpt of a real YuMi trial goes to the installed node over DDS, one message at a time, with
one input faulted for a few seconds; the clean excerpt goes through the core recognizer in this
process (what a node given every message publishes). The fault starts where it changes a label
(the first of a few candidate places, found with the core), so each test fails without the rule.
Every label of the node that differs from the clean one must have gone out under a WARN or ERROR
status (docs/faults.md, "Labels after an outage"), and the labels are OK again once the fault
has been let go of.
"""

import math

from geometry_msgs.msg import PoseStamped
import pytest
from sensor_msgs.msg import JointState

from desk_ros.core.frames import matrix_from_rpy, quaternion_from_matrix
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.stamps import sec_nanosec
from desk_ros.core.trial import ARMS, REFERENCE_ARM

pytestmark = pytest.mark.runtime
BEFORE_S, AFTER_S = 10.0, 45.0  # delivered around the fault: windows full before, OK again after
CANDIDATES_S = (15.0, 25.0, 35.0, 45.0, 55.0, 65.0)  # where in the trial a fault may start
OK = 0
Message = tuple  # (stamp, order, arm, kind, values)


def trial_messages(trial) -> list[Message]:
    """Return the trial as messages (stamp, order, arm, kind, values), as a bag holds them."""
    messages = []
    # as a converted bag orders them: grippers, then the other arm's pose, the reference arm's
    for a, arm in enumerate(sorted(ARMS, key=lambda arm: arm == REFERENCE_ARM)):
        series = trial.arms[arm]
        quaternions = quaternion_from_matrix(matrix_from_rpy(series.frame[:, 3:6]))
        for stamp, frame, quaternion in zip(series.time, series.frame, quaternions, strict=True):
            messages.append((stamp, a, arm, 'gripper', (frame[6],)))
            messages.append((stamp, 2 + a, arm, 'pose', (*frame[:3], *quaternion)))
    return sorted(messages, key=lambda m: m[:2])


def during(seconds: float, change):
    """Return a fault: ``change`` applied to each message within ``seconds`` from ``start``."""

    def fault(messages: list[Message], start: float) -> list[Message]:
        faulted = []
        for message in messages:
            if start <= message[0] < start + seconds:
                message = change(message)
            if message is not None:
                faulted.append(message)
        return faulted

    return fault


def only(arms, kind, change):
    return lambda m: change(m) if m[2] in arms and m[3] == kind else m


def values(new):
    return lambda m: (m[0], m[1], m[2], m[3], new(m[4]))


FAULTS = {
    'both grippers silent 5 s': during(5.0, only(ARMS, 'gripper', lambda m: None)),
    'the left gripper NaN for 3 s': during(
        3.0, only(('left',), 'gripper', values(lambda v: (math.nan,)))
    ),
    'the right pose Inf for 2 s': during(
        2.0, only(('right',), 'pose', values(lambda v: (math.inf, *v[1:])))
    ),
    'the right gripper stamped 30 s back for 6 s': during(
        6.0, only(('right',), 'gripper', lambda m: (m[0] - 30.0, *m[1:]))
    ),
    'the left poses 1 km off for 6 s': during(
        6.0, only(('left',), 'pose', values(lambda v: (1000.0, *v[1:])))
    ),
}


def core_labels(model, messages: list[Message], lag_s: float) -> dict[float, str]:
    """Label messages as the node's core does (a node given exactly these messages)."""
    core = OnlineRecognizer(model, lag_s=lag_s)
    labels = {}
    for stamp, _, arm, kind, v in messages:
        if kind == 'gripper':
            core.push_gripper(arm, stamp, v[0])
        else:
            result = core.push_pose(arm, stamp, v[:3], v[3:])
            if result is not None:
                labels[round(stamp, 6)] = result.label
    return labels


def excerpt_with_effect(model, messages, fault, lag_s):
    """Return (clean excerpt, faulted excerpt, fault start) for the first candidate start.

    The first at which the fault changes a label of the core, so that the test can fail.
    """
    first = messages[0][0]
    for at in CANDIDATES_S:
        start = first + at
        clean = [m for m in messages if start - BEFORE_S <= m[0] < start + AFTER_S]
        faulted = fault(clean, start)
        clean_labels = core_labels(model, clean, lag_s)
        changed = core_labels(model, faulted, lag_s)
        if any(clean_labels.get(s, label) != label for s, label in changed.items()):
            return clean, faulted, start
    raise AssertionError('the fault changes no label at any candidate start')


def deliver(graph, node, messages) -> None:
    """Publish each message and wait until the node has taken it."""
    for stamp, _, arm, kind, v in messages:
        sec, nanosec = sec_nanosec(stamp)
        if kind == 'gripper':
            msg = JointState(name=[f'{arm}_gripper'], position=[float(v[0])])
            publisher, counter = graph.gripper_pub[arm], f'received_{arm}_gripper'
        else:
            msg = PoseStamped()
            p, o = msg.pose.position, msg.pose.orientation
            p.x, p.y, p.z, o.x, o.y, o.z, o.w = map(float, v)
            publisher, counter = graph.pose_pub[arm], f'received_{arm}_pose'
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
        graph._deliver(publisher, msg, node.core, counter)


@pytest.mark.parametrize('fault', FAULTS, ids=list(FAULTS))
def test_no_label_that_differs_from_a_clean_nodes_goes_out_under_ok(graph, real_trial, fault):
    node = graph.start_recognizer(diagnostics_period=0.2)
    model, lag_s = node.core.model, node.core.outage.lag_s
    clean, faulted, start = excerpt_with_effect(
        model, trial_messages(real_trial), FAULTS[fault], lag_s
    )
    expected = core_labels(model, clean, lag_s)
    deliver(graph, node, faulted)
    end = faulted[-1][0]
    assert graph.spin_until(
        lambda: graph.labels_with_status() and graph.labels_with_status()[-1][0] >= end - 0.2
    )
    heard = graph.labels_with_status()
    differ = [(s, level) for s, label, level in heard if expected.get(round(s, 6), label) != label]
    under_ok = [round(s - start, 2) for s, level in differ if level == OK]
    print(
        f'{fault} from {start - clean[0][0]:.0f} s into the excerpt: {len(heard)} labels, '
        f"{len(differ)} differ from the clean node's, {len(under_ok)} under OK"
    )
    assert differ, 'the fault changed no label of the node'
    assert under_ok == []
    assert node.core.counts['labelled_over_outage'] > 0
    # once the windows, the task decoder and the lag have let go of it, the status says no more
    final = graph.diagnostics[-1].status[0].message
    assert 'labelled over' not in final, final


def test_a_clean_real_trial_is_never_labelled_over_an_outage(graph, real_trial):
    """The real YuMi recordings pause every input together, often: that is no outage."""
    messages = trial_messages(real_trial)
    node = graph.start_recognizer(diagnostics_period=0.2)
    deliver(graph, node, [m for m in messages if m[0] < messages[0][0] + 45.0])
    assert graph.spin_until(lambda: node.core.counts['classified'] > 100)
    assert node.core.counts['silences_left_pose'] > 0
    assert node.core.counts['labelled_over_outage'] == 0
