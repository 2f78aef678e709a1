# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The recognizer node on a real DDS graph (isolated domain on localhost)."""

import math
import re
import time

from conftest import ROOT
import pytest
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter
from rosgraph import Graph
from sensor_msgs.msg import JointState

from desk_ros.core.errors import CoreError
from desk_ros.core.model import ModelError
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.ros.node import RecognizerNode

CONFIG = ROOT / 'config' / 'recognizer.yaml'
RATE = Graph.RATE  # Hz of the test's stamps
pytestmark = pytest.mark.runtime


def test_publishes_a_label_with_probabilities_for_every_reference_pose_once_the_window_is_full(
    graph,
):
    node = graph.start_recognizer()
    window = node.core.spec.window_seconds
    graph.fill(node, 1000.0, window + 1.0)
    expected = int(round(1.0 * RATE))
    assert graph.spin_until(lambda: len(graph.stamped) >= expected)
    assert abs(len(graph.stamped) - expected) <= 1
    assert all(msg.data in DESK_SURGEMES for msg in graph.labels)
    proba = graph.probabilities[-1]
    assert len(proba.data) == 7 and math.isclose(sum(proba.data), 1.0, rel_tol=1e-5)
    assert proba.layout.dim[0].label == ','.join(DESK_SURGEMES)
    assert proba.layout.dim[0].size == proba.layout.dim[0].stride == 7  # MultiArrayLayout's rule
    last = graph.stamped[-1]
    assert last.stamp.sec + last.stamp.nanosec * 1e-9 == pytest.approx(
        1000.0 + (window + 1.0) - 1 / RATE
    )
    assert node.get_parameter('classes').value == list(DESK_SURGEMES)


def test_the_estimate_carries_the_trigger_stamp_the_class_order_and_each_labels_probabilities(
    graph,
):
    node = graph.start_recognizer()
    graph.fill(node, 1000.0, node.core.spec.window_seconds + 1.0)
    assert graph.spin_until(
        lambda: len(graph.estimates) >= 19 and len(graph.labels) == len(graph.estimates)
    )
    for estimate, label, stamped, proba in zip(
        graph.estimates, graph.labels, graph.stamped, graph.probabilities, strict=True
    ):
        assert estimate.name == list(DESK_SURGEMES) and estimate.header.frame_id == ''
        assert (
            estimate.name[max(range(7), key=estimate.position.__getitem__)]
            == label.data
            == stamped.frame_id
        )
        assert estimate.header.stamp == stamped.stamp  # the deprecated topic says the same
        assert list(estimate.position) == pytest.approx(list(proba.data), abs=1e-6)


def test_a_stale_arm_stops_the_labels_and_diagnostics_say_why(graph):
    node = graph.start_recognizer(diagnostics_period=0.2, staleness_limit=0.3)
    both_until = 50.0 + node.core.spec.window_seconds + 0.5
    graph.fill(node, 50.0, both_until - 50.0)
    assert graph.spin_until(lambda: graph.stamped)
    graph.fill(node, both_until, 1.0, arms=('left',))
    graph.spin_until(lambda: False, 0.5)
    newest = max(m.stamp.sec + m.stamp.nanosec * 1e-9 for m in graph.stamped)
    assert newest < both_until + 0.3 + 1e-6
    status = graph.diagnostics[-1].status[0]
    assert 'right arm is stale' in status.message and status.level == b'\x02'
    values = {kv.key: kv.value for kv in status.values}
    assert int(values['skipped_stale']) >= 10


def test_time_jumping_back_resets_the_window_instead_of_mixing_two_timelines(graph):
    node = graph.start_recognizer(diagnostics_period=0.2)
    window = node.core.spec.window_seconds
    graph.fill(node, 100.0, window + 0.5)
    labelled = len(graph.stamped)
    assert labelled > 0
    graph.fill(node, 10.0, window - 0.5)  # a looping bag starts over: the window refills first
    graph.spin_until(lambda: False, 0.3)
    assert len(graph.stamped) == labelled
    assert node.core.counts['resets'] == 1
    graph.fill(node, 10.0 + window - 0.5, 1.0)
    assert graph.spin_until(lambda: len(graph.stamped) > labelled)
    assert graph.spin_until(
        lambda: any(
            kv.key == 'resets' and kv.value == '1'
            for d in graph.diagnostics
            for kv in d.status[0].values
        )
    )
    # its size: the new timeline's offset from the old, about 10 s - (100 s + window + 0.5 s)
    said = re.compile(r'time jumped by -9\d\.\d s on every input: window reset')
    jumped = [d.status[0] for d in graph.diagnostics if said.search(d.status[0].message)]
    assert jumped and jumped[0].level >= b'\x01'


def test_malformed_input_is_rejected_counted_and_survived(graph):
    node = graph.start_recognizer(diagnostics_period=0.2)
    t = 200.0 + node.core.spec.window_seconds + 0.5
    graph.fill(node, 200.0, t - 200.0)
    seen = len(graph.diagnostics)
    graph.send('left', t, position=(float('nan'), 0.0, 0.0), core=node.core)
    graph.send('left', t + 0.05, quaternion=(0.0, 0.0, 0.0, 0.0), core=node.core)
    before = node.core.counts['received_right_gripper']
    graph.gripper_pub['right'].publish(JointState())  # no position at all
    assert graph.spin_until(lambda: node.core.counts['rejected_empty_right_gripper'] == 1)
    assert node.core.counts['received_right_gripper'] == before
    labelled = len(graph.stamped)
    graph.fill(node, t + 0.1, 0.5)
    assert graph.spin_until(lambda: len(graph.stamped) > labelled)
    # a status may come between the two poses' rejections: wait for one that has counted both
    counted = {'rejected_nonfinite_left_pose', 'rejected_non_unit_quaternion_left_pose'}
    status = graph.heard(lambda status: counted <= {kv.key for kv in status.values}, since=seen)
    assert status is not None and 'rejected' in status.message
    values = {kv.key: kv.value for kv in status.values}
    assert (
        values['rejected_nonfinite_left_pose'] == '1'
        and values['rejected_non_unit_quaternion_left_pose'] == '1'
    )


def test_input_waiting_on_several_topics_is_taken_in_stamp_order_not_queue_order(graph):
    node = graph.start_recognizer()
    reference = node.core.reference_arm
    other = next(a for a in ('left', 'right') if a != reference)
    t = graph.fill(node, 300.0, node.core.spec.window_seconds + 0.5)
    late, received = node.core.counts[f'late_{other}_pose'], node.core.counts['classified']
    # while the node is not spun: the reference arm's newer pose waits beside two older ones of
    # the other arm; served a message per queue, the second would come after the label of the
    # newer one, late
    graph.send(reference, t + 2 / RATE)
    graph.send(other, t)
    graph.send(other, t + 1 / RATE)
    time.sleep(0.5)  # delivered into the node's queues, not taken
    graph.spin_until(lambda: False, 0.5)
    assert node.core.counts[f'late_{other}_pose'] == late
    assert node.core.counts['classified'] == received + 1  # the reference pose's label


def test_samples_missing_from_the_input_are_counted_and_warned_about(graph):
    node = graph.start_recognizer(diagnostics_period=0.2, input_depth=20)
    assert node.get_parameter('input_depth').value == 20
    # a window with room to spare: a diagnostics period that falls between the gap's left gripper
    # and left pose still finds the window full
    t = 400.0 + node.core.spec.window_seconds + 0.5
    graph.fill(node, 400.0, t - 400.0)
    seen = len(graph.diagnostics)
    graph.fill(node, t + 5 / RATE, 1.0)  # the driver lost 5 ticks on all four topics
    status = graph.heard(lambda status: 'input samples missing' in status.message, since=seen)
    assert status is not None
    assert status.level == b'\x01' and status.message.startswith('classifying; about ')
    # the 20 may fall into one period or two: the warnings of every period add up to them
    graph.spin_until(lambda: False, 0.5)
    values = {kv.key: kv.value for kv in graph.diagnostics[-1].status[0].values}
    assert all(
        values[f'missing_{arm}_{kind}'] == '5'
        for arm in ('left', 'right')
        for kind in ('pose', 'gripper')
    )
    told = [
        int(d.status[0].message.split('about ')[1].split()[0])
        for d in graph.diagnostics
        if 'input samples missing' in d.status[0].message
    ]
    assert sum(told) == 20
    # the warning is about the last period: with nothing missing since, it clears
    assert graph.spin_until(lambda: 'missing' not in graph.diagnostics[-1].status[0].message, 1.0)


def test_a_dvrk_graph_works_by_remapping_alone():
    # DESK's dVRK convention: PSM1 is the right arm, PSM2 the left
    topics = {
        'left_pose': '/PSM2/measured_cp',
        'left_gripper': '/PSM2/jaw/measured_js',
        'right_pose': '/PSM1/measured_cp',
        'right_gripper': '/PSM1/jaw/measured_js',
    }
    graph = Graph(topics)
    try:
        remaps = ['--ros-args'] + [
            a
            for arm in ('left', 'right')
            for kind in ('pose', 'gripper')
            for a in ('-r', f'/desk/{arm}/{kind}:={topics[f"{arm}_{kind}"]}')
        ]
        node = graph.add(
            RecognizerNode(
                context=graph.context,
                cli_args=remaps,
                parameter_overrides=[
                    Parameter('gripper_closed', value=-0.3),
                    Parameter('gripper_open', value=1.2),
                ],
            )
        )
        graph.wait_connected()
        graph.fill(node, 10.0, node.core.spec.window_seconds + 0.5, gripper=(1.2,))
        assert graph.spin_until(lambda: len(graph.stamped) > 5)
        assert node.core.opening['left'] == 1.0
    finally:
        graph.close()


def test_rate_trigger_labels_new_input_on_a_timer_and_falls_silent_when_the_input_stops(graph):
    node = graph.start_recognizer(
        trigger='rate', rate_hz=50.0, staleness_limit=0.3, diagnostics_period=0.1
    )
    window = node.core.spec.window_seconds
    graph.fill(node, 300.0, window)
    for i in range(10):  # one pose pair every 0.1 s: several timer ticks each
        graph.fill(node, 300.0 + window + i / RATE, 1 / RATE)
        graph.spin_until(lambda: False, 0.1)
    assert graph.spin_until(lambda: len(graph.stamped) >= 10)
    stamps = [m.stamp.sec + m.stamp.nanosec * 1e-9 for m in graph.stamped]
    assert len(set(stamps)) == len(stamps)  # each window labelled once, under its own stamp
    count = len(graph.stamped)
    graph.spin_until(lambda: False, 0.6)
    assert len(graph.stamped) == count  # no new pose, no new label
    assert node.core.counts['skipped_no_new_input'] >= 20
    # every input stopped at once: a pause of the stream (OK), not one input failing (ERROR)
    status = graph.diagnostics[-1].status[0]
    assert status.message.startswith('paused: no input on any of the 4 topics for ')
    assert status.level == b'\x00'


def test_the_rate_triggers_timer_labels_the_input_waiting_when_it_fires(graph):
    """It takes what waits in the queues first: a label does not wait for the input's wake-up."""
    node = graph.start_recognizer(trigger='rate', rate_hz=0.5)
    t = graph.fill(node, 300.0, node.core.spec.window_seconds + 0.5)
    for i in range(3):  # waiting in the node's queues: nothing spins it
        for arm in ('left', 'right'):
            graph.send(arm, t + i / RATE)
    newest = t + 2 / RATE
    deadline = time.monotonic() + 10.0
    while node.core.last_classified < newest and time.monotonic() < deadline:
        node._on_timer()  # as the executor calls it when the timer is due; nothing else takes
        time.sleep(0.05)
    assert node.core.last_classified == pytest.approx(newest, abs=1e-6)

    def published(m):
        return m.stamp.sec + m.stamp.nanosec * 1e-9 == pytest.approx(newest, abs=1e-6)

    assert graph.spin_until(lambda: any(published(m) for m in graph.stamped))


def test_the_shipped_params_file_starts_the_node(graph):
    node = graph.add(
        RecognizerNode(
            context=graph.context, cli_args=['--ros-args', '--params-file', str(CONFIG)]
        )
    )
    assert node.get_parameter('staleness_limit').value == 0.5
    assert node.get_parameter('left_pose_topic').value == 'desk/left/pose'
    assert node.subscriptions_by_input['left', 'pose'].topic_name == '/desk/left/pose'


def test_the_params_file_applies_under_any_namespace_and_node_name(graph, tmp_path):
    changed = tmp_path / 'recognizer.yaml'
    changed.write_text(CONFIG.read_text().replace('staleness_limit: 0.5', 'staleness_limit: 0.7'))
    node = graph.add(
        RecognizerNode(
            context=graph.context,
            cli_args=[
                '--ros-args',
                '-r',
                '__ns:=/robot1',
                '-r',
                '__node:=watcher',
                '--params-file',
                str(changed),
            ],
        )
    )
    assert node.get_parameter('staleness_limit').value == 0.7
    assert node.subscriptions_by_input['left', 'pose'].topic_name == '/robot1/desk/left/pose'


@pytest.mark.parametrize(
    'parameters, error, text',
    [
        ({'staleness_limit': -1.0}, InvalidParameterValueException, 'staleness_limit'),
        ({'input_depth': 0}, InvalidParameterValueException, 'input_depth'),
        ({'trigger': 'sometimes'}, CoreError, "trigger must be 'reference' or 'rate'"),
        ({'gripper_open': 0.0}, CoreError, 'must be finite and differ'),
        (
            {'window_seconds': 2.5},
            ModelError,
            r'trained on [\d.]+ s windows, window_seconds asks for 2.5 s',
        ),
        ({'model': '/nonexistent/model.json'}, ModelError, 'no such model file'),
    ],
)
def test_invalid_parameters_are_refused_at_start_with_the_reason(graph, parameters, error, text):
    overrides = [Parameter(k, value=v) for k, v in parameters.items()]
    with pytest.raises(error, match=text):
        RecognizerNode(context=graph.context, parameter_overrides=overrides)


def test_the_shipped_model_decodes_and_still_publishes_the_raw_label(graph):
    raw = []
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    graph.probe.create_subscription(
        String,
        '/recognizer/surgeme_raw',
        raw.append,
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    node = graph.start_recognizer(diagnostics_period=0.2)
    assert node.core.labels.decoder is not None
    graph.fill(node, 400.0, node.core.spec.window_seconds + 1.0)
    assert graph.spin_until(lambda: len(raw) == len(graph.labels) > 0)
    assert graph.spin_until(lambda: graph.said('task_decoding', 'on'))
    assert graph.said('model_backend', 'onnxruntime')


def test_confirmed_labels_carry_each_frame_lag_seconds_later_in_the_estimates_layout(graph):
    node = graph.start_recognizer(lag=0.5)
    graph.fill(node, 700.0, node.core.spec.window_seconds + 2.0)
    seconds = lambda m: m.header.stamp.sec + m.header.stamp.nanosec * 1e-9  # noqa: E731
    assert graph.spin_until(
        lambda: graph.estimates
        and len(graph.confirmed)
        == sum(seconds(e) <= seconds(graph.estimates[-1]) - 0.5 + 1e-9 for e in graph.estimates)
    )
    assert len(graph.confirmed) >= 20
    # every labelled frame, in order, under its own stamp, once lag seconds have followed it
    stamps = [e.header.stamp for e in graph.estimates]
    assert [c.header.stamp for c in graph.confirmed] == stamps[: len(graph.confirmed)]
    for c in graph.confirmed:
        assert c.name == list(DESK_SURGEMES) and c.header.frame_id == ''
        assert sum(c.position) == pytest.approx(1.0)
    said = node.core.labels.confirming.describe()
    assert said.startswith('0.5 s back, causal classifier')  # the model's lagged one is for 1 s
    assert graph.spin_until(lambda: graph.said('confirmed_labels', said))


def test_a_lag_of_zero_turns_the_confirmed_labels_off(graph):
    node = graph.start_recognizer(lag=0.0)
    graph.fill(node, 800.0, node.core.spec.window_seconds + 2.0)
    assert graph.spin_until(lambda: len(graph.estimates) >= 20)
    graph.spin_until(lambda: False, 0.3)
    assert node.core.labels.smoother is None and graph.confirmed == []


def test_decoding_can_be_switched_off(graph):
    node = graph.start_recognizer(decode=False)
    assert node.core.labels.decoder is None


def heard_segment_events(graph) -> list:
    """Return the list the probe fills with every parsed ~/segment_events message."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from desk_ros.core.segments import parse_segment_event

    events = []
    graph.probe.create_subscription(
        String,
        '/recognizer/segment_events',
        lambda m: events.append(parse_segment_event(m.data)),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE),
    )
    return events


def test_segment_events_can_follow_the_confirmed_labels_lag_seconds_later(graph):
    events = heard_segment_events(graph)
    node = graph.start_recognizer(lag=0.5, segments_from='confirmed')
    window = node.core.spec.window_seconds
    graph.fill(node, 900.0, window + 2.0)
    assert graph.spin_until(lambda: len(graph.confirmed) >= 20 and events)
    assert graph.spin_until(lambda: graph.said('segment_events_from', 'confirmed labels'))
    # the first segment starts at the first confirmed frame, issued when it was confirmed
    first = graph.confirmed[0].header.stamp
    assert events[0].kind == 'start'
    assert events[0].start == pytest.approx(first.sec + first.nanosec * 1e-9, abs=1e-6)
    assert events[0].stamp >= events[0].start + 0.5 - 1e-6


def test_segment_events_come_on_their_topic_as_json_the_parser_reads(graph):
    from desk_ros.core.segments import LOOK_AHEAD_S, SEGMENT_GAP_S

    events = heard_segment_events(graph)
    node = graph.start_recognizer(confidence_gate=True)
    assert node.core.labels.gate is not None and node.core.labels.segments.outcome is not None
    window = node.core.spec.window_seconds
    last = graph.fill(node, 400.0, window + 1.0) - 1 / RATE
    resume = last + SEGMENT_GAP_S + 1.0
    graph.fill(node, resume, 0.5)
    # the first left pose after the pause is refused as stale (the right arm's newest is from
    # before it); labels resume one tick later
    resume += 1 / RATE

    def at(stamp):
        return pytest.approx(stamp, abs=1e-6)

    assert graph.spin_until(
        lambda: any(e.kind == 'start' and e.start == at(resume) for e in events)
    )
    assert graph.spin_until(lambda: any(e.kind == 'outcome' and e.end == at(last) for e in events))
    assert events[0].kind == 'start' and events[0].start == at(400.0 + window)
    # the pause ended the open segment at its last frame, issued with the first frame after it
    (paused,) = [e for e in events if e.kind == 'end' and e.end == at(last)]
    assert paused.stamp == at(resume)
    ends = [e for e in events if e.kind == 'end']
    judged = {(e.surgeme, e.start): e for e in events if e.kind == 'outcome'}
    assert set(judged) == {(e.surgeme, e.start) for e in ends}  # every ended segment is judged
    for end in ends:
        outcome = judged[end.surgeme, end.start]
        assert outcome.end == end.end and outcome.stamp >= end.end + LOOK_AHEAD_S - 1e-6
        assert 0.0 <= outcome.failure_probability <= 1.0 and isinstance(outcome.failed, bool)


def test_the_confidence_gate_needs_a_model_that_carries_thresholds(graph, tmp_path):
    import json
    import shutil

    from desk_ros.core.model import default_model_path

    shipped = default_model_path()
    for name in (shipped.name, shipped.name.replace('.json', '.onnx.gz')):
        shutil.copy(shipped.with_name(name), tmp_path / name)
    manifest = tmp_path / shipped.name
    data = json.loads(manifest.read_text())
    data['confidence_gate'] = None
    manifest.write_text(json.dumps(data))
    overrides = [Parameter('model', value=str(manifest)), Parameter('confidence_gate', value=True)]
    with pytest.raises(CoreError, match='carries no thresholds'):
        RecognizerNode(context=graph.context, parameter_overrides=overrides)
