# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Offline replay: a bag's messages pushed through the OnlineRecognizer as fast as it goes."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Iterator, Optional

import numpy as np

from desk_ros.core.labelling import Recognition
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.reorder import DEFAULT_REORDER_S, StampOrder, input_order
from desk_ros.core.segments import SegmentEvent
from desk_ros.io.bag import BagContents, BagMessage

__all__ = ['ReplayResult', 'in_stamp_order', 'push', 'replay']


@dataclass
class ReplayResult:
    """Every recognition of a replay, in the order they were made."""

    stamps: np.ndarray
    labels: np.ndarray  # published class index (decoded when decoding is on)
    raw_labels: np.ndarray  # the classifier's own class index
    events: list[SegmentEvent] = field(
        default_factory=list
    )  # segment events, as the node publishes them
    # the published class's probability at each frame
    confidence: np.ndarray = field(default_factory=lambda: np.empty(0))
    # the confirmed labels (a recognizer with a lag): each confirmed frame's stamp and class
    confirmed_stamps: np.ndarray = field(default_factory=lambda: np.empty(0))
    confirmed_labels: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))


def push(recognizer: OnlineRecognizer, msg: BagMessage) -> Optional[Recognition]:
    """Push one input message of a bag; return the recognition it triggers, if any."""
    if msg.kind == 'gripper':
        recognizer.push_gripper(msg.arm, msg.stamp, msg.values[0])
        return None
    return recognizer.push_pose(msg.arm, msg.stamp, msg.values[:3], msg.values[3:])


def in_stamp_order(
    messages: Iterable[BagMessage], reference_arm: str, allowance_s: float
) -> Iterator[BagMessage]:
    """Yield a bag's messages in the order the node takes them.

    Within ``allowance_s`` of each other in stamp order, ties in the inputs' order
    (:mod:`desk_ros.core.reorder`).
    """
    tie = {key: i for i, key in enumerate(input_order(reference_arm))}
    order: StampOrder[BagMessage] = StampOrder(allowance_s, len(tie))
    for msg in messages:
        order.add(msg.stamp, tie[msg.arm, msg.kind], msg)
        yield from order.release()
    yield from order.flush()


def replay(
    contents: BagContents,
    recognizer: OnlineRecognizer,
    *,
    reorder_allowance_s: float = DEFAULT_REORDER_S,
) -> ReplayResult:
    """Push every input message of ``contents`` through ``recognizer``, as the node takes them.

    ``reorder_allowance_s``: the node's ``reorder_allowance`` (:func:`in_stamp_order`).
    """
    stamps, labels, raw, events, confidence, confirmed = [], [], [], [], [], []
    messages = in_stamp_order(contents.messages, recognizer.reference_arm, reorder_allowance_s)
    for msg in messages:
        result = push(recognizer, msg)
        if result is not None:
            stamps.append(result.stamp)
            labels.append(result.index)
            raw.append(result.raw_index)
            confidence.append(float(result.probabilities[result.index]))
            events += recognizer.segment_events(result)
            confirmed += result.confirmed
    return ReplayResult(
        np.asarray(stamps),
        np.asarray(labels, dtype=np.int64),
        np.asarray(raw, dtype=np.int64),
        events,
        np.asarray(confidence),
        np.asarray([c.stamp for c in confirmed]),
        np.asarray([int(np.argmax(c.probabilities)) for c in confirmed], dtype=np.int64),
    )
