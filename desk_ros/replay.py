# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Offline replay: a bag's messages pushed through the OnlineRecognizer as fast as it goes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from desk_ros.bag import BagContents
from desk_ros.recognizer import OnlineRecognizer


@dataclass
class ReplayResult:
    """Every recognition of a replay, in log order."""

    stamps: np.ndarray
    labels: np.ndarray  # published class index (decoded when decoding is on)
    raw_labels: np.ndarray  # the classifier's own class index
    events: list = field(default_factory=list)  # segment events, as the node publishes them


def replay(contents: BagContents, recognizer: OnlineRecognizer) -> ReplayResult:
    """Push every input message of ``contents`` through ``recognizer``."""
    stamps, labels, raw, events = [], [], [], []
    for msg in contents.messages:
        if msg.kind == 'gripper':
            recognizer.push_gripper(msg.arm, msg.stamp, msg.values[0])
            continue
        result = recognizer.push_pose(msg.arm, msg.stamp, msg.values[:3], msg.values[3:])
        if result is not None:
            stamps.append(result.stamp)
            labels.append(result.index)
            raw.append(result.raw_index)
            events += recognizer.segment_events(result)
    return ReplayResult(
        np.asarray(stamps),
        np.asarray(labels, dtype=np.int64),
        np.asarray(raw, dtype=np.int64),
        events,
    )
