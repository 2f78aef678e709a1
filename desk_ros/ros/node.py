# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros recognizer``: the live node, a thin shell around OnlineRecognizer."""

from __future__ import annotations

from collections import Counter, deque
import copy
import functools
import gc
import math
import re
import sys
import time
from typing import Any, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from rcl_interfaces.msg import (
    ParameterDescriptor,
    SetParametersResult,
)
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import (
    PublisherEventCallbacks,
    SubscriptionEventCallbacks,
)
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Header, MultiArrayDimension, String

from desk_ros.core.diagnosis import InputSeen, Period, diagnose
from desk_ros.core.errors import CoreError
from desk_ros.core.gaps import SequenceGaps
from desk_ros.core.graph_session import return_freed_heap
from desk_ros.core.health_log import HealthLog
from desk_ros.core.labelling import Recognition
from desk_ros.core.model import ModelError, RecognitionModel, load_model
from desk_ros.core.recognizer import TRIGGERS, OnlineRecognizer
from desk_ros.core.recognizer_status import Health
from desk_ros.core.reorder import StampOrder, input_order
from desk_ros.core.stamps import sec_nanosec
from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.ros.errors import NodeError
from desk_ros.ros.intake import SLOT_S, TIMER_SLOT_S, Intake, Taken
from desk_ros.ros.parameters import PARAMETERS, model_defaults, usage
from desk_ros.ros.parent import stop_with_ros2_parent
from desk_ros.ros.stop import StopRequest, spin_until_stopped
from desk_ros.ros.type_support import leave_out_message_generator
from desk_ros.ros.wire import read_gripper, read_pose

__all__ = [
    'INTERLEAVED_STEPS',
    'INTERLEAVED_WINDOW_S',
    'InputKey',
    'RecognizerNode',
    'main',
    'ros_argument_problem',
]

# with two publishers matched on one input, a sequence number that steps back is a second source
# sending (or one restarting): the input is refused until this long passes without another
INTERLEAVED_STEPS = 1
INTERLEAVED_WINDOW_S = 1.0  # a health told the console is not told again within this


InputKey = tuple[str, str]  # (arm, kind)


class RecognizerNode(Node):
    """Subscribes to both arms' pose and gripper, publishes surgeme labels and diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('recognizer', **kwargs)
        model, decode = self._load()
        self._declare_classes(model)
        self._create_outputs()
        self._create_inputs(model)
        self.started = time.monotonic()
        self.health_log = HealthLog()  # what the console was last told, and when
        self.latencies = deque(maxlen=2000)
        self.busy_s = 0.0
        self.published = 0
        self.reported = Health.WARN  # the level of the newest /diagnostics message
        self._period_start = (time.monotonic(), Counter(), 0.0)
        self._create_timers()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        return_freed_heap()  # what building the session freed; RSS from here on is the node's own
        get = self.value
        self.get_logger().info(
            f'loaded {get("model")}: {model.classifier} through {model.backend}, '
            f'{model.spec.name}, '
            f'trigger {get("trigger")}, task decoding {"on" if decode else "off"}, confidence '
            f'gate {"on" if get("confidence_gate") else "off"}'
        )

    def _load(self) -> tuple[RecognitionModel, bool]:
        """Declare the parameters (the model's defaults in), load the model, build the core.

        Returns the model and whether task decoding is on.
        """
        model_parameter, *others = PARAMETERS
        self.declare_parameter(
            model_parameter.name, model_parameter.default, model_parameter.descriptor()
        )
        get = self.value
        model = load_model(get('model'), row_kind='online')
        defaults = model_defaults(model.manifest)
        for parameter in others:
            self.declare_parameter(
                parameter.name,
                defaults.get(parameter.name, parameter.default),
                parameter.descriptor(),
            )
        if get('trigger') not in TRIGGERS:
            raise NodeError(f"trigger must be 'reference' or 'rate', not {get('trigger')!r}")
        window = get('window_seconds')
        if window and abs(window - model.spec.window_seconds) > 1e-9:
            raise ModelError(
                f'{get("model")}: the model was trained on {model.spec.window_seconds:g} s '
                f'windows, window_seconds asks for {window:g} s'
            )
        decode = get('decode') and model.task_model is not None
        self.core = OnlineRecognizer(
            model,
            staleness_limit_s=get('staleness_limit'),
            trigger=get('trigger'),
            max_rate_hz=get('max_rate_hz'),
            decode=decode,
            gripper_range=(get('gripper_closed'), get('gripper_open')),
            gate=get('confidence_gate'),
            lag_s=get('lag'),
            segments_from=get('segments_from'),
        )
        return model, decode

    def _declare_classes(self, model: RecognitionModel) -> None:
        """Declare the read-only ``classes`` parameter: the model's, in probability order."""
        self.classes = list(model.classes)
        self.class_layout = [
            MultiArrayDimension(
                label=','.join(model.classes), size=len(model.classes), stride=len(model.classes)
            )
        ]
        self.declare_parameter(
            'classes',
            self.classes,
            ParameterDescriptor(
                description="class order of ~/surgeme_probabilities (the model's)",
                read_only=True,
            ),
        )
        if list(self.value('classes')) != self.classes:
            raise NodeError(
                f"classes is read-only, the model's: {','.join(self.classes)}; the parameters "
                f'set {",".join(map(str, self.value("classes")))} (remove it from the params file)'
            )

    def _create_outputs(self) -> None:
        """Create the label, probability, segment-event and diagnostics publishers."""
        get = self.value
        self.label_pub = self._output(String, '~/surgeme')
        self.proba_pub = self._output(Float32MultiArray, '~/surgeme_probabilities')
        self.estimate_pub = self._output(JointState, '~/surgeme_estimate')
        self.confirmed_pub = self._output(JointState, '~/surgeme_confirmed')
        self.stamped_pub = self._output(Header, '~/surgeme_stamped')  # deprecated: estimate
        self.raw_pub = self._output(String, '~/surgeme_raw')
        self.segment_pub = self._output(String, '~/segment_events', depth=100)
        self.diag_pub = self._output(DiagnosticArray, '/diagnostics')
        # diagnostic_updater's layout: '<node name>: <task>', the fully qualified name so that two
        # recognizers in two namespaces read apart in rqt_robot_monitor
        self.diagnostic_name = (
            f'{self.get_fully_qualified_name().lstrip("/")}: surgeme recognition'
        )
        self.hardware_id = get('hardware_id') or self.get_namespace().strip('/') or 'none'

    def _create_inputs(self, model: RecognitionModel) -> None:
        """Subscribe to each arm's pose and gripper (raw bytes, batched by the intake)."""
        get = self.value
        sensor = copy.copy(qos_profile_sensor_data)
        sensor.depth = get('input_depth')
        self.inputs = list(input_order(model.reference_arm))
        self.sequences = {key: SequenceGaps() for key in self.inputs}
        self.last_sequence: dict[tuple[str, str], Optional[int]] = {}
        self.sequence_steps_back = {key: deque() for key in self.inputs}
        # each input's publishers when its newest message was taken (a change restarts the
        # sequence count); polled, not kept by matched events: an event handler is a waitable
        # the executor adds to its wait set at every wake-up
        self.publisher_counts = dict.fromkeys(self.inputs, 0)
        self.subscriptions_by_input = {
            (arm, kind): self.create_subscription(
                JointState if kind == 'gripper' else PoseStamped,
                get(f'{arm}_{kind}_topic'),
                functools.partial(self._on_input, (arm, kind)),
                sensor,
                raw=True,  # read by ros/wire: deserialising costs more than the rest
                # no event handlers (see publisher_counts; a mismatched QoS cannot happen on a
                # best-effort volatile subscription, a wrong type is named by the diagnostics)
                event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False),
            )
            for arm, kind in self.inputs
        }
        # subscriptions in input_order: the stamp order's tie-break (core/reorder)
        self.intake = Intake(
            self.subscriptions_by_input,
            {key: read_gripper if key[1] == 'gripper' else read_pose for key in self.inputs},
            slot_s=TIMER_SLOT_S if get('trigger') == 'rate' else SLOT_S,  # see _on_timer
            until_due=self._until_label_due,
        )
        self.arrival = dict.fromkeys(self.inputs)  # monotonic time of each input's newest message
        # what the intake took, held until it can go on in stamp order (ties: inputs' order)
        self.order: StampOrder[tuple[Taken, Optional[int]]] = StampOrder(
            get('reorder_allowance'), len(self.inputs)
        )

    def _create_timers(self) -> None:
        """Create the rate trigger's timer (``trigger: rate``) and the diagnostics timer."""
        get = self.value
        self.rate_timer = (
            self.create_timer(1.0 / get('rate_hz'), self._on_timer)
            if get('trigger') == 'rate'
            else None
        )
        # on the steady clock: with use_sim_time and no /clock a ROS-time timer would never fire
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.diag_timer = self.create_timer(
            get('diagnostics_period'), self._publish_diagnostics, clock=self.steady
        )
        # held input whose allowance has passed on the wall clock: runs only while input is held
        self.reorder_timer = self.create_timer(
            max(get('reorder_allowance'), 1e-3), self._on_reorder_due, clock=self.steady
        )
        self.reorder_timer.cancel()

    def _output(self, msg_type: type, topic: str, depth: int = 10) -> Publisher:
        """Create a reliable publisher without rclpy's default QoS-mismatch event handlers.

        Each handler is a waitable the executor adds to its wait set on every wake-up, a cost
        paid per input message at kHz rates; a subscriber asking for incompatible QoS is told
        so by its own side's handler.
        """
        return self.create_publisher(
            msg_type,
            topic,
            QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE),
            event_callbacks=PublisherEventCallbacks(use_default_callbacks=False),
        )

    def value(self, name: str) -> Any:
        return self.get_parameter(name).value

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Apply the settable parameters (rclpy checked ranges and read-only before this)."""
        new = {p.name: p.value for p in parameters}
        closed = new.get('gripper_closed', self.value('gripper_closed'))
        open_ = new.get('gripper_open', self.value('gripper_open'))
        if ('gripper_closed' in new or 'gripper_open' in new) and closed == open_:
            return SetParametersResult(
                successful=False,
                reason=f'gripper_closed and gripper_open must differ (both would be {closed})',
            )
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

    @property
    def publishers_seen(self) -> dict[InputKey, int]:
        """Publishers matched on each input now."""
        return {
            key: subscription.get_publisher_count()
            for key, subscription in self.subscriptions_by_input.items()
        }

    def _count_publishers(self, key: InputKey) -> None:
        """Start a new sequence count when a publisher of the input came or went."""
        count = self.subscriptions_by_input[key].get_publisher_count()
        if count != self.publisher_counts[key]:
            self.publisher_counts[key] = count
            self.sequences[key] = SequenceGaps()

    def _lost(self, key: tuple[str, str], info: dict[str, int]) -> int:
        if self.publisher_counts[key] != 1:
            return 0  # several publishers interleave their sequence numbers: only stamp gaps count
        return self.sequences[key].push(info.get('publication_sequence_number'))

    def _interleaved(self, key: tuple[str, str], info: dict[str, int], now: float) -> bool:
        """Return True while two publishers send on one input: their samples would mix.

        With two publishers matched, a sequence number that steps back is another source's
        (an idle second publisher sends none, so it stops nothing). The input is refused until
        a second passes without such a step.
        """
        sequence = info.get('publication_sequence_number')
        last, self.last_sequence[key] = self.last_sequence.get(key), sequence
        steps = self.sequence_steps_back[key]
        if self.publisher_counts[key] > 1 and None not in (sequence, last) and sequence <= last:
            steps.append(now)
        while steps and now - steps[0] > INTERLEAVED_WINDOW_S:
            steps.popleft()
        return len(steps) >= INTERLEAVED_STEPS

    def _on_input(self, key: InputKey, data: bytes, info: dict[str, int]) -> None:
        """Push one input message and every other one waiting, in stamp order (ros/intake)."""
        started = time.perf_counter()
        self._push(self.intake.batch(key, data, info), started)
        self.busy_s += time.perf_counter() - started - self.intake.waited_s

    def _push(self, batch: list[Taken], started: float) -> None:
        """Judge a batch as taken, hold it for stamp order, push what is due (core/reorder)."""
        now = time.monotonic()
        for waiting in {taken.key for taken in batch}:
            self.arrival[waiting] = now
            self._count_publishers(waiting)
        # sequence numbers in the order each queue received them, not in stamp order
        for taken in batch:
            key, info = taken.key, taken.info
            lost = None if self._interleaved(key, info, now) else self._lost(key, info)
            self.order.add(taken.stamp, self.intake.order[key], (taken, lost), now)
        for taken, lost in self.order.release(now):
            self._push_one(taken, lost, started)
        if self.reported < Health.ERROR and self.core.refusing_too_long:
            self._publish_diagnostics()  # an input refused for the staleness limit: say so now
        if self.order and self.reorder_timer.is_canceled():
            self.reorder_timer.reset()

    def _push_one(self, taken: Taken, lost: Optional[int], started: float) -> None:
        """Push one input message (``lost``: messages lost before it; None: publishers mix)."""
        arm, kind = taken.key
        if lost is None:
            self.core.reject(arm, kind, 'interleaved_publishers')
            return
        sample = taken.sample
        if sample is None:
            self.core.reject(arm, kind, 'undecodable')
            self.get_logger().error(
                f'{self.subscriptions_by_input[taken.key].topic_name}: {taken.problem} (the '
                'first such message; the diagnostics count them)',
                once=True,
            )
        elif kind == 'gripper':
            if sample.reading is None:
                self.core.reject(arm, 'gripper', 'empty')
            else:
                self.core.push_gripper(arm, sample.stamp, sample.reading, lost=lost)
        else:
            values = sample.values
            result = self.core.push_pose(arm, sample.stamp, values[:3], values[3:], lost=lost)
            if result is not None:
                self._publish(result, started)

    def _on_reorder_due(self) -> None:
        """Push the input held for stamp order that has waited the allowance (none new came)."""
        started = time.perf_counter()
        self._push(self.intake.waiting(), started)
        if not self.order:
            self.reorder_timer.cancel()
        self.busy_s += time.perf_counter() - started

    def _until_label_due(self) -> float:
        """Seconds until the rate trigger's timer is due (a wait for input must not delay it)."""
        due_ns = None if self.rate_timer is None else self.rate_timer.time_until_next_call()
        return math.inf if due_ns is None else due_ns * 1e-9

    def _on_timer(self) -> None:
        """Label the newest window (trigger: rate), with the input waiting now pushed first."""
        started = time.perf_counter()
        self._push(self.intake.waiting(), started)
        result = self.core.classify()
        if result is not None:
            self._publish(result, started)
        self.busy_s += time.perf_counter() - started

    def _publish(self, result: Recognition, arrived: float) -> None:
        if self.core.condition[0] > self.reported:
            # a label worse off than the status in force (an outage in its window): say so first
            self._publish_diagnostics()
        self.label_pub.publish(String(data=result.label))
        probabilities = result.probabilities.tolist()
        estimate = self._estimate(result.stamp, probabilities)
        self.estimate_pub.publish(estimate)
        stamped = Header(frame_id=result.label, stamp=estimate.header.stamp)
        self.stamped_pub.publish(stamped)
        proba = Float32MultiArray(data=probabilities)
        proba.layout.dim = self.class_layout
        self.proba_pub.publish(proba)
        self.raw_pub.publish(String(data=self.classes[result.raw_index]))
        self.published += 1
        self.latencies.append(time.perf_counter() - arrived)
        for event in self.core.segment_events(result):
            self.segment_pub.publish(String(data=event.to_json()))
        for confirmed in result.confirmed:
            self.confirmed_pub.publish(
                self._estimate(confirmed.stamp, confirmed.probabilities.tolist())
            )

    def _estimate(self, stamp: float, probabilities: list[float]) -> JointState:
        """Return the class probabilities of the frame stamped ``stamp``, classes as names."""
        estimate = JointState(name=self.classes, position=probabilities)
        estimate.header.stamp.sec, estimate.header.stamp.nanosec = sec_nanosec(stamp)
        return estimate

    def _never_arrived(self, arm: str, kind: str, waited: float) -> str:
        """Say why an input never sent a message: nobody publishes it, or in another type."""
        subscription = self.subscriptions_by_input[arm, kind]
        topic = subscription.topic_name
        wanted = (
            'sensor_msgs/msg/JointState' if kind == 'gripper' else 'geometry_msgs/msg/PoseStamped'
        )
        types = {i.topic_type for i in self.get_publishers_info_by_topic(topic)}
        if types - {wanted}:
            why = (
                f'it is published as {", ".join(sorted(types - {wanted}))}, the input takes '
                f'{wanted}'
            )
        elif types:
            why = 'its publishers sent nothing the node could take (QoS, or stopped)'
        else:
            why = 'nobody publishes it (a topic name or remapping wrong?)'
        return f'no {arm} {kind} on {topic} in {waited:.0f} s since start: {why}'

    def _log_health(self, health: Health, problems: list[str], message: str) -> None:
        """Tell the console (and /rosout) what core/health_log says is new."""
        text = self.health_log.line(health, problems, message, time.monotonic())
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

    def _publish_diagnostics(self) -> None:
        """Publish the period's diagnosis (core/diagnosis) and tell the console of changes."""
        status = self.core.status()
        counts = Counter(status.counts)
        now = time.monotonic()
        start, before, busy_before = self._period_start
        self._period_start = (now, counts, self.busy_s)
        elapsed = max(now - start, 1e-9)
        period = Period(
            counts=counts,
            grown=counts - before,  # Counter drops what did not grow
            elapsed_s=elapsed,
            since_start_s=now - self.started,
            busy_share=(self.busy_s - busy_before) / elapsed,
        )
        publishers = self.publishers_seen
        inputs = [
            InputSeen(
                arm,
                kind,
                self.subscriptions_by_input[arm, kind].topic_name,
                None if self.arrival[arm, kind] is None else now - self.arrival[arm, kind],
                publishers[arm, kind],
            )
            for arm, kind in self.inputs
        ]
        diagnosis = diagnose(
            status,
            period,
            inputs,
            max_rate_hz=self.core.max_rate_hz,
            published=self.published,
            latencies_ms={q: 1e3 * float(np.percentile(self.latencies, q)) for q in (50, 99)}
            if self.latencies
            else {},
            never_arrived=lambda seen: self._never_arrived(
                seen.arm, seen.kind, period.since_start_s
            ),
        )
        self._log_health(diagnosis.health, diagnosis.problems, diagnosis.message)
        published = DiagnosticStatus(
            level=bytes([int(diagnosis.health)]),
            name=self.diagnostic_name,
            hardware_id=self.hardware_id,
            message=diagnosis.message,
            values=[KeyValue(key=k, value=v) for k, v in diagnosis.values.items()],
        )
        array = DiagnosticArray(status=[published])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)
        self.reported = diagnosis.health


def ros_argument_problem(exc: Exception) -> str:
    """Return rcl's complaint about the command line without its source location."""
    return re.sub(r'(,? at /\S+)+$', '', str(exc).strip())


def main(args: Optional[list[str]] = None) -> int:
    """Set up, spin until Ctrl-C or SIGTERM, shut down cleanly; exit 2 naming what was bad."""
    try:
        own = remove_ros_args(args if args is not None else sys.argv)[1:]
    except RuntimeError as exc:  # rcl's RCLInvalidROSArgsError: a rule, params file or level
        print(f'recognizer: bad ROS arguments: {ros_argument_problem(exc)}', file=sys.stderr)
        return NOT_DONE
    if any(a in ('-h', '--help') for a in own):
        print(usage())
        return DONE
    if own:
        print(
            f'recognizer: unexpected arguments {own} (parameters go after --ros-args; see --help)',
            file=sys.stderr,
        )
        return NOT_DONE
    leave_out_message_generator()  # ~7 MB that a running node never uses
    node, stop = None, StopRequest()
    try:
        # Ctrl-C and SIGTERM (systemd, docker stop) end the spin between callbacks (ros/stop)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        stop.install()
        stop_with_ros2_parent(stop)  # they do not pass SIGTERM on
        node = RecognizerNode()
        # the model and libraries are loaded: move them out of the cyclic collector's way so that
        # its full passes do not land inside a frame
        gc.collect()
        gc.freeze()
        spin_until_stopped(node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        if node is not None and not rclpy.ok():
            # the context was shut down from outside while a callback published
            return DONE
        print(f'recognizer: {ros_argument_problem(exc)}', file=sys.stderr)
        return NOT_DONE
    except (DeskError, ParameterException, NameValidationException) as exc:
        print(f'recognizer: {exc}', file=sys.stderr)
        return NOT_DONE
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:  # a second Ctrl-C (ros2 launch forwards one) while closing
            pass
    return DONE


if __name__ == '__main__':
    sys.exit(main())
