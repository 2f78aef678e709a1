# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The replay's side of a live run: publish a bag's inputs to a started node, collect its answers.

What the node publishes is heard on its topics (labels, confirmed labels, segment events,
/diagnostics); a label is matched to the pose that triggered it by header stamp, its latency
measured on this process's clock.
"""

from __future__ import annotations

import subprocess
import threading
import time
from typing import Callable, Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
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
    'drive',
    'missing_input',
    'node_counts',
]

NODE_NAME = 'recognizer'
MSG_TYPES = {'pose': PoseStamped, 'gripper': JointState}
LABEL_TOPIC = f'/{NODE_NAME}/surgeme_estimate'
CONFIRMED_TOPIC = f'/{NODE_NAME}/surgeme_confirmed'
EVENTS_TOPIC = f'/{NODE_NAME}/segment_events'
STATUS_PERIOD_S = 0.25  # how often a replay reports where it is
DISCOVERY_S = 2.0  # how long a replay listens for another recognizer before starting its own
# a sender later than this behind the bag's clock (its process was not scheduled) goes on from
# where it is, as a robot would, instead of sending what it missed in one burst: a burst longer
# than the node's queue is lost (under two CPU hogs, 0.37 s: 153 messages of a 240 Hz bag)
STALL_S = 0.02


def busy_domain(context: Context, listener: str = '') -> InputError:
    """Return the error of a replay on a domain where another recognizer publishes labels.

    ``listener``: the input topic another node subscribes to (it would hear the replay).
    """
    what = (
        f'another node subscribes to {listener} on ROS domain {context.get_domain_id()}: it '
        "would take the replay's input as its own"
        if listener
        else f'another recognizer publishes {LABEL_TOPIC} on ROS domain '
        f"{context.get_domain_id()}: its labels would count as this replay's"
    )
    return InputError(f'{what}; replay on a domain of its own (--domain-id)')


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
        self.stalled_s = 0.0  # how far the sender fell behind the bag's clock, in all
        # publication time and stamp of each pose, by its stamp's key
        self.published_at: dict[int, tuple[float, float]] = {}
        messages = contents.messages
        self.first_ns = messages[0].log_ns if messages else 0
        self.total_s = (messages[-1].log_ns - self.first_ns) * 1e-9 if messages else 0.0
        self.newest_ns = self.first_ns

    def close(self) -> None:
        """Destroy the replay's node."""
        self.node.destroy_node()

    def refuse_another_listener(self) -> None:
        """Raise when a second recognizer publishes labels, or a second node takes the input.

        Raises:
            InputError: what listens, where.
        """
        if self.node.count_publishers(LABEL_TOPIC) > 1:
            raise busy_domain(self.context)
        for publisher in self.publishers.values():
            if publisher.get_subscription_count() > 1:
                raise busy_domain(self.context, publisher.topic_name)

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
        # another recognizer, or anything else listening to the inputs, discovered only once ours
        # started: refused before the first message, not after its labels counted
        settle = time.monotonic() + DISCOVERY_S
        while time.monotonic() < settle:
            self.refuse_another_listener()
            self.executor.spin_once(timeout_sec=0.05)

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
                elif delay < -STALL_S:  # the sender stalled: the bag's clock waits for it
                    start -= delay
                    self.stalled_s -= delay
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
                    self.refuse_another_listener()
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
            statuses=[
                (int.from_bytes(d.status[0].level, 'little'), d.status[0].message)
                for d in self.diagnostics
            ],
            sender_stalled_s=self.stalled_s,
        )


def drive(
    contents: BagContents,
    process: subprocess.Popen,
    *,
    output: list[str],
    context: Context,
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
