# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The recognizer node's outputs: a recognition's topics and the diagnostics status."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Header, MultiArrayDimension, String

from desk_ros.core.diagnosis import Diagnosis
from desk_ros.core.labelling import Recognition
from desk_ros.core.stamps import sec_nanosec

__all__ = ['Outputs', 'reliable_publisher']


def reliable_publisher(node: Node, msg_type: type, topic: str, depth: int = 10) -> Publisher:
    """Create a reliable publisher without rclpy's default QoS-mismatch event handlers.

    Each handler is a waitable the executor adds to its wait set on every wake-up, a cost
    paid per input message at kHz rates; a subscriber asking for incompatible QoS is told
    so by its own side's handler.
    """
    return node.create_publisher(
        msg_type,
        topic,
        QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE),
        event_callbacks=PublisherEventCallbacks(use_default_callbacks=False),
    )


class Outputs:
    """Publishes each recognition on the node's topics and each diagnosis on /diagnostics.

    ``classes``: the model's, the order of the probabilities; ``hardware_id``: the robot the
    diagnostics are about.
    """

    def __init__(self, node: Node, classes: list[str], hardware_id: str):
        self.node = node
        self.classes = classes
        self.class_layout = [
            MultiArrayDimension(label=','.join(classes), size=len(classes), stride=len(classes))
        ]
        self.label = reliable_publisher(node, String, '~/surgeme')
        self.probabilities = reliable_publisher(node, Float32MultiArray, '~/surgeme_probabilities')
        self.estimate = reliable_publisher(node, JointState, '~/surgeme_estimate')
        self.confirmed = reliable_publisher(node, JointState, '~/surgeme_confirmed')
        self.stamped = reliable_publisher(node, Header, '~/surgeme_stamped')  # deprecated
        self.raw = reliable_publisher(node, String, '~/surgeme_raw')
        self.segment_events = reliable_publisher(node, String, '~/segment_events', depth=100)
        self.diagnostics = reliable_publisher(node, DiagnosticArray, '/diagnostics')
        # diagnostic_updater's layout: '<node name>: <task>', the fully qualified name so that two
        # recognizers in two namespaces read apart in rqt_robot_monitor
        self.diagnostic_name = (
            f'{node.get_fully_qualified_name().lstrip("/")}: surgeme recognition'
        )
        self.hardware_id = hardware_id

    def publish(self, result: Recognition) -> float:
        """Publish a recognition: label, estimate, probabilities, raw label, events, confirmed.

        Returns when (``time.perf_counter``) the label's own topics had gone out.
        """
        self.label.publish(String(data=result.label))
        probabilities = result.probabilities.tolist()
        estimate = self._estimate(result.stamp, probabilities)
        self.estimate.publish(estimate)
        self.stamped.publish(Header(frame_id=result.label, stamp=estimate.header.stamp))
        proba = Float32MultiArray(data=probabilities)
        proba.layout.dim = self.class_layout
        self.probabilities.publish(proba)
        self.raw.publish(String(data=self.classes[result.raw_index]))
        labelled = time.perf_counter()
        for event in result.events:
            self.segment_events.publish(String(data=event.to_json()))
        for confirmed in result.confirmed:
            self.confirmed.publish(
                self._estimate(confirmed.stamp, confirmed.probabilities.tolist())
            )
        return labelled

    def publish_diagnosis(self, diagnosis: Diagnosis) -> None:
        """Publish a diagnosis as the node's one status on /diagnostics, stamped now."""
        status = DiagnosticStatus(
            level=bytes([int(diagnosis.health)]),
            name=self.diagnostic_name,
            hardware_id=self.hardware_id,
            message=diagnosis.message,
            values=[KeyValue(key=k, value=v) for k, v in diagnosis.values.items()],
        )
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.node.get_clock().now().to_msg()
        self.diagnostics.publish(array)

    def _estimate(self, stamp: float, probabilities: list[float]) -> JointState:
        """Return the class probabilities of the frame stamped ``stamp``, classes as names."""
        estimate = JointState(name=self.classes, position=probabilities)
        estimate.header.stamp.sec, estimate.header.stamp.nanosec = sec_nanosec(stamp)
        return estimate
