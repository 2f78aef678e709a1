# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A real Taurus II recording live through ``ros2 launch ... robot:=taurus``, as on the robot.

The Taurus logs only while its pedal is pressed: its input stops on all four topics at once
and comes back. That pause is said, not an error, and the labels resume after it.
"""

from dataclasses import replace

import numpy as np
import pytest

from desk_ros.core.inputs import ROBOTS
from desk_ros.core.model import default_model_path, read_manifest
from desk_ros.core.recognizer_status import per_topic
from desk_ros.core.trial import ArmSeries
from desk_ros.io.lab_bags import write_lab_bag
from desk_ros.ros.bag_evaluation import evaluate_bag

pytestmark = pytest.mark.runtime

AROUND_S = 12.0  # seconds of the recording kept either side of its longest pedal release


def excerpt(trial, first: float, last: float):
    """Return ``trial`` between two stamps: its samples and its segments clipped to them."""
    arms = {}
    for name, arm in trial.arms.items():
        keep = (arm.time >= first) & (arm.time <= last)
        arms[name] = ArmSeries(arm.time[keep], arm.frame[keep])
    segments = [
        replace(s, start=max(s.start, first), end=min(s.end, last))
        for s in trial.segments
        if s.end > first and s.start < last
    ]
    return replace(trial, arms=arms, segments=segments)


@pytest.fixture(scope='module')
def pedal(taurus):
    """S7_T3 around its longest pause (1.84 s with no sample on either arm)."""
    trial = next(t for t in taurus.trials if (t.subject, t.trial) == ('S7', 'T3'))
    times = trial.arms['left'].time
    longest = int(np.argmax(np.diff(times)))
    pause = (float(times[longest]), float(times[longest + 1]))
    assert pause[1] - pause[0] > 1.5
    right = trial.arms['right'].time
    assert not np.any((right > pause[0] + 0.01) & (right < pause[1] - 0.01)), 'both arms pause'
    return excerpt(trial, pause[0] - AROUND_S, pause[1] + AROUND_S), pause


@pytest.fixture(scope='module')
def launched(pedal, tmp_path_factory):
    """Return the excerpt as a Taurus bridge records it, evaluated offline and live (launch)."""
    trial, _ = pedal
    bag = tmp_path_factory.mktemp('taurus') / 'taurus_S7_T3_pedal'
    write_lab_bag(trial, bag, ROBOTS['taurus'])
    # no model named: robot:=taurus deploys the robot's own, as evaluate --robot taurus does
    return evaluate_bag(
        bag, default_model_path('taurus'), 'both', mapping=ROBOTS['taurus'], launch=True
    )


def test_robot_taurus_launches_the_shipped_taurus_model_on_the_taurus_topics(launched):
    live = launched.live.result
    assert 'loaded ' in live.node_output and 'taurus_online.json' in live.node_output
    assert read_manifest(default_model_path('taurus')).classes == launched.classes
    assert live.returncode == 0 and live.unmatched_labels == 0
    assert set(live.sent) == {'left/gripper', 'left/pose', 'right/gripper', 'right/pose'}
    # best effort at 240 Hz per topic: a machine that leaves the node unscheduled for longer
    # than its queue holds (50 messages, 208 ms) drops input; the node counts each loss from the
    # sequence numbers and counts none that did not happen (how much is lost under load is the
    # benchmark's figure, not a test's: beside two CPU hogs and another test's node, 229 of
    # 24,004 once; beside the hogs alone, none)
    dropped, lost = launched.live.dropped, per_topic(live.node_counts, 'lost')
    print(
        f'dropped {sum(dropped.values())} of {sum(live.sent.values())} messages, the node '
        f'counted {sum(lost.values())} lost; the sender fell behind the bag by '
        f'{live.sender_stalled_s:.2f} s in all'
    )
    assert all(lost[topic] <= dropped[topic] for topic in dropped), (lost, dropped)
    # a loss the node cannot see is one after the input's last message it received
    assert sum(dropped.values()) - sum(lost.values()) <= 0.001 * sum(live.sent.values())


def test_live_labels_are_the_offline_ones_on_every_frame_at_the_recorded_rate(launched):
    offline, agreement = launched.offline, launched.agreement
    frames = len(offline.frames.stamps)
    print(
        f'live = offline on {agreement.agreeing} of {agreement.compared} ({frames} offline); '
        f'latency p50 {launched.live.latency_ms["p50"]:.1f} ms, '
        f'p99 {launched.live.latency_ms["p99"]:.1f} ms'
    )
    assert frames > 4000  # ~240 Hz for 24 s, less the first window
    # every frame labelled live is as offline, unless input was lost or came late (counted)
    assert agreement.agreeing == agreement.compared or agreement.input_anomalies
    # a frame is missing live only where input was dropped in transport or came late (counted:
    # the Ubuntu leg beside two CPU hogs missed 1 of 5,222 frames with 11 right poses late)
    assert frames - agreement.compared <= sum(agreement.input_anomalies.values())
    # latency is printed, not bounded: a timing bound is the benchmark's (bench/benchmark.py)


def test_a_pedal_release_is_a_pause_not_an_error_and_labels_resume_after_it(launched, pedal):
    _, (released, pressed) = pedal
    live = launched.live.result
    # said among the status's problems (an outage's WARN, after input lost, may come first)
    paused = [m for level, m in live.statuses if 'paused: no input on any of' in m]
    assert paused, 'the pause is said'
    assert not [m for level, m in live.statuses if level == 2]
    # the pause is a silence of every input, not a gap of samples missing (it would be ~440 at
    # 240 Hz); the recording's own gaps of a few samples are, and messages lost in transport
    # (counted from the sequence numbers: a machine that leaves the node unscheduled loses some)
    counts = live.node_counts
    silences, missing = per_topic(counts, 'silences'), per_topic(counts, 'missing')
    lost = per_topic(counts, 'lost')
    assert all(n >= 1 for n in silences.values()), silences
    assert all(missing[topic] - lost[topic] < 50 for topic in missing), (missing, lost)
    assert np.sum(live.stamps > pressed) > 0.9 * AROUND_S * 200  # labels resume after it
    assert np.sum(live.stamps < released) > 0.5 * AROUND_S * 200
