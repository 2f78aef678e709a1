# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A real DDS graph for tests: an isolated domain on localhost, a probe node and helpers."""

from __future__ import annotations

import os
import time

from diagnostic_msgs.msg import DiagnosticArray
from domains import next_domain_id
from geometry_msgs.msg import PoseStamped
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Header, String

from desk_ros.core.inputs import input_topic
from desk_ros.core.stamps import sec_nanosec
from desk_ros.ros.node import RecognizerNode

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


class Graph:
    """One rclpy context on its own domain, with a probe that talks to the node under test."""

    RATE = 20.0  # Hz of the stamps :meth:`fill` sends

    def __init__(self, topics: dict | None = None, node_name: str = 'recognizer'):
        self.domain_id = next_domain_id()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.probe = Node('probe', context=self.context)
        self.executor.add_node(self.probe)
        topics = topics or {}
        self.pose_pub = {
            arm: self.probe.create_publisher(
                PoseStamped,
                topics.get(f'{arm}_pose', '/' + input_topic(arm, 'pose')),
                qos_profile_sensor_data,
            )
            for arm in ('left', 'right')
        }
        self.gripper_pub = {
            arm: self.probe.create_publisher(
                JointState,
                topics.get(f'{arm}_gripper', '/' + input_topic(arm, 'gripper')),
                qos_profile_sensor_data,
            )
            for arm in ('left', 'right')
        }
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.labels, self.probabilities, self.stamped, self.diagnostics = [], [], [], []
        self.probe.create_subscription(
            String, f'/{node_name}/surgeme', self.labels.append, reliable
        )
        self.probe.create_subscription(
            Float32MultiArray,
            f'/{node_name}/surgeme_probabilities',
            self.probabilities.append,
            reliable,
        )
        # (source timestamp ns, message) of every stamped label and diagnostics array, in the
        # order the node published them: which status was in force when a label went out
        self.published = []
        self.probe.create_subscription(
            Header, f'/{node_name}/surgeme_stamped', self._heard_label, reliable
        )
        self.estimates, self.confirmed = [], []
        self.probe.create_subscription(
            JointState, f'/{node_name}/surgeme_estimate', self.estimates.append, reliable
        )
        self.probe.create_subscription(
            JointState, f'/{node_name}/surgeme_confirmed', self.confirmed.append, reliable
        )
        self.probe.create_subscription(
            DiagnosticArray, '/diagnostics', self._heard_diagnostics, reliable
        )
        self.nodes = []

    def _heard_label(self, msg: Header, info: dict) -> None:
        self.stamped.append(msg)
        self.published.append((info['source_timestamp'], msg))

    def _heard_diagnostics(self, msg: DiagnosticArray, info: dict) -> None:
        self.diagnostics.append(msg)
        self.published.append((info['source_timestamp'], msg))

    def labels_with_status(self) -> list[tuple[float, str, int]]:
        """Return (stamp, label, level in force) of every stamped label, in publishing order.

        The level in force is the newest /diagnostics level the node published before the
        label (by the writers' source timestamps); -1 before the first.
        """
        level, labelled = -1, []
        for _, msg in sorted(self.published, key=lambda item: item[0]):
            if isinstance(msg, DiagnosticArray):
                level = msg.status[0].level[0]
            else:
                labelled.append((msg.stamp.sec + msg.stamp.nanosec * 1e-9, msg.frame_id, level))
        return labelled

    def heard(self, predicate, since: int = 0, timeout: float = 10.0):
        """Return the first recognizer status since ``since`` that ``predicate`` accepts.

        ``since`` is an index into :attr:`diagnostics`; spins up to ``timeout``, else None.
        A warning about one period is in that period's message only: on a busy machine the
        next message may already have come by the time a test looks at the newest.
        """
        found = []

        def look() -> bool:
            found[:] = [d.status[0] for d in self.diagnostics[since:] if predicate(d.status[0])]
            return bool(found)

        self.spin_until(look, timeout)
        return found[0] if found else None

    def said(self, key: str, value: str) -> bool:
        """Return True when some /diagnostics message heard so far holds ``key`` = ``value``."""
        return any(
            kv.key == key and kv.value == value
            for d in self.diagnostics
            for kv in d.status[0].values
        )

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_until(self, condition, timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def wait_connected(self, timeout: float = 20.0) -> None:
        ok = self.spin_until(
            lambda: all(
                p.get_subscription_count() > 0
                for p in list(self.pose_pub.values()) + list(self.gripper_pub.values())
            ),
            timeout,
        )
        assert ok, 'the node under test never subscribed to the input topics'
        self.spin_until(lambda: False, 0.3)

    def send(
        self,
        arm: str,
        stamp: float,
        position=(0.3, 0.0, 0.1),
        quaternion=(0.0, 0.0, 0.0, 1.0),
        gripper=(0.5,),
        core=None,
    ) -> None:
        """Publish a gripper reading (none when ``gripper`` is None), then a pose.

        With ``core``, wait until the node has them.
        """
        sec, nsec = sec_nanosec(stamp)
        if gripper is not None:
            joint = JointState(name=[f'{arm}_gripper'], position=[float(v) for v in gripper])
            joint.header.stamp.sec, joint.header.stamp.nanosec = sec, nsec
            self._deliver(self.gripper_pub[arm], joint, core, f'received_{arm}_gripper')
        pose = PoseStamped()
        pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nsec
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = map(float, position)
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = map(float, quaternion)
        self._deliver(self.pose_pub[arm], pose, core, f'received_{arm}_pose')

    def start_recognizer(self, **parameters):
        """Start a recognizer with these parameter overrides, in the graph, heard by the probe."""
        node = self.add(
            RecognizerNode(
                context=self.context,
                parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()],
            )
        )
        self.wait_connected()
        return node

    def fill(self, node, start_s: float, seconds: float, arms=('left', 'right'), **pose) -> float:
        """Deliver ``seconds`` of samples at :attr:`RATE` from ``start_s``; return the next."""
        ticks = int(round(seconds * self.RATE))
        for i in range(ticks):
            for arm in arms:
                self.send(arm, start_s + i / self.RATE, core=node.core, **pose)
        return start_s + ticks / self.RATE

    def _deliver(self, publisher, msg, core, counter: str) -> None:
        before = core.counts[counter] if core is not None else 0
        publisher.publish(msg)
        if core is not None:
            assert self.spin_until(lambda: core.counts[counter] > before, 5.0), (
                f'the node never received a message on {publisher.topic_name}'
            )

    def close(self) -> None:
        for node in self.nodes:
            node.destroy_node()
        self.probe.destroy_node()
        rclpy.try_shutdown(context=self.context)
