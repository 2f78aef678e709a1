# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Soak and overload benchmark: the node under minutes of steady input, a burst and 2 kHz.

The node runs as its own process (the shipped model, queue depth 5); this
script publishes both arms' poses and grippers on its own DDS domain
(a smooth synthetic motion, not DESK data; stamps advance by one period of
the phase's rate per sample and stand still while the script reads the
node's counts between phases, so that a gap in the stamps is a lost sample;
the burst's stamps are 0.5 ms apart) and reads
the node's own counts from /diagnostics. Per phase it prints what was sent,
what the node received, the losses it counted (publisher sequence numbers;
stamp gaps), the true losses (sent - received), labels, whether the node
said it was overloaded, its CPU use and RSS.

    python bench/soak.py [--steady 180] [--burst 5000] [--fast-seconds 20]
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import psutil
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from desk_ros.core.inputs import input_topic
from desk_ros.core.model import default_model_path
from desk_ros.ros.live import recognizer_command, stop_node, stoppable

INPUTS = [(arm, kind) for arm in ('left', 'right') for kind in ('pose', 'gripper')]


class Driver:
    """Publishes the four inputs and listens to the node's labels and diagnostics."""

    def __init__(self, context):
        self.node = rclpy.create_node('soak_driver', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.pubs = {
            (arm, kind): self.node.create_publisher(
                PoseStamped if kind == 'pose' else JointState,
                '/' + input_topic(arm, kind),
                qos_profile_sensor_data,
            )
            for arm, kind in INPUTS
        }
        reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.labels = 0
        self.diagnostics = []
        self.node.create_subscription(Header, '/recognizer/surgeme_stamped', self._label, reliable)
        self.node.create_subscription(
            DiagnosticArray, '/diagnostics', self.diagnostics.append, reliable
        )
        self.sent = 0
        self.clock = time.time()

    def _label(self, _msg) -> None:
        self.labels += 1

    def tick(self, step_s: float) -> None:
        """One sample on every input, stamped ``step_s`` after the previous one."""
        self.clock += step_s
        now = self.clock
        sec, nsec = int(now), int((now % 1) * 1e9)
        phase = now * 0.5
        for arm, kind in INPUTS:
            if kind == 'gripper':
                msg = JointState(position=[0.5 + 0.5 * math.sin(phase)])
            else:
                msg = PoseStamped()
                msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
                    0.35 + 0.05 * math.sin(phase),
                    0.05 * math.cos(phase),
                    0.07,
                )
                msg.pose.orientation.w = 1.0
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nsec
            self.pubs[arm, kind].publish(msg)
        self.sent += 1

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def counts(self) -> dict:
        """Return the node's cumulative counts from its newest diagnostics."""
        self.spin(1.5)
        status = self.diagnostics[-1].status[0]
        return {kv.key: kv.value for kv in status.values} | {'_message': status.message}


def run_phase(
    driver: Driver,
    process: psutil.Process,
    name: str,
    rate_hz: float,
    seconds: float,
    burst: int = 0,
) -> dict:
    before, labels0, sent0 = driver.counts(), driver.labels, driver.sent
    diag0 = len(driver.diagnostics)
    cpu0, t0 = sum(process.cpu_times()[:2]), time.monotonic()
    if burst:
        for _ in range(burst):
            driver.tick(0.0005)
    else:
        period, next_tick, end = 1.0 / rate_hz, time.monotonic(), time.monotonic() + seconds
        while time.monotonic() < end:
            if time.monotonic() >= next_tick:
                driver.tick(period)
                next_tick += period
            driver.executor.spin_once(timeout_sec=0)
    t1, cpu1 = time.monotonic(), sum(process.cpu_times()[:2])
    after = driver.counts()
    delta = lambda key: int(after.get(key, 0)) - int(before.get(key, 0))  # noqa: E731
    sent = driver.sent - sent0
    received = [delta(f'received_{a}_{k}') for a, k in INPUTS]
    return {
        'phase': name,
        'seconds': t1 - t0,
        'sent_per_topic': sent,
        'received_per_topic': min(received),
        'true_lost': 4 * sent - sum(received),
        'lost_counted': sum(delta(f'lost_{a}_{k}') for a, k in INPUTS),
        'missing_counted': sum(delta(f'missing_{a}_{k}') for a, k in INPUTS),
        'labels': driver.labels - labels0,
        'overload_said': any(
            'overloaded' in d.status[0].message for d in driver.diagnostics[diag0:]
        ),
        'cpu_cores': (cpu1 - cpu0) / (t1 - t0),
        'rss_mb': process.memory_info().rss / 1e6,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--steady', type=float, default=180.0, help='seconds at 100 Hz per topic')
    parser.add_argument(
        '--burst', type=int, default=5000, help='messages per topic, as fast as they go'
    )
    parser.add_argument(
        '--fast-seconds', type=float, default=20.0, help='seconds at 2 kHz per topic'
    )
    parser.add_argument('--domain-id', type=int, default=87)
    args = parser.parse_args(argv)
    env = dict(
        os.environ, ROS_DOMAIN_ID=str(args.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST'
    )
    node = subprocess.Popen(
        stoppable(recognizer_command(default_model_path(), {'diagnostics_period': 1.0})),
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=args.domain_id)
    rows = []
    try:
        process = psutil.Process(node.pid)
        driver = Driver(context)
        while not all(p.get_subscription_count() for p in driver.pubs.values()):
            driver.spin(0.2)
        rows.append(run_phase(driver, process, 'warm-up, 100 Hz', 100.0, 5.0))
        rows.append(run_phase(driver, process, '100 Hz steady', 100.0, args.steady))
        rows.append(
            run_phase(driver, process, f'burst of {args.burst}', 0.0, 0.0, burst=args.burst)
        )
        rows.append(run_phase(driver, process, '100 Hz after the burst', 100.0, 10.0))
        rows.append(run_phase(driver, process, '2 kHz', 2000.0, args.fast_seconds))
        rows.append(run_phase(driver, process, '100 Hz after 2 kHz', 100.0, 10.0))
    finally:
        stop_node(node)
        rclpy.try_shutdown(context=context)
    columns = list(rows[0])
    print('| ' + ' | '.join(columns) + ' |')
    print('|' + '---|' * len(columns))
    for row in rows:
        print(
            '| '
            + ' | '.join(f'{v:.2f}' if isinstance(v, float) else str(v) for v in row.values())
            + ' |'
        )
    print(f'node exit code {node.returncode}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
