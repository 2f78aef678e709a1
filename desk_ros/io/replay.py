# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Offline replay: a bag's messages pushed through the OnlineRecognizer as fast as it goes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from desk_ros.core.labelling import Recognition
from desk_ros.core.reception import Reception, Sample, Taken
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.reorder import DEFAULT_REORDER_S
from desk_ros.core.segments import SegmentEvent
from desk_ros.io.bag import BagContents, BagMessage

__all__ = ['ReplayResult', 'replay', 'taken']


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


def taken(msg: BagMessage) -> Taken:
    """Return a bag's input message as the node takes it (no sequence number: none lost)."""
    return Taken((msg.arm, msg.kind), Sample(msg.stamp, msg.values))


def replay(
    contents: BagContents,
    recognizer: OnlineRecognizer,
    *,
    reorder_allowance_s: float = DEFAULT_REORDER_S,
) -> ReplayResult:
    """Push every input message of ``contents`` through ``recognizer``, as the node takes them.

    Through a :class:`~desk_ros.core.reception.Reception`: in stamp order within
    ``reorder_allowance_s`` (the node's ``reorder_allowance``), ties in the inputs' order.
    """
    stamps, labels, raw, events, confidence, confirmed = [], [], [], [], [], []

    def keep(result: Recognition) -> None:
        stamps.append(result.stamp)
        labels.append(result.index)
        raw.append(result.raw_index)
        confidence.append(float(result.probabilities[result.index]))
        events.extend(result.events)
        confirmed.extend(result.confirmed)

    reception = Reception(recognizer, allowance_s=reorder_allowance_s, on_recognition=keep)
    for msg in contents.messages:
        reception.take([taken(msg)])
    reception.flush()
    return ReplayResult(
        np.asarray(stamps),
        np.asarray(labels, dtype=np.int64),
        np.asarray(raw, dtype=np.int64),
        events,
        np.asarray(confidence),
        np.asarray([c.stamp for c in confirmed]),
        np.asarray([int(np.argmax(c.probabilities)) for c in confirmed], dtype=np.int64),
    )
