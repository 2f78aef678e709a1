# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The live recognizer node (``ros2 run desk_ros recognizer``): ROS wired to the plain-Python core.

Messages are taken in batches (``ros/intake``) and handed to the core's
:class:`~desk_ros.core.reception.Reception`, which judges them and pushes them through the
:class:`~desk_ros.core.recognizer.OnlineRecognizer`; each recognition goes out through
``ros/outputs``, each period's :func:`~desk_ros.core.diagnosis.diagnose` on /diagnostics.
"""

from __future__ import annotations

import copy
import functools
import math
import time
from typing import Any

from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState

from desk_ros.core.activity import Activity
from desk_ros.core.diagnosis import Diagnosis, InputSeen, diagnose
from desk_ros.core.errors import CoreError
from desk_ros.core.graph_session import return_freed_heap
from desk_ros.core.health_log import HealthLog
from desk_ros.core.labelling import Recognition
from desk_ros.core.reception import InputKey, Reception, Taken
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.recognizer_status import Health
from desk_ros.ros.intake import SLOT_S, TIMER_SLOT_S, Intake
from desk_ros.ros.outputs import Outputs
from desk_ros.ros.parameters import declare_parameters, recognizer_options

__all__ = ['RecognizerNode']


class RecognizerNode(Node):
    """Subscribes to both arms' pose and gripper, publishes surgeme labels and diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('recognizer', **kwargs)
        model = declare_parameters(self)
        value = self.value
        self.core = OnlineRecognizer(model, **recognizer_options(value))
        self.reception = Reception(
            self.core,
            allowance_s=value('reorder_allowance'),
            on_recognition=self._publish,
            on_unreadable=self._on_unreadable,
        )
        self.outputs = Outputs(
            self,
            list(model.classes),
            value('hardware_id') or self.get_namespace().strip('/') or 'none',
        )
        self._subscribe()
        self.activity = Activity(time.monotonic())
        self.health_log = HealthLog()  # what the console was last told, and when
        self.reported = Health.WARN  # the level of the newest /diagnostics message
        self._create_timers()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        return_freed_heap()  # what building the session freed; RSS from here on is the node's own
        self.get_logger().info(
            f'loaded {value("model")}: {model.classifier} through {model.backend}, '
            f'{model.spec.name}, trigger {value("trigger")}, task decoding '
            f'{"on" if self.core.labels.decoder else "off"}, confidence gate '
            f'{"on" if value("confidence_gate") else "off"}'
        )

    def _subscribe(self) -> None:
        """Subscribe to each arm's pose and gripper (raw bytes, batched by the intake)."""
        sensor = copy.copy(qos_profile_sensor_data)
        sensor.depth = self.value('input_depth')
        # in the reception's input order (the stamp order's tie-break); no event handlers: a
        # handler is a waitable the executor adds to its wait set at every wake-up, a
        # mismatched QoS cannot happen on a best-effort volatile subscription, and a wrong type
        # is named by the diagnostics
        self.subscriptions_by_input = {
            (arm, kind): self.create_subscription(
                JointState if kind == 'gripper' else PoseStamped,
                self.value(f'{arm}_{kind}_topic'),
                functools.partial(self._on_input, (arm, kind)),
                sensor,
                raw=True,  # read by ros/wire: deserialising costs more than the rest
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
            )
            for arm, kind in self.reception.inputs
        }
        self.intake = Intake(
            self.subscriptions_by_input,
            slot_s=TIMER_SLOT_S if self.value('trigger') == 'rate' else SLOT_S,  # see _on_timer
            until_due=self._until_label_due,
        )

    def _create_timers(self) -> None:
        """Create the timers: rate trigger's (``trigger: rate``), diagnostics', reorder's."""
        value = self.value
        self.rate_timer = (
            self.create_timer(1.0 / value('rate_hz'), self._on_timer)
            if value('trigger') == 'rate'
            else None
        )
        # on the steady clock: with use_sim_time and no /clock a ROS-time timer would never fire
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.diag_timer = self.create_timer(
            value('diagnostics_period'), self._publish_diagnostics, clock=self.steady
        )
        # held input whose allowance has passed on the wall clock: runs only while input is held
        self.reorder_timer = self.create_timer(
            max(value('reorder_allowance'), 1e-3), self._on_reorder_due, clock=self.steady
        )
        self.reorder_timer.cancel()

    def value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Apply the settable parameters (rclpy checked ranges and read-only before this)."""
        new = {p.name: p.value for p in parameters}
        closed = new.get('gripper_closed', self.value('gripper_closed'))
        open_ = new.get('gripper_open', self.value('gripper_open'))
        try:
            if 'gripper_closed' in new or 'gripper_open' in new:
                self.core.set_gripper_range(closed, open_)
            if 'staleness_limit' in new:
                self.core.set_staleness_limit(new['staleness_limit'])
        except CoreError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if 'rate_hz' in new and self.rate_timer is not None:
            self.destroy_timer(self.rate_timer)
            self.rate_timer = self.create_timer(1.0 / new['rate_hz'], self._on_timer)
        if 'diagnostics_period' in new:
            self.destroy_timer(self.diag_timer)
            self.diag_timer = self.create_timer(
                new['diagnostics_period'], self._publish_diagnostics, clock=self.steady
            )
        return SetParametersResult(successful=True)

    def _publisher_count(self, key: InputKey) -> int:
        """Return the publishers matched on an input now (polled: see _subscribe)."""
        return self.subscriptions_by_input[key].get_publisher_count()

    def _on_input(self, key: InputKey, data: bytes, info: dict[str, int]) -> None:
        """Take one input message and every other one waiting (ros/intake)."""
        self.activity.begin()
        self._take(self.intake.batch(key, data, info))
        self.activity.end(idle_s=self.intake.waited_s)

    def _on_reorder_due(self) -> None:
        """Push the input held for stamp order that has waited the allowance (none new came)."""
        self.activity.begin()
        self._take(self.intake.waiting())
        if not self.reception.holding:
            self.reorder_timer.cancel()
        self.activity.end()

    def _on_timer(self) -> None:
        """Label the newest window (trigger: rate), with the input waiting now pushed first."""
        self.activity.begin()
        self._take(self.intake.waiting())
        result = self.core.classify()
        if result is not None:
            self._publish(result)
        self.activity.end()

    def _until_label_due(self) -> float:
        """Seconds until the rate trigger's timer is due (a wait for input must not delay it)."""
        due_ns = None if self.rate_timer is None else self.rate_timer.time_until_next_call()
        return math.inf if due_ns is None else due_ns * 1e-9

    def _take(self, batch: list[Taken]) -> None:
        """Hand a batch to the reception; say at once when an input is refused too long."""
        self.reception.take(batch, now=time.monotonic(), publishers=self._publisher_count)
        if self.reported < Health.ERROR and self.core.refusing_too_long:
            self._publish_diagnostics()  # an input refused for the staleness limit: say so now
        if self.reception.holding and self.reorder_timer.is_canceled():
            self.reorder_timer.reset()

    def _on_unreadable(self, key: InputKey, problem: str) -> None:
        self.get_logger().error(
            f'{self.subscriptions_by_input[key].topic_name}: {problem} (the first such '
            'message; the diagnostics count them)',
            once=True,
        )

    def _publish(self, result: Recognition) -> None:
        if self.core.condition[0] > self.reported:
            # a label worse off than the status in force (an outage in its window): say so first
            self._publish_diagnostics()
        self.activity.labelled(self.outputs.publish(result))

    def _publish_diagnostics(self) -> None:
        """Publish the period's diagnosis (core/diagnosis) and tell the console of changes."""
        now = time.monotonic()
        status = self.core.status()
        period = self.activity.period(status.counts, now)
        inputs = [
            InputSeen(
                arm,
                kind,
                self.subscriptions_by_input[arm, kind].topic_name,
                None if arrived is None else now - arrived,
                self._publisher_count((arm, kind)),
            )
            for (arm, kind), arrived in self.reception.arrival.items()
        ]
        diagnosis = diagnose(
            status,
            period,
            inputs,
            max_rate_hz=self.core.max_rate_hz,
            published=self.activity.published,
            latencies_ms=self.activity.latencies_ms(),
            published_types=lambda topic: {
                i.topic_type for i in self.get_publishers_info_by_topic(topic)
            },
        )
        self._log_health(diagnosis, now)
        self.outputs.publish_diagnosis(diagnosis)
        self.reported = diagnosis.health

    def _log_health(self, diagnosis: Diagnosis, now: float) -> None:
        """Tell the console (and /rosout) what core/health_log says is new."""
        health = diagnosis.health
        text = self.health_log.line(health, diagnosis.problems, diagnosis.message, now)
        if text is None:
            return
        log = self.get_logger()
        # one call site per severity: rclpy refuses a call site whose severity changes
        if health == Health.OK:
            log.info(text)
        elif health == Health.WARN:
            log.warning(text)
        else:
            log.error(text)
