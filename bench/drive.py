# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark driver: publishes both arms' poses and grippers at a fixed rate and times the labels.

Run as its own process by ``bench/benchmark.py``. Stamps are the publish
time; the motion is a smooth synthetic one (not DESK data), enough to keep
the recognizer classifying. Like a timer-driven robot driver, ticks the
driver missed while its process stalled (more than ``STALL_S``) are
skipped, not sent late in one burst; stalls and skips are counted. Prints
one JSON line of results on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Header

from desk_ros.core.inputs import input_topic
from desk_ros.core.recognizer_status import per_topic
from desk_ros.core.stamps import NANOSECONDS, stamp_key

ARMS = ('left', 'right')
# later than this, missed ticks are skipped (shorter lateness is caught up, as before)
STALL_S = 0.01


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        '--rate', type=float, required=True, help='messages per second on each of the 4 topics'
    )
    parser.add_argument('--seconds', type=float, required=True)
    parser.add_argument('--node', default='recognizer')
    parser.add_argument(
        '--warmup', type=float, default=3.0, help='seconds driven before measuring'
    )
    args = parser.parse_args()

    rclpy.init()
    node = rclpy.create_node('bench_driver')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    poses = {
        a: node.create_publisher(
            PoseStamped, '/' + input_topic(a, 'pose'), qos_profile_sensor_data
        )
        for a in ARMS
    }
    grippers = {
        a: node.create_publisher(
            JointState, '/' + input_topic(a, 'gripper'), qos_profile_sensor_data
        )
        for a in ARMS
    }
    reliable = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    arrivals, diagnostics = [], []
    node.create_subscription(
        Header,
        f'/{args.node}/surgeme_stamped',
        lambda m: arrivals.append((time.perf_counter(), m.stamp.sec, m.stamp.nanosec)),
        reliable,
    )
    node.create_subscription(
        DiagnosticArray,
        '/diagnostics',
        lambda m: diagnostics.append((time.perf_counter(), m)),
        reliable,
    )
    deadline = time.monotonic() + 60
    while not (
        all(p.get_subscription_count() for p in list(poses.values()) + list(grippers.values()))
        and diagnostics
    ):
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'recognizer not discovered within 60 s'}))
            return 1
    print('READY', flush=True, file=sys.stderr)

    pose, joint = PoseStamped(), JointState(name=['gripper'], position=[0.0])
    published_at, sent, skipped, stalls = {}, 0, 0, 0
    period = 1.0 / args.rate
    start = time.perf_counter()
    total = args.warmup + args.seconds
    measure_from = start + args.warmup
    tick = 0
    while True:
        due = start + tick * period
        now = time.perf_counter()
        if due - now > 0.0005:
            executor.spin_once(timeout_sec=min(due - now - 0.0003, 0.002))
            continue
        if now - start > total:
            break
        behind = int((now - due) / period) if now - due > STALL_S else 0
        if behind:  # the process stalled: skip the missed ticks
            tick += behind
            skipped += behind
            stalls += 1
        ns = time.time_ns()
        sec, nsec = divmod(ns, NANOSECONDS)
        phase = 2 * math.pi * 0.2 * tick * period
        for i, arm in enumerate(ARMS):
            joint.header.stamp.sec, joint.header.stamp.nanosec = sec, nsec
            joint.position = [0.5 + 0.5 * math.sin(phase + i)]
            grippers[arm].publish(joint)
            pose.header.stamp.sec, pose.header.stamp.nanosec = sec, nsec
            pose.pose.position.x = 0.35 + 0.05 * math.sin(phase + i)
            pose.pose.position.y = 0.05 * math.cos(phase + i) * (1 if i else -1)
            pose.pose.position.z = 0.1 + 0.02 * math.sin(2 * phase)
            pose.pose.orientation.z, pose.pose.orientation.w = (
                math.sin(0.1 * phase),
                math.cos(0.1 * phase),
            )
            if arm == 'left' and time.perf_counter() >= measure_from:
                published_at[stamp_key(ns * 1e-9)] = time.perf_counter()
            poses[arm].publish(pose)
        sent += 1
        tick += 1
    end = time.perf_counter()
    settle = time.monotonic() + 1.5
    seen = len(diagnostics)
    while time.monotonic() < settle or len(diagnostics) <= seen:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() > settle + 5:
            break
    latencies, labels_measured = [], 0
    for arrived, sec, nsec in arrivals:
        key = sec * NANOSECONDS + nsec
        if measure_from <= arrived <= end:
            labels_measured += 1
        if key in published_at:
            latencies.append(arrived - published_at[key])
    counts = (
        {kv.key: kv.value for kv in diagnostics[-1][1].status[0].values} if diagnostics else {}
    )
    # what the diagnostics said while driven (after the warm-up, which fills the window)
    measured = [m.status[0] for t, m in diagnostics if measure_from <= t <= end + 1.0]
    warnings = sorted({s.message for s in measured if s.level != DiagnosticStatus.OK})
    received = per_topic(counts, 'received')
    lat = np.asarray(latencies)
    half = len(lat) // 2
    print(
        json.dumps(
            {
                'rate_hz': args.rate,
                'seconds': end - measure_from,
                'sent_per_topic': sent,
                'driver_stalls': stalls,
                'driver_ticks_skipped': skipped,
                'received': received,
                'dropped': {k: sent - v for k, v in received.items()},
                'labels': len(arrivals),
                'labels_per_s': labels_measured / max(end - measure_from, 1e-9),
                'latency_ms': {f'p{q}': float(1e3 * np.percentile(lat, q)) for q in (50, 99)}
                if len(lat)
                else {},
                'latency_p50_ms_first_half': float(1e3 * np.median(lat[:half])) if half else None,
                'latency_p50_ms_second_half': float(1e3 * np.median(lat[half:])) if half else None,
                'node_backend': counts.get('model_backend'),
                'node_missing': sum(per_topic(counts, 'missing').values()),
                'diagnostics_periods': len(measured),
                'periods_not_ok': sum(s.level != DiagnosticStatus.OK for s in measured),
                'warnings': warnings,
                'periods_naming_late': sum('late' in s.message for s in measured),
                'late': {k: v for k, v in per_topic(counts, 'late').items() if v},
            }
        )
    )
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
