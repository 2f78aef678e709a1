# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Two robots, two recognizers, one DDS graph: each in its namespace hears only its own robot."""

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rosgraph import Graph
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from desk_ros.core.stamps import stamp_key
from desk_ros.ros.node import RecognizerNode

pytestmark = pytest.mark.runtime
RATE = Graph.RATE
ROBOTS = {
    'robot1': 0.0,
    'robot2': 0.2,
}  # each robot's workspace offset in y (m), to tell their input apart


def test_two_recognizers_in_two_namespaces_each_hear_only_their_own_robot(graph):
    nodes = {
        ns: graph.add(
            RecognizerNode(context=graph.context, namespace=f'/{ns}', parameter_overrides=[])
        )
        for ns in ROBOTS
    }
    probe = graph.probe
    pubs = {
        (ns, arm, kind): probe.create_publisher(
            PoseStamped if kind == 'pose' else JointState,
            f'/{ns}/desk/{arm}/{kind}',
            qos_profile_sensor_data,
        )
        for ns in ROBOTS
        for arm in ('left', 'right')
        for kind in ('pose', 'gripper')
    }
    labels = {ns: [] for ns in ROBOTS}
    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    for ns in ROBOTS:
        probe.create_subscription(String, f'/{ns}/recognizer/surgeme', labels[ns].append, reliable)
    assert graph.spin_until(
        lambda: all(p.get_subscription_count() == 1 for p in pubs.values()), 20.0
    )
    window = nodes['robot1'].core.spec.window_seconds
    ticks = int((window + 1.0) * RATE)
    for i in range(ticks):  # robot1 runs the whole time, robot2 only half of it
        for ns, offset in ROBOTS.items():
            if ns == 'robot2' and i >= ticks // 2:
                continue
            sec, nsec = divmod(stamp_key(100.0 + i / RATE), 1_000_000_000)
            for arm in ('left', 'right'):
                joint = JointState(position=[0.5])
                pose = PoseStamped()
                pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
                    0.35,
                    offset,
                    0.07,
                )
                pose.pose.orientation.w = 1.0
                for msg in (joint, pose):
                    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
                pubs[ns, arm, 'gripper'].publish(joint)
                pubs[ns, arm, 'pose'].publish(pose)
        graph.spin_until(lambda: False, 0.005)
    graph.spin_until(lambda: nodes['robot1'].core.counts['received_left_pose'] == ticks, 10.0)
    assert {ns: node.core.counts['received_left_pose'] for ns, node in nodes.items()} == {
        'robot1': ticks,
        'robot2': ticks // 2,
    }
    assert graph.spin_until(lambda: len(labels['robot1']) > 0)
    assert labels['robot2'] == []  # its window never filled: it heard nothing of robot1
    expected = {'robot1/recognizer: surgeme recognition', 'robot2/recognizer: surgeme recognition'}
    assert graph.spin_until(
        lambda: expected <= {s.name for d in graph.diagnostics for s in d.status}, 5.0
    )
    # each node's status names its robot (a status of some other node on the domain is not theirs)
    assert {
        s.name: s.hardware_id for d in graph.diagnostics for s in d.status if s.name in expected
    } == {name: name.split('/')[0] for name in expected}
