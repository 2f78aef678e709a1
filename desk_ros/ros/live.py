# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Live replay: a bag's inputs published over DDS to the installed recognizer process.

The recognizer runs as its own process (``lib/desk_ros/recognizer``), as it
would on a robot; this side publishes the bag's raw CDR messages at a chosen
speed on the recording's schedule and listens to what the node says.
Latency is measured from the moment the triggering pose is published to the
moment its label arrives back here, on one clock (so it includes the DDS
transit of both messages).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import threading
import time
from typing import Callable, Optional

from ament_index_python.packages import get_package_prefix
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from desk_ros.core.segments import SegmentEvent, parse_segment_event
from desk_ros.core.stamps import stamp_key, stamp_seconds, time_key
from desk_ros.io.bag import BagContents
from desk_ros.io.errors import InputError
from desk_ros.io.evaluation import LiveResult, uncounted
from desk_ros.io.replay_status import ReplayStatus, annotation_at

__all__ = [
    'CONFIRMED_TOPIC',
    'DISCOVERY_S',
    'EVENTS_TOPIC',
    'LABEL_TOPIC',
    'MSG_TYPES',
    'NODE_NAME',
    'ReplayDriver',
    'STATUS_PERIOD_S',
    'busy_domain',
    'launch_command',
    'live_replay',
    'missing_input',
    'node_counts',
    'recognizer_command',
    'recognizer_executable',
    'refuse_a_busy_domain',
    'stop_node',
]

NODE_NAME = 'recognizer'
MSG_TYPES = {'pose': PoseStamped, 'gripper': JointState}


def recognizer_executable() -> Path:
    """Return the installed recognizer, where ``ros2 run desk_ros recognizer`` finds it."""
    return Path(get_package_prefix('desk_ros')) / 'lib' / 'desk_ros' / 'recognizer'


def recognizer_command(model: Optional[Path], parameters: dict[str, object]) -> list[str]:
    """Return the command line that starts the installed recognizer with ``parameters``."""
    command = [str(recognizer_executable()), '--ros-args', '-r', f'__node:={NODE_NAME}']
    if model is not None:
        command += ['-p', f'model:={model}']
    for key, value in parameters.items():
        command += ['-p', f'{key}:={value}']
    return command


def launch_command(model: Optional[Path], robot: str) -> list[str]:
    """Return the ``ros2 launch`` command that starts the recognizer on ``robot``'s topics."""
    command = ['ros2', 'launch', 'desk_ros', 'recognizer.launch.py', f'robot:={robot}']
    return command + ([f'model:={model}'] if model is not None else [])


def live_replay(
    contents: BagContents,
    model: Optional[Path] = None,
    *,
    speed: float = 1.0,
    domain_id: Optional[int] = None,
    parameters: Optional[dict[str, object]] = None,
    startup_timeout: float = 60.0,
    settle_seconds: float = 3.0,
    launch_robot: Optional[str] = None,
    on_status: Optional[Callable[[ReplayStatus], None]] = None,
) -> LiveResult:
    """Start the recognizer, publish the bag's inputs to it at ``speed`` and collect its labels.

    ``launch_robot``: start it with ``ros2 launch`` on that robot's topics (the ``ros2``
    command line must be installed) instead of its executable with ``parameters``.
    ``on_status``: called with where the replay is every :data:`STATUS_PERIOD_S` while it
    publishes, and once when it is done.
    """
    if speed <= 0:
        raise ValueError('speed must be positive (1.0 is real time)')
    if launch_robot is not None and parameters:
        raise ValueError('parameters go to the executable; the launch file takes robot and model')
    env = dict(os.environ)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        refuse_a_busy_domain(context)
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise
    process = subprocess.Popen(
        recognizer_command(model, parameters or {})
        if launch_robot is None
        else launch_command(model, launch_robot),
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    output: list[str] = []
    reader = threading.Thread(target=lambda: output.extend(process.stdout), daemon=True)
    reader.start()
    try:
        result = _drive(
            contents,
            process,
            output,
            context,
            speed=speed,
            startup_timeout=startup_timeout,
            settle_seconds=settle_seconds,
            on_status=on_status,
        )
    finally:
        returncode = stop_node(process)
        reader.join(timeout=5)
        rclpy.try_shutdown(context=context)
    result.returncode = returncode
    result.node_output = ''.join(output)
    return result


LABEL_TOPIC = f'/{NODE_NAME}/surgeme_estimate'
CONFIRMED_TOPIC = f'/{NODE_NAME}/surgeme_confirmed'
EVENTS_TOPIC = f'/{NODE_NAME}/segment_events'
STATUS_PERIOD_S = 0.25  # how often a replay reports where it is
DISCOVERY_S = 2.0  # how long a replay listens for another recognizer before starting its own


def busy_domain(context: Context) -> InputError:
    """Return the error of a replay on a domain where another recognizer publishes labels."""
    return InputError(
        f'another recognizer publishes {LABEL_TOPIC} on ROS domain {context.get_domain_id()}: '
        "its labels would count as this replay's; replay on a domain of its own (--domain-id)"
    )


def refuse_a_busy_domain(context: Context) -> None:
    """Refuse to replay where another recognizer already publishes labels: they would count."""
    probe = Node('desk_replay_probe', context=context)
    try:
        until = time.monotonic() + DISCOVERY_S
        while time.monotonic() < until:
            if probe.count_publishers(LABEL_TOPIC):
                raise busy_domain(context)
            time.sleep(0.05)
    finally:
        probe.destroy_node()


def stop_node(process: subprocess.Popen) -> int:
    """Ctrl-C the node as a user would; kill it if it does not exit within 10 s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


def node_counts(diagnostics: DiagnosticArray) -> dict[str, str]:
    """Return the key-values of the recognizer's status in one /diagnostics message."""
    return {kv.key: kv.value for kv in diagnostics.status[0].values}


def missing_input(counts: dict[str, str]) -> int:
    """Return the input a node's counters say is missing (gaps in stamps) or lost in transport."""
    return sum(int(v) for k, v in counts.items() if k.startswith(('missing_', 'lost_')))


class ReplayDriver:
    """The replay's side of a live run: publishes a bag's inputs and collects what the node says.

    A node of its own on ``context``, with a publisher per input of the bag and subscriptions
    to the recognizer's labels, confirmed labels, segment events and diagnostics. Use it in
    order: :meth:`wait_for_node`, :meth:`publish`, :meth:`settle`, :meth:`result`; then
    :meth:`close`.
    """

    def __init__(self, contents: BagContents, context: Context):
        self.contents, self.context = contents, context
        self.node = Node('desk_replay', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.publishers: dict[str, Publisher] = {}
        for msg in contents.messages:
            key = f'{msg.arm}/{msg.kind}'
            if key not in self.publishers:
                self.publishers[key] = self.node.create_publisher(
                    MSG_TYPES[msg.kind], msg.topic, qos_profile_sensor_data
                )
        self.arrivals: list[tuple[float, JointState]] = []  # (perf_counter, label message)
        self.diagnostics: list[DiagnosticArray] = []
        self.confirmed: list[JointState] = []
        self.events: list[SegmentEvent] = []
        reliable = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self.node.create_subscription(
            JointState,
            LABEL_TOPIC,
            lambda m: self.arrivals.append((time.perf_counter(), m)),
            reliable,
        )
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self.diagnostics.append, reliable
        )
        self.node.create_subscription(JointState, CONFIRMED_TOPIC, self.confirmed.append, reliable)
        self.node.create_subscription(
            String,
            EVENTS_TOPIC,
            lambda m: self.events.append(parse_segment_event(m.data, EVENTS_TOPIC)),
            reliable,
        )
        self.sent = dict.fromkeys(self.publishers, 0)
        # publication time and stamp of each pose, by its stamp's key
        self.published_at: dict[int, tuple[float, float]] = {}
        messages = contents.messages
        self.first_ns = messages[0].log_ns if messages else 0
        self.total_s = (messages[-1].log_ns - self.first_ns) * 1e-9 if messages else 0.0
        self.newest_ns = self.first_ns

    def close(self) -> None:
        """Destroy the replay's node."""
        self.node.destroy_node()

    def node_sees_every_input(self) -> bool:
        """Return True when the node's newest diagnostics count a publisher on every input.

        Our publishers seeing its subscriptions is not enough: until the node's side has
        matched too, a best-effort message can be lost (one per input, before the first one
        the node counts).
        """
        values = node_counts(self.diagnostics[-1])
        return all(
            int(values.get(f'{key.replace("/", "_")}_publishers', '0')) > 0
            for key in self.publishers
        )

    def wait_for_node(self, process: subprocess.Popen, output: list[str], timeout: float) -> None:
        """Spin until the node and this side have matched every topic both ways.

        Raises:
            RuntimeError: the node exited first, or was not discovered within ``timeout`` s.
            InputError: another recognizer publishes labels on the domain.
        """
        deadline = time.monotonic() + timeout
        node = self.node
        while not (
            all(p.get_subscription_count() > 0 for p in self.publishers.values())
            and node.count_publishers(LABEL_TOPIC) > 0
            and node.count_publishers(EVENTS_TOPIC) > 0
            and self.diagnostics
            and self.node_sees_every_input()
        ):
            if process.poll() is not None:
                raise RuntimeError(
                    f'the recognizer exited with code {process.returncode} before it was ready:\n'
                    + ''.join(output)
                )
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f'the recognizer was not discovered within {timeout:g} s:\n' + ''.join(output)
                )
            self.executor.spin_once(timeout_sec=0.05)
        if node.count_publishers(LABEL_TOPIC) > 1:  # one discovered only once ours started
            raise busy_domain(self.context)

    def status(self, finished: bool = False) -> ReplayStatus:
        """Return where the replay is now: the newest message sent and the newest label."""
        label = probability = latency = annotated = None
        if self.arrivals:
            arrived, estimate = self.arrivals[-1]
            best = int(np.argmax(estimate.position))
            label = estimate.name[best] if best < len(estimate.name) else str(best)
            probability = float(estimate.position[best])
            stamp = estimate.header.stamp.sec + estimate.header.stamp.nanosec * 1e-9
            annotated = annotation_at(self.contents.segments, stamp)
            sent_at = self.published_at.get(time_key(estimate.header.stamp))
            latency = (arrived - sent_at[0]) * 1e3 if sent_at else float('nan')
        return ReplayStatus(
            bag_s=(self.newest_ns - self.first_ns) * 1e-9,
            total_s=self.total_s,
            annotated=annotated,
            label=label,
            probability=probability,
            latency_ms=latency,
            labels=len(self.arrivals),
            missing=missing_input(node_counts(self.diagnostics[-1])) if self.diagnostics else 0,
            finished=finished,
        )

    def publish(self, speed: float, on_status: Optional[Callable[[ReplayStatus], None]]) -> None:
        """Publish the bag at ``speed`` from a thread while this one spins and reports status."""
        done, stop = threading.Event(), threading.Event()

        def publish_all() -> None:
            start = time.perf_counter()
            for msg in self.contents.messages:
                if stop.is_set():
                    break
                delay = start + (msg.log_ns - self.first_ns) * 1e-9 / speed - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                key = f'{msg.arm}/{msg.kind}'
                if msg.kind == 'pose':
                    self.published_at[stamp_key(msg.stamp)] = (time.perf_counter(), msg.stamp)
                self.publishers[key].publish(msg.raw)
                self.sent[key] += 1
                self.newest_ns = msg.log_ns
            done.set()

        publisher = threading.Thread(target=publish_all, daemon=True)
        publisher.start()
        report_at = time.monotonic()
        try:
            while not done.is_set():
                self.executor.spin_once(timeout_sec=0.01)
                if time.monotonic() >= report_at:
                    # discovery can take seconds here: look again while the replay runs
                    if self.node.count_publishers(LABEL_TOPIC) > 1:
                        raise busy_domain(self.context)
                    if on_status is not None:
                        on_status(self.status())
                    report_at = time.monotonic() + STATUS_PERIOD_S
        finally:
            stop.set()
            publisher.join()

    def settle(self, seconds: float) -> None:
        """Let the last labels arrive, and a diagnostics message that counts the last input.

        One issued while the node still works through its queue would count input as dropped
        that is only late; what is truly lost shows once the wait (``seconds`` + 10 at most)
        runs out.
        """
        seen = len(self.diagnostics)
        quiet_until = time.monotonic() + seconds

        def counted_everything() -> bool:
            counts = node_counts(self.diagnostics[-1])
            return all(n <= 0 for n in uncounted(self.sent, counts).values())

        while (
            time.monotonic() < quiet_until
            or len(self.diagnostics) <= seen
            or not counted_everything()
        ):
            self.executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > quiet_until + 10:
                break

    def result(self) -> LiveResult:
        """Return what the node said, each label matched to the pose that triggered it.

        Raises:
            InputError: a pose was labelled twice (two recognizers heard it).
        """
        keys = [time_key(estimate.header.stamp) for _, estimate in self.arrivals]
        if len(set(keys)) < len(keys):
            raise busy_domain(self.context)
        stamps, labels, latencies, unmatched = [], [], [], 0
        for arrived, estimate in self.arrivals:
            ns = time_key(estimate.header.stamp)
            if ns not in self.published_at:
                unmatched += 1
                continue
            sent_at, stamp = self.published_at[ns]
            stamps.append(stamp)
            labels.append(int(np.argmax(estimate.position)))  # estimate.name: the model's classes
            latencies.append(arrived - sent_at)
        counts = node_counts(self.diagnostics[-1]) if self.diagnostics else {}
        confirmed = self.confirmed
        return LiveResult(
            np.asarray(stamps),
            np.asarray(labels, dtype=np.int64),
            np.asarray(latencies),
            self.sent,
            counts,
            unmatched,
            events=self.events,
            confirmed_stamps=np.asarray([stamp_seconds(m.header.stamp) for m in confirmed]),
            confirmed_labels=np.asarray(
                [int(np.argmax(m.position)) for m in confirmed], dtype=np.int64
            ),
        )


def _drive(
    contents: BagContents,
    process: subprocess.Popen,
    output: list[str],
    context: Context,
    *,
    speed: float,
    startup_timeout: float,
    settle_seconds: float,
    on_status: Optional[Callable[[ReplayStatus], None]],
) -> LiveResult:
    """Replay ``contents`` to the started node ``process`` and return what it said."""
    driver = ReplayDriver(contents, context)
    try:
        driver.wait_for_node(process, output, startup_timeout)
        driver.publish(speed, on_status)
        driver.settle(settle_seconds)
        if on_status is not None:
            on_status(driver.status(finished=True))
    finally:
        driver.close()
    return driver.result()
