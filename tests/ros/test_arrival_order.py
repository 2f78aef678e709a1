# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Arrival order is not a fault: the node labels from the stamps, not from DDS's delivery order.

The node holds each input message for ``reorder_allowance`` (5 ms) and takes the four inputs in
stamp order within it (desk_ros/core/reorder.py); the offline replay takes a bag's messages in
the same order. So a bag recorded from two computers, whose arms' stamps disagree by a few ms
(logged in the order the recorder received them, not in stamp order), is labelled alike live and
offline, and a clean 1 kHz stream is never "late".
"""

from dataclasses import replace
import json
import os
from pathlib import Path
import struct
import subprocess
import sys

from conftest import ROOT
import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer

from desk_ros.core.model import default_model_path
from desk_ros.core.stamps import sec_nanosec
from desk_ros.core.trial import ArmSeries
from desk_ros.io.bag import write_bag
from desk_ros.ros.bag_evaluation import evaluate_bag
from desk_ros.ros.live import recognizer_command, stop_node, stoppable

pytestmark = pytest.mark.runtime
EXCERPT_S = 24.0  # of a real trial: 24 s live at 1x
JITTER_S = 0.003  # the right arm's stamps off by up to this, either way (another computer's clock)


def excerpt(trial, seconds: float):
    """Return the first ``seconds`` of a trial, its segments cut to them."""
    end = trial.start + seconds
    arms = {}
    for arm, series in trial.arms.items():
        keep = series.time < end
        arms[arm] = ArmSeries(series.time[keep], series.frame[keep])
    segments = [replace(s, end=min(s.end, end)) for s in trial.segments if s.start < end]
    return replace(trial, arms=arms, segments=segments)


def with_jittered_stamps(source: Path, target: Path, arm: str, jitter_s: float) -> int:
    """Copy a bag as another computer would have sent ``arm``'s messages to the recorder.

    Their header stamps move by up to ``jitter_s`` either way (that computer's clock), and they
    are logged ``jitter_s`` after the other arm's of the same sample (the network). The stamp is
    the first field after the CDR header of both PoseStamped and JointState. Returns how many
    messages the copy logs after one of a later stamp.
    """
    rng = np.random.default_rng(7)
    shift: dict[int, float] = {}  # one shift per sample: an arm's pose and gripper alike
    newest, inverted = -np.inf, 0
    with Reader(source) as reader, Writer(target, version=9) as writer:
        added = {
            c.id: writer.add_connection(
                c.topic,
                c.msgtype,
                msgdef=c.msgdef.data,
                rihs01=c.digest,
                serialization_format=c.ext.serialization_format,
                offered_qos_profiles=c.ext.offered_qos_profiles,
            )
            for c in reader.connections
        }
        messages = []  # (log time, connection, bytes, stamp: None off the arms' topics)
        for conn, log_ns, raw in reader.messages():
            stamp = None
            if conn.topic.startswith(('/desk/left/', '/desk/right/')):
                sec, nanosec = struct.unpack_from('<iI', raw, 4)
                stamp = sec + nanosec * 1e-9
            if conn.topic.startswith(f'/desk/{arm}/'):
                key = sec * 1_000_000_000 + nanosec
                stamp += shift.setdefault(key, rng.uniform(-jitter_s, jitter_s))
                raw = bytearray(raw)
                struct.pack_into('<iI', raw, 4, *sec_nanosec(stamp))
                raw, log_ns = bytes(raw), log_ns + round(jitter_s * 1e9)
            messages.append((log_ns, conn.id, raw, stamp))
        for log_ns, conn_id, raw, stamp in sorted(messages, key=lambda m: m[0]):
            if stamp is not None:
                inverted += stamp < newest
                newest = max(newest, stamp)
            writer.write(added[conn_id], log_ns, raw)
    return inverted


@pytest.fixture(scope='module')
def jittered_bag(real_trial, tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp('jittered')
    write_bag(excerpt(real_trial, EXCERPT_S), folder / 'clean')
    inverted = with_jittered_stamps(folder / 'clean', folder / 'bag', 'right', JITTER_S)
    assert inverted > 50  # the recorder's order is not the stamps' order
    return folder / 'bag'


@pytest.mark.parametrize('speed', [1.0, 4.0])
def test_a_bag_whose_arms_clocks_disagree_by_ms_is_labelled_live_as_offline(jittered_bag, speed):
    result = evaluate_bag(jittered_bag, default_model_path(), 'both', speed=speed)
    agreement = result.agreement
    print(
        f'{speed:g}x: {agreement.agreeing} of {agreement.compared} frames alike live and '
        f'offline, input anomalies {agreement.input_anomalies}'
    )
    assert agreement.compared > 0.9 * len(result.offline.frames.stamps)
    assert agreement.share >= 0.995
    # taken as logged, the right arm's earlier-stamped samples came after the left pose's label:
    # on a 40 s excerpt, 158 of 344 late at 1x, 115 at 4x without the allowance. A sender
    # starved for longer than the allowance (a loaded machine: 6 under two CPU hogs) still
    # delivers one late, counted
    late = sum(n for k, n in agreement.input_anomalies.items() if k.startswith('late_'))
    assert late <= 0.05 * agreement.compared, agreement.input_anomalies


def test_a_clean_1_khz_stream_has_next_to_no_sample_late():
    """The benchmark's driver: each tick publishes the reference arm's pose before the other's."""
    env = dict(os.environ)
    node = subprocess.Popen(
        stoppable(recognizer_command(None, {'trigger': 'rate', 'rate_hz': 100.0})),
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        driver = subprocess.run(
            [sys.executable, str(ROOT / 'bench' / 'drive.py'), '--rate', '1000', '--seconds', '6'],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
    finally:
        stop_node(node)
    result = json.loads(driver.stdout.splitlines()[-1])
    print({k: result[k] for k in ('sent_per_topic', 'late', 'periods_naming_late', 'dropped')})
    assert result['sent_per_topic'] > 3000
    # without the allowance: 322-636 of 92,000 late in 23 s (0.4-0.7 %), named in 21 of 22
    # periods; under two CPU hogs a starved driver still sends some of a tick's messages late
    # (3, 4 and 19 of 36,000 in three runs, each late sample a WARN for its period: 1 of 8 and
    # 4 of 7 periods), so the periods are printed, not bounded
    assert sum(result['late'].values()) <= 0.001 * 4 * result['sent_per_topic'], result['late']
