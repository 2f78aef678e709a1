# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The fault suite: the installed node under hostile input, on a real DDS graph.

Every case ends in a correct label, a silence with its reason, or a counted
rejection, never a wrong label under an OK status. The table in docs/faults.md
("Faults and what the node does") is this module's list.
"""

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from domains import next_domain_id
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from rclpy.serialization import serialize_message
from rosgraph import Graph
from sensor_msgs.msg import JointState

from desk_ros.core.decoder import RESTART_GAP_S
from desk_ros.core.stamps import sec_nanosec
from desk_ros.ros.live import recognizer_executable

pytestmark = pytest.mark.runtime
RATE = Graph.RATE
OK, WARN, ERROR = b'\x00', b'\x01', b'\x02'


def start(graph, **parameters):
    """Start a recognizer that reports every 0.2 s unless told otherwise."""
    return graph.start_recognizer(**{'diagnostics_period': 0.2, **parameters})


def warmed(graph, node, start_s=100.0):
    """Bring a node to labelling a clean stream; return the next stamp."""
    end = graph.fill(node, start_s, node.core.spec.window_seconds + 0.5)
    assert graph.spin_until(lambda: graph.stamped)
    return end


def missing_total(node):
    return sum(v for k, v in node.core.counts.items() if k.startswith('missing_'))


def test_both_grippers_silent_while_poses_arrive_stops_the_labels_with_an_error(graph):
    node = start(graph, staleness_limit=0.3)
    t = warmed(graph, node)
    labelled = len(graph.stamped)
    t = graph.fill(node, t, 1.5, gripper=None)  # poses only, for 1.5 s of stamps
    graph.spin_until(lambda: False, 0.1)
    stamps = [m.stamp.sec + m.stamp.nanosec * 1e-9 for m in graph.stamped[labelled:]]
    assert len(stamps) <= 0.3 * RATE + 1  # labels stop once the limit has passed
    assert graph.spin_until(
        lambda: graph.diagnostics[-1].status[0].level == ERROR
        and 'gripper is silent' in graph.diagnostics[-1].status[0].message,
        3.0,
    )
    labelled = len(graph.stamped)
    graph.fill(node, t, 0.5)  # grippers back: labels back at once, under a WARN naming the silence
    assert graph.spin_until(lambda: len(graph.stamped) > labelled, 3.0)
    assert graph.spin_until(
        lambda: graph.diagnostics[-1]
        .status[0]
        .message.startswith(
            'labelled over an outage (a 1.5 s silence of the left gripper; a 1.5 s silence of the '
            'right gripper): the windows hold it'
        ),
        3.0,
    )
    assert graph.diagnostics[-1].status[0].level == WARN


def test_a_message_stamped_zero_on_every_topic_is_rejected_and_resets_nothing(graph):
    node = start(graph)
    t = warmed(graph, node)
    missing = missing_total(node)
    seen = len(graph.diagnostics)
    for arm in ('left', 'right'):
        graph.send(arm, 0.0, core=node.core)
    labelled = len(graph.stamped)
    graph.fill(node, t, 0.5)
    assert len(graph.stamped) >= labelled + 0.5 * RATE - 1  # labelling never paused
    counts = node.core.counts
    assert sum(v for k, v in counts.items() if k.startswith('rejected_unset_stamp')) == 4
    assert counts['resets'] == 0 and missing_total(node) == missing
    assert graph.heard(lambda status: 'unset_stamp' in status.message, since=seen)
    # clears next period
    assert graph.spin_until(lambda: graph.diagnostics[-1].status[0].level == OK, 3.0)


def test_a_single_message_an_hour_ahead_is_an_outlier_and_the_counters_stay_true(graph):
    node = start(graph)
    t = warmed(graph, node)
    for arm in ('left', 'right'):
        graph.send(arm, t + 3600.0, core=node.core)
    graph.fill(node, t, 0.5)
    counts = node.core.counts
    assert sum(v for k, v in counts.items() if k.startswith('rejected_stamp_outlier')) == 4
    assert counts['resets'] == 0 and counts['time_jumps'] == 0 and missing_total(node) == 0


def test_every_input_stepping_forward_by_hours_is_one_counted_jump_then_labels_resume(graph):
    node = start(graph)
    t = warmed(graph, node)
    t = graph.fill(node, t + 3 * 3600.0, node.core.spec.window_seconds + 1.0)
    assert node.core.counts['time_jumps'] == 1 and missing_total(node) == 0
    assert graph.spin_until(lambda: graph.stamped[-1].stamp.sec > 3 * 3600)


@pytest.mark.parametrize(
    'reading, why',
    [
        (1e9, 'out_of_range'),
        (-1e9, 'out_of_range'),
        (float('inf'), 'nonfinite'),
        (float('nan'), 'nonfinite'),
    ],
)
def test_absurd_gripper_readings_are_rejected_and_counted_not_clipped(graph, reading, why):
    node = start(graph)
    t = warmed(graph, node)
    opening = node.core.opening['left']
    seen = len(graph.diagnostics)
    graph.send('left', t, gripper=(reading,), core=node.core)
    assert (
        node.core.counts[f'rejected_{why}_left_gripper'] == 1
        and node.core.opening['left'] == opening
    )
    assert graph.heard(lambda status: f'{why}_left_gripper: 1' in status.message, since=seen)


@pytest.mark.parametrize(
    'position, why',
    [
        ((1e6, 0.0, 0.0), 'implausible_position'),
        ((300.0, 20.0, 100.0), 'implausible_position'),  # millimetres
        ((float('inf'), 0.0, 0.0), 'nonfinite'),
    ],
)
def test_absurd_positions_are_rejected_and_counted(graph, position, why):
    node = start(graph)
    t = warmed(graph, node)
    labelled = len(graph.stamped)
    graph.send('left', t, position=position, core=node.core)
    assert node.core.counts[f'rejected_{why}_left_pose'] == 1
    graph.spin_until(lambda: False, 0.1)
    assert len(graph.stamped) == labelled  # no label from a refused pose


def test_poses_in_another_frame_are_labelled_under_a_warning_that_names_the_channel(graph):
    node = start(graph)
    t = warmed(graph, node, 100.0)
    seen = len(graph.diagnostics)
    graph.fill(node, t, 1.0, position=(1.3, 0.0, 0.1))  # a metre off the training workspace in x
    assert graph.heard(
        lambda status: 'unlike the training data: left_x' in status.message
        and status.level == WARN,
        since=seen,
    )


def test_bytes_that_are_not_the_inputs_type_are_rejected_and_the_labels_go_on(graph):
    node = start(graph)
    t = warmed(graph, node)
    good = serialize_message(PoseStamped())
    graph.pose_pub['left'].publish(b'\x00\x07' + good[2:])  # another CDR representation
    graph.pose_pub['left'].publish(good[:20])  # cut short
    assert graph.spin_until(lambda: node.core.counts['rejected_undecodable_left_pose'] == 2)
    labelled = len(graph.stamped)
    graph.fill(node, t, 0.5)
    assert graph.spin_until(lambda: len(graph.stamped) > labelled)

    def told() -> list:
        return [d.status[0] for d in graph.diagnostics if 'undecodable' in d.status[0].message]

    assert graph.spin_until(lambda: told(), 3.0)
    assert all(status.level == WARN for status in told())
    values = {kv.key: kv.value for kv in graph.diagnostics[-1].status[0].values}
    assert values['rejected_undecodable_left_pose'] == '2'


def test_joint_states_of_100000_joints_are_refused_unread_and_diagnostics_keep_their_period(
    graph,
):
    """Before, each took 30 ms to read: at 100 Hz the node fell behind, /diagnostics went quiet."""
    node = start(graph, diagnostics_period=0.5)
    warmed(graph, node)
    huge = serialize_message(JointState(name=['j'] * 100_000, position=[0.5]))
    sent = time.time_ns()
    for _ in range(100):  # 1 s of them at 100 Hz on the left gripper
        graph.gripper_pub['left'].publish(huge)
        graph.spin_until(lambda: False, 0.01)
    graph.spin_until(lambda: False, 1.5)
    heard = sorted(t for t, m in graph.published if isinstance(m, DiagnosticArray) and t > sent)
    gaps = np.diff([sent, *heard]) * 1e-9
    assert len(heard) >= 4 and gaps.max() < 1.0, gaps
    assert node.core.counts['rejected_undecodable_left_gripper'] >= 90


def test_a_burst_beyond_the_queue_is_counted_lost_exactly_and_called_overload(graph):
    node = start(graph, input_depth=5, diagnostics_period=0.5)
    t = warmed(graph, node)
    burst = 80  # 4 s of stamps, 16 queues' worth
    received = dict(node.core.counts)
    for i in range(burst):
        for arm in ('left', 'right'):
            graph.send(arm, t + i / RATE)  # as fast as the probe can publish
    graph.spin_until(lambda: False, 1.0)
    for arm in ('left', 'right'):
        for kind in ('pose', 'gripper'):
            got = node.core.counts[f'received_{arm}_{kind}'] - received.get(
                f'received_{arm}_{kind}', 0
            )
            lost = node.core.counts[f'lost_{arm}_{kind}']
            assert got < burst and lost == burst - got, (arm, kind, got, lost)
            # the gap rule did not give up
            assert node.core.counts[f'missing_{arm}_{kind}'] >= 0.9 * lost
    assert any('overloaded' in d.status[0].message for d in graph.diagnostics)


def test_a_second_publisher_coming_and_going_counts_no_loss_that_did_not_happen(graph):
    node = start(graph)
    t = warmed(graph, node)  # one publisher per topic: its sequence numbers count losses
    intruder = graph.add(Node('intruder', context=graph.context))
    extra = intruder.create_publisher(JointState, '/desk/left/gripper', qos_profile_sensor_data)
    assert graph.spin_until(
        lambda: node.subscriptions_by_input['left', 'gripper'].get_publisher_count() == 2, 5.0
    )
    t = graph.fill(node, t, 2.0)  # the probe goes on alone while the intruder is matched
    intruder.destroy_publisher(extra)
    assert graph.spin_until(
        lambda: node.subscriptions_by_input['left', 'gripper'].get_publisher_count() == 1, 5.0
    )
    graph.fill(node, t, 0.5)
    assert node.core.counts['lost_left_gripper'] == 0


def test_one_sender_out_of_stamp_order_beside_an_idle_publisher_is_neither_lost_nor_two(graph):
    """Sequence numbers are judged in the order a queue received them, not the batch's stamps."""
    node = start(graph)
    t = warmed(graph, node)
    intruder = graph.add(Node('intruder', context=graph.context))
    intruder.create_publisher(PoseStamped, '/desk/left/pose', qos_profile_sensor_data)  # idle
    assert graph.spin_until(
        lambda: node.subscriptions_by_input['left', 'pose'].get_publisher_count() == 2, 5.0
    )
    sent = 0
    for i in range(40):  # four ticks a batch: nothing spins the node between them
        for arm in ('right', 'left'):
            graph.send(arm, t + i / RATE)
        graph.send('left', t + i / RATE - 0.05, gripper=None)  # right after it, 50 ms older
        sent += 1
        if i % 4 == 3:
            graph.spin_until(lambda: False, 0.05)
    graph.spin_until(lambda: False, 0.5)
    counts = node.core.counts
    assert counts['rejected_interleaved_publishers_left_pose'] == 0
    assert sum(v for k, v in counts.items() if k.startswith('lost_')) == 0
    assert len(graph.stamped) > sent / 2  # labelled all along


def test_settable_parameters_take_effect_and_the_others_refuse_with_a_reason(graph):
    node = start(graph)
    results = node.set_parameters(
        [Parameter('staleness_limit', value=2.0), Parameter('gripper_open', value=2.0)]
    )
    assert all(r.successful for r in results)
    assert node.core.staleness_limit_s == 2.0 and node.core.gripper_range == (0.0, 2.0)
    refused = {
        'model': Parameter('model', value='/tmp/other.json'),
        'window_seconds': Parameter('window_seconds', value=1.0),
        'left_pose_topic': Parameter('left_pose_topic', value='/elsewhere'),
        'staleness_limit': Parameter('staleness_limit', value=-1.0),
        'gripper_closed': Parameter('gripper_closed', value=2.0),  # would equal gripper_open
    }
    for name, parameter in refused.items():
        result = node.set_parameters([parameter])[0]
        assert not result.successful and result.reason, name
    assert node.core.staleness_limit_s == 2.0 and node.core.gripper_range == (0.0, 2.0)


def run_installed(*args):
    return subprocess.run(
        [str(recognizer_executable()), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id())),
    )


def test_help_prints_usage_with_every_parameter_and_starts_nothing():
    done = run_installed('--help')
    assert done.returncode == 0 and 'usage: ros2 run desk_ros recognizer' in done.stdout
    assert all(
        name in done.stdout
        for name in ('staleness_limit', 'gripper_open', 'input_depth', 'read-only')
    )


@pytest.mark.parametrize(
    'parameter',
    [
        'staleness_limit:=abc',
        'staleness_limit:=99.0',
        'input_depth:=0',
        'trigger:=sometimes',
        'left_pose_topic:=not a topic',
    ],
)
def test_bad_parameters_at_start_exit_2_with_a_message_not_a_traceback(parameter):
    done = run_installed('--ros-args', '-p', parameter)
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr and 'recognizer: ' in done.stderr


def test_an_empty_model_path_is_named_as_such():
    done = run_installed('--ros-args', '-p', "model:=''")
    assert done.returncode == 2 and 'Traceback' not in done.stderr
    assert 'the model path is empty: name a model manifest (.json)' in done.stderr


@pytest.mark.parametrize(
    'arguments, said',
    [
        (('-p', 'model:='), "parameter override rule: '-p model:='"),
        (('-p', 'left_pose_topic:='), "parameter override rule: '-p left_pose_topic:='"),
        (('-r', '__ns:=bad//ns'), "remap rule: '-r __ns:=bad//ns'"),
        (('--params-file', '/nonexistent.yaml'), "params file: '--params-file /nonexistent"),
        (('--log-level', 'nonsense'), "log level: '--log-level nonsense'"),
    ],
)
def test_a_command_line_rcl_cannot_parse_exits_2_naming_the_rule(arguments, said):
    done = run_installed('--ros-args', *arguments)
    assert done.returncode == 2, done.stderr
    assert 'Traceback' not in done.stderr
    assert 'recognizer: bad ROS arguments: ' in done.stderr and said in done.stderr
    assert ', at /' not in done.stderr  # rcl's source locations are not the user's business


def test_classes_are_the_models_and_a_params_file_that_sets_others_is_refused(tmp_path):
    params = tmp_path / 'classes.yaml'
    eight = ', '.join(f'S{k}' for k in range(1, 9))
    params.write_text(f'/**:\n  ros__parameters:\n    classes: [{eight}]\n')
    done = run_installed('--ros-args', '--params-file', str(params))
    assert done.returncode == 2 and 'Traceback' not in done.stderr
    assert 'classes is read-only' in done.stderr and 'S1,S2,S3,S4,S5,S6,S7' in done.stderr


def source_checkout(folder: Path) -> Path:
    """Copy the checkout's package sources and models into ``folder`` (not built)."""
    for part in ('desk_ros', 'models', 'resource', 'bags', 'config', 'launch'):
        shutil.copytree(ROOT / part, folder / part, ignore=shutil.ignore_patterns('*.so'))
    for part in ('setup.py', 'setup.cfg', 'package.xml'):
        shutil.copy(ROOT / part, folder / part)
    return folder


def test_the_node_starts_from_a_source_checkout_without_an_ament_index(tmp_path):
    checkout = source_checkout(tmp_path / 'desk_ros_src')
    env = {k: v for k, v in os.environ.items() if k not in ('AMENT_PREFIX_PATH', 'PYTHONPATH')}
    code = 'from desk_ros.core.model import default_model_path; print(default_model_path())'
    run = {'capture_output': True, 'text': True, 'env': env, 'timeout': 120, 'cwd': checkout}
    unbuilt = subprocess.run([sys.executable, '-c', code], **run)
    assert unbuilt.returncode == 2 and 'setup.py build_ext --inplace' in unbuilt.stderr
    assert len(unbuilt.stderr.strip().splitlines()) == 1, unbuilt.stderr  # no traceback
    # the node itself, from the sources with an explicit model: the same one line
    node = [sys.executable, '-m', 'desk_ros.recognizer', '--ros-args', '-p', 'model:=x.json']
    started = subprocess.run(node, **run)
    assert started.returncode == 2 and started.stderr.strip().splitlines() == [
        unbuilt.stderr.strip()
    ]

    # the build step the error names, then the same import finds the checkout's own model
    build = [sys.executable, 'setup.py', '--quiet', 'build_ext', '--inplace']
    assert subprocess.run(build, **run).returncode == 0
    done = subprocess.run([sys.executable, '-c', code], **run)
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == checkout / 'models' / 'yumi_online.json'


def test_sigterm_under_load_exits_0_without_a_publish_error():
    """Stop the node as systemd and docker do, with SIGTERM, while input floods it."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    flood = subprocess.Popen(
        [sys.executable, '-c', FLOOD], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )
    try:
        for _ in range(3):
            node = subprocess.Popen(
                [str(recognizer_executable()), '--ros-args', '-p', 'diagnostics_period:=0.1'],
                env=env,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                text=True,
            )
            time.sleep(6.0)  # started, subscribed, labelling the flood
            node.send_signal(signal.SIGTERM)
            output, _ = node.communicate(timeout=30)
            assert node.returncode == 0, output
            assert 'Traceback' not in output and 'Failed to publish' not in output, output
    finally:
        flood.kill()
        flood.wait()


# publishes both arms' grippers and poses as fast as it can, on a 100 Hz stamp clock
FLOOD = """
import itertools, rclpy
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from rclpy.qos import qos_profile_sensor_data
rclpy.init()
node = rclpy.create_node('flood')
kinds = {'gripper': JointState, 'pose': PoseStamped}
pubs = {(a, k): node.create_publisher(kinds[k], f'/desk/{a}/{k}', qos_profile_sensor_data)
        for a in ('left', 'right') for k in kinds}
for i in itertools.count():
    sec, nsec = divmod(1_000_000_000_000 + i * 10_000_000, 1_000_000_000)
    for (a, k), pub in pubs.items():
        msg = PoseStamped() if k == 'pose' else JointState(position=[0.5])
        msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
        if k == 'pose':
            msg.pose.position.x = 0.3 + 0.01 * (i % 100) / 100
            msg.pose.orientation.w = 1.0
        pub.publish(msg)
"""


def test_an_input_that_never_arrives_is_an_error_naming_its_topic_and_the_type_it_has(
    graph, monkeypatch, capfd
):
    """A wrong message type on an input (or a remapping typo) is an ERROR, not a wait."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import String

    import desk_ros.core.diagnosis as diagnosis_module
    import desk_ros.ros.node as node_module

    monkeypatch.setattr(diagnosis_module, 'NEVER_ARRIVED_S', 1.0)
    elsewhere = Context()  # another participant: the probe publishes poses on that name
    rclpy.init(context=elsewhere, domain_id=graph.domain_id)
    other = Node('wrong_type', context=elsewhere)
    wrong = other.create_publisher(String, '/desk/right/pose', 10)
    graph.add(
        node_module.RecognizerNode(
            context=graph.context,
            parameter_overrides=[
                Parameter('diagnostics_period', value=0.2),
                Parameter('left_gripper_topic', value='desk/left/griper'),
            ],
        )
    )
    assert graph.spin_until(lambda: len(graph.diagnostics) > 0)

    def says(text: str) -> bool:
        return graph.diagnostics and text in graph.diagnostics[-1].status[0].message

    assert graph.spin_until(lambda: says('since start'), 10.0)
    status = graph.diagnostics[-1].status[0]
    assert status.level == b'\x02'
    assert 'no right pose on /desk/right/pose' in status.message
    assert 'published as std_msgs/msg/String' in status.message
    assert 'no left gripper on /desk/left/griper' in status.message
    assert 'nobody publishes it' in status.message
    other.destroy_node()
    rclpy.try_shutdown(context=elsewhere)
    assert wrong is not None
    console = [line for line in capfd.readouterr().err.splitlines() if '[ERROR]' in line]
    assert any('no left gripper on /desk/left/griper' in line for line in console)


@pytest.mark.parametrize('arm', ['left', 'right'])
def test_a_gripper_that_never_arrives_while_its_poses_do_is_named(graph, arm):
    node = start(graph)
    for i in range(int(2 * RATE)):
        for side in ('left', 'right'):
            graph.send(side, 100.0 + i / RATE, gripper=None if side == arm else (0.5,))
        graph.spin_until(lambda: False, 0.01)
    named = (
        f'window not full: no {arm} gripper reading yet'
        if arm != node.core.reference_arm  # the reference arm's poses would trigger a window
        else f'no gripper reading yet for the {arm} arm'
    )
    status = graph.heard(lambda s: named in s.message, timeout=5.0)
    assert status is not None, [d.status[0].message for d in graph.diagnostics[-3:]]
    assert 'less than' not in status.message and 'no input yet' not in status.message


def test_every_reference_pose_refused_is_an_error_not_classifying(graph):
    """Poses in millimetres on the left (reference) arm: nothing triggers a label, and it says so.

    Before, the status stayed WARN "classifying" for good: nothing re-evaluates the window; and
    then the first period of the refusal, which held accepted poses too, said WARN. From the
    staleness limit into the refusal on, every status says ERROR, the first at once.
    """
    node = graph.start_recognizer()  # a period of 1 s: longer than the staleness limit
    t = graph.fill(node, 300.0, node.core.spec.window_seconds + 0.5)
    assert graph.spin_until(lambda: graph.stamped)
    labelled = len(graph.stamped)
    began = time.time_ns()
    for i in range(40):  # 2 s of the left arm in millimetres, the right arm as before, in time
        graph.send('left', t + i / graph.RATE, position=(300.0, 0.0, 100.0), core=node.core)
        graph.send('right', t + i / graph.RATE, core=node.core)
        graph.spin_until(lambda: False, 1 / graph.RATE)
    ended = time.time_ns()
    due = began + (node.core.staleness_limit_s + 0.15) * 1e9  # a message's way, a spin's length
    during = [
        msg.status[0]
        for sent, msg in graph.published
        if isinstance(msg, DiagnosticArray) and due <= sent <= ended
    ]
    assert during, 'no status while the poses were refused'
    assert all(s.level == b'\x02' for s in during), [s.message for s in during]
    assert 'every left pose of the last' in during[0].message
    assert 'implausible_position' in during[0].message
    first = min(
        sent
        for sent, msg in graph.published
        if isinstance(msg, DiagnosticArray) and sent >= began and msg.status[0].level == b'\x02'
    )
    assert (first - began) * 1e-9 < node.core.staleness_limit_s + 0.3  # not at the next period
    assert len(graph.stamped) == labelled  # silent, and saying why


def test_two_publishers_sending_on_one_input_stop_the_labels_and_say_so(graph):
    """Two sources on the left pose, stamps 5 ms apart: before, 19 % of labels differed, OK."""
    node = start(graph)
    t = warmed(graph, node)
    labelled = len(graph.stamped)
    twin = graph.add(Node('twin', context=graph.context))
    second = twin.create_publisher(PoseStamped, '/desk/left/pose', qos_profile_sensor_data)
    assert graph.spin_until(
        lambda: node.subscriptions_by_input['left', 'pose'].get_publisher_count() == 2, 5.0
    )
    for i in range(40):
        stamp = t + i / graph.RATE
        graph.send('right', stamp)
        graph.send('left', stamp)
        other = PoseStamped()
        other.header.stamp.sec, other.header.stamp.nanosec = sec_nanosec(stamp + 0.005)
        other.pose.position.x, other.pose.orientation.w = 0.35, 1.0
        second.publish(other)
        graph.spin_until(lambda: False, 0.01)
    assert graph.spin_until(
        lambda: 'publishers send on' in graph.diagnostics[-1].status[0].message
    )
    status = graph.diagnostics[-1].status[0]
    assert status.level == b'\x02' and '2 publishers send on /desk/left/pose' in status.message
    assert node.core.counts['rejected_interleaved_publishers_left_pose'] > 0
    assert len(graph.stamped) - labelled <= 1  # at most the probe's first, before the twin's


def stamps_of(messages) -> list:
    return [m.stamp.sec + m.stamp.nanosec * 1e-9 for m in messages]


def test_an_arm_far_slower_than_in_training_stops_the_labels_with_an_error(graph):
    """Right at 5 Hz, left at the graph's rate (the model learnt YuMi's 10 Hz on both).

    Before, with left at 100 Hz, 5 % of the labels differed from a clean node's, under OK.
    """
    node = start(graph)
    t = warmed(graph, node)
    labelled = len(graph.stamped)
    for i in range(int(3.0 * RATE)):
        stamp = t + i / RATE
        if i % int(RATE / 5) == 0:
            graph.send('right', stamp, core=node.core)
        graph.send('left', stamp, core=node.core)
    # labels stop once most of the right arm's last 9 steps are 5 Hz ones: within a second
    assert max(stamps_of(graph.stamped[labelled:])) < t + 1.0
    assert node.core.counts['skipped_sparse_input'] >= 2.0 * RATE
    # a warning while the sparse windows last less than the staleness limit, then an error (the
    # node may publish the warning first when it takes the burst later than it was sent)
    assert graph.spin_until(
        lambda: graph.diagnostics[-1].status[0].level == ERROR
        and 'arrives every' in graph.diagnostics[-1].status[0].message
    )
    status = graph.diagnostics[-1].status[0]
    assert status.message.startswith('the right arm arrives every 0.200 s (median of its last 9')


def test_after_an_outage_labels_resume_once_the_windows_no_longer_hold_it(graph):
    """5 s without the right pose: before, labels resumed at once and 29 of 401 differed, OK.

    The shipped model's training windows held steps of up to 4.43 s.
    """
    node = start(graph)
    t = warmed(graph, node)
    t = graph.fill(node, t, 5.0, arms=('left',))  # the right arm silent: stale, an error
    assert graph.spin_until(lambda: 'is stale' in graph.diagnostics[-1].status[0].message)
    resumed = t
    labelled = len(graph.stamped)
    longest = max([node.core.spec.window_seconds] + [s for s, _ in node.core.spec.extra_windows])
    t = graph.fill(node, t, longest - 0.5)  # both arms again: the longest window holds the gap
    assert graph.spin_until(
        lambda: 'longer than any training window held' in graph.diagnostics[-1].status[0].message
    )
    status = graph.diagnostics[-1].status[0]
    assert status.level == WARN and 'the right arm has a 5.0' in status.message
    assert len(graph.stamped) == labelled
    t = graph.fill(node, t, 1.0)
    assert graph.spin_until(lambda: len(graph.stamped) > labelled)
    assert min(stamps_of(graph.stamped[labelled:])) >= resumed + longest - 1 / RATE
    # labelled, under a WARN while the task decoder may remember the outage (at most
    # RESTART_GAP_S on this unchanging stream) and confirmed labels rest on it
    assert graph.spin_until(
        lambda: 'labelled over an outage' in graph.diagnostics[-1].status[0].message
    )
    graph.fill(node, t, RESTART_GAP_S + node.core.outage.lag_s + 0.5)
    assert graph.spin_until(lambda: graph.diagnostics[-1].status[0].level == OK)
