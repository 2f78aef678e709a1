"""``ros2 run desk_ros recognizer``: the live node, a thin shell around OnlineRecognizer."""
from __future__ import annotations

import copy
import gc
import sys
import time
from collections import Counter, deque
from typing import Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float32MultiArray, Header, MultiArrayDimension, String

from desk_ros.frames import normalise_opening
from desk_ros.model import ModelError, default_model_path, load_model, return_freed_heap
from desk_ros.recognizer import INPUT_KINDS, OnlineRecognizer, Recognition, per_topic, stamp_key, stamp_seconds
from desk_ros.trial import ARMS

class RecognizerNode(Node):
    """Subscribes to both arms' pose and gripper, publishes surgeme labels and diagnostics."""

    def __init__(self, **kwargs):
        super().__init__('recognizer', **kwargs)
        self._declare()
        get = lambda name: self.get_parameter(name).value  # noqa: E731
        model = load_model(get('model'), protocol='online')
        window = get('window_seconds')
        if window and abs(window - model.spec.window_seconds) > 1e-9:
            raise ModelError(f'{get("model")}: the model was trained on {model.spec.window_seconds:g} s '
                             f'windows, window_seconds asks for {window:g} s')
        decode = get('decode') and model.task_model is not None
        self.core = OnlineRecognizer(model, get('staleness_limit'), get('trigger'), get('max_rate_hz'),
                                     decode=decode)
        self.gripper_range = (get('gripper_closed'), get('gripper_open'))
        self.declare_parameter('classes', list(model.classes), ParameterDescriptor(
            description='class order of ~/surgeme_probabilities', read_only=True))
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self.label_pub = self.create_publisher(String, '~/surgeme', reliable)
        self.proba_pub = self.create_publisher(Float32MultiArray, '~/surgeme_probabilities', reliable)
        self.stamped_pub = self.create_publisher(Header, '~/surgeme_stamped', reliable)
        self.raw_pub = self.create_publisher(String, '~/surgeme_raw', reliable)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        sensor = copy.copy(qos_profile_sensor_data)
        sensor.depth = get('input_depth')
        # When several inputs wait at once, an executor may serve them in creation order: grippers
        # first, the reference arm's pose (which triggers a label) last, as the training rows assume.
        for arm in ARMS:
            self.create_subscription(JointState, get(f'{arm}_gripper_topic'),
                                     lambda msg, arm=arm: self._on_gripper(arm, msg), sensor)
        for arm in sorted(ARMS, key=lambda a: a == model.reference_arm):
            self.create_subscription(PoseStamped, get(f'{arm}_pose_topic'),
                                     lambda msg, arm=arm: self._on_pose(arm, msg), sensor)
        if get('trigger') == 'rate':
            self.create_timer(1.0 / get('rate_hz'), self._on_timer)
        self.create_timer(get('diagnostics_period'), self._publish_diagnostics)
        self.latencies = deque(maxlen=2000)
        self.reference_arrival: Optional[float] = None     # monotonic time of the newest reference pose
        self.published = 0
        self._rate_base = (time.monotonic(), Counter())
        return_freed_heap()   # what building the session freed; RSS from here on is the node's own
        self.get_logger().info(f'loaded {get("model")}: {model.classifier} through {model.backend}, '
                               f'{model.spec.name}, '
                               f'trigger {get("trigger")}, task decoding {"on" if decode else "off"}')

    def _declare(self) -> None:
        def number(name, value, low, high, text):
            self.declare_parameter(name, value, ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE, description=text,
                floating_point_range=[FloatingPointRange(from_value=low, to_value=high)]))
        self.declare_parameter('model', str(default_model_path()), ParameterDescriptor(
            description='manifest (.json) of an online model; its ONNX graph lies beside it', read_only=True))
        number('window_seconds', 0.0, 0.0, 30.0, 'window length; 0 takes the model\'s, another value must equal it')
        self.declare_parameter('decode', True, ParameterDescriptor(
            description='publish task-decoded labels on ~/surgeme when the model has a task model '
                        '(the classifier\'s own label is always on ~/surgeme_raw)', read_only=True))
        self.declare_parameter('trigger', 'reference', ParameterDescriptor(
            description="'reference': classify at every reference-arm pose; 'rate': the newest window at rate_hz, "
                        "once per window", read_only=True))
        number('rate_hz', 30.0, 0.1, 1000.0, 'classification rate when trigger is rate')
        number('staleness_limit', 0.5, 0.01, 10.0, 'an arm whose newest sample is older than this (s) is stale')
        number('max_rate_hz', 1000.0, 1.0, 10000.0, 'highest input rate the window buffers are sized for')
        number('diagnostics_period', 1.0, 0.1, 60.0, 'seconds between /diagnostics messages')
        self.declare_parameter('input_depth', 5, ParameterDescriptor(
            type=ParameterType.PARAMETER_INTEGER, read_only=True,
            description='queue depth of the four sensor-data subscriptions: a publisher that bursts more samples '
                        'per topic than this loses them (counted as missing_*), a deeper queue adds latency '
                        'when the node falls behind',
            integer_range=[IntegerRange(from_value=1, to_value=1000)]))
        number('gripper_closed', 0.0, -1000.0, 1000.0, 'position[0] of a closed gripper')
        number('gripper_open', 1.0, -1000.0, 1000.0, 'position[0] of an open gripper')
        for arm in ARMS:
            self.declare_parameter(f'{arm}_pose_topic', f'/desk/{arm}/pose')
            self.declare_parameter(f'{arm}_gripper_topic', f'/desk/{arm}/gripper')
        if self.get_parameter('trigger').value not in ('reference', 'rate'):
            raise ValueError(f"trigger must be 'reference' or 'rate', not {self.get_parameter('trigger').value!r}")
        if self.get_parameter('gripper_closed').value == self.get_parameter('gripper_open').value:
            raise ValueError('gripper_closed and gripper_open must differ')

    def _on_gripper(self, arm: str, msg: JointState) -> None:
        if len(msg.position) == 0:
            self.core.counts[f'rejected_empty_{arm}_gripper'] += 1
            return
        opening, _ = normalise_opening([msg.position[0]], *self.gripper_range)
        self.core.push_gripper(arm, stamp_seconds(msg.header.stamp), float(opening[0]))

    def _on_pose(self, arm: str, msg: PoseStamped) -> None:
        arrived = time.perf_counter()
        if arm == self.core.reference_arm:
            self.reference_arrival = time.monotonic()
        p, q = msg.pose.position, msg.pose.orientation
        result = self.core.push_pose(arm, stamp_seconds(msg.header.stamp), (p.x, p.y, p.z), (q.x, q.y, q.z, q.w))
        if result is not None:
            self._publish(result, arrived)

    def _on_timer(self) -> None:
        result = self.core.classify()
        if result is not None:
            self._publish(result, time.perf_counter())

    def _publish(self, result: Recognition, arrived: float) -> None:
        self.label_pub.publish(String(data=result.label))
        stamped = Header(frame_id=result.label)
        stamped.stamp.sec, stamped.stamp.nanosec = divmod(stamp_key(result.stamp), 1_000_000_000)
        self.stamped_pub.publish(stamped)
        proba = Float32MultiArray(data=[float(v) for v in result.probabilities])
        proba.layout.dim = [MultiArrayDimension(label=','.join(self.core.model.classes),
                                                size=len(result.probabilities), stride=1)]
        self.proba_pub.publish(proba)
        self.raw_pub.publish(String(data=self.core.model.classes[result.raw_index]))
        self.published += 1
        self.latencies.append(time.perf_counter() - arrived)

    def _publish_diagnostics(self) -> None:
        counts = self.core.counts
        now_mono = time.monotonic()
        base_time, base_counts = self._rate_base
        elapsed = max(now_mono - base_time, 1e-9)
        values = {k: str(v) for k, v in sorted(counts.items())}
        for arm in ARMS:
            for kind in INPUT_KINDS:
                key = f'received_{arm}_{kind}'
                values[f'{arm}_{kind}_rate_hz'] = f'{(counts[key] - base_counts[key]) / elapsed:.1f}'
        self._rate_base = (now_mono, Counter(counts))
        values['labels_published'] = str(self.published)
        values['model_backend'] = self.core.model.backend
        values['task_decoding'] = 'on' if self.core.decoder is not None else 'off'
        if self.latencies:
            for q in (50, 99):
                values[f'processing_latency_p{q}_ms'] = f'{1e3 * np.percentile(self.latencies, q):.3f}'
        for arm in ARMS:
            last = self.core.buffers[arm].last
            known = np.isfinite(last)
            values[f'{arm}_newest_stamp'] = f'{last:.3f}' if known else 'none'
            values[f'{arm}_window_gap_s'] = (f'{self.core.buffers[self.core.reference_arm].last - last:.3f}'
                                             if known else 'none')
        reasons = [] if self.core.last_reason == 'classifying' else [self.core.last_reason]
        if self.reference_arrival is not None:
            quiet = now_mono - self.reference_arrival
            values['reference_pose_age_s'] = f'{quiet:.3f}'
            if quiet > self.core.staleness_limit_s:
                reasons.append(f'no {self.core.reference_arm} pose received for {quiet:.1f} s')
        reason = '; '.join(reasons)
        rejected = sum(v for k, v in counts.items() if k.startswith('rejected'))
        missing = sum(per_topic(counts, 'missing').values()) - sum(per_topic(base_counts, 'missing').values())
        notes = ([f'{rejected} input messages rejected'] if rejected else []) + (
            [f'about {missing} input samples missing (estimated from gaps in their stamps) in the last '
             f'{elapsed:.1f} s'] if missing else [])
        level = DiagnosticStatus.OK if not (reason or notes) else DiagnosticStatus.WARN
        message = '; '.join([reason or 'classifying'] + notes)
        status = DiagnosticStatus(level=level, name='desk_ros: recognizer', hardware_id='desk_ros',
                                  message=message, values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self.diag_pub.publish(array)


def main(args=None) -> int:
    """Set up, spin until Ctrl-C, shut down cleanly."""
    rclpy.init(args=args)
    node = None
    try:
        node = RecognizerNode()
        # the model and libraries are loaded: move them out of the cyclic collector's way so that
        # its full passes do not land inside a frame
        gc.collect()
        gc.freeze()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ModelError, ValueError) as exc:
        print(f'recognizer: {exc}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
