# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Replay evaluation: what a replay said, scored against the bag's annotations.

:func:`offline_run` pushes a bag through the core in this process; a live run
(:func:`desk_ros.ros.live.live_replay`) gives a :class:`LiveResult`, scored by
:func:`live_run`. :class:`BagEvaluation` holds either or both and how far they agree
(:func:`compare`, :func:`compare_events`); :mod:`desk_ros.io.evaluation_report` turns a list
of them into the report. Nothing here needs ROS: a live result is plain data.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
import time
from typing import Optional

import numpy as np

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.labelling import SegmentSource
from desk_ros.core.model import load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.recognizer_status import per_topic
from desk_ros.core.reorder import DEFAULT_REORDER_S
from desk_ros.core.scoring import (
    FrameScores,
    SegmentTally,
    events_tally,
    score,
)
from desk_ros.core.segments import SegmentEvent
from desk_ros.core.stamps import stamp_key
from desk_ros.core.trial import Segment
from desk_ros.io.bag import BagContents
from desk_ros.io.replay import ReplayResult, replay

__all__ = [
    'ANOMALY_PREFIXES',
    'Agreement',
    'BagEvaluation',
    'EventAgreement',
    'LiveResult',
    'LiveRun',
    'OfflineRun',
    'compare',
    'compare_events',
    'duration',
    'event_key',
    'latency_ms',
    'live_run',
    'missing_per_topic',
    'offline_run',
    'uncounted',
]

ANOMALY_PREFIXES = ('late_', 'rejected_out_of_order_')


@dataclass
class LiveResult:
    """What the node said during a live replay, and what it was sent."""

    stamps: np.ndarray  # header stamp of the pose that triggered each label
    labels: np.ndarray  # surgeme index of each label
    latencies_s: np.ndarray  # publish of the triggering pose -> arrival of its label
    sent: dict[str, int]  # messages published per topic
    node_counts: dict[str, str]  # the node's counters, from its last /diagnostics message
    unmatched_labels: int = 0  # labels whose stamp was never sent (should be 0)
    returncode: Optional[int] = None
    node_output: str = ''  # what the node printed
    events: list[SegmentEvent] = field(default_factory=list)  # segment events, in order
    # ~/surgeme_confirmed: each confirmed frame's stamp and class
    confirmed_stamps: np.ndarray = field(default_factory=lambda: np.empty(0))
    confirmed_labels: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    # (level 0 OK / 1 WARN / 2 ERROR, message) of each /diagnostics status of the node, in order
    statuses: list[tuple[int, str]] = field(default_factory=list)
    # how long the sender fell behind the bag's clock, in all (its process not scheduled): the
    # replay went on from there, as a robot does, so the node saw those pauses
    sender_stalled_s: float = 0.0

    def dropped(self) -> dict[str, int]:
        """Per topic: messages sent that the node never counted as received."""
        return uncounted(self.sent, self.node_counts)


def uncounted(sent: dict[str, int], node_counts: dict[str, str]) -> dict[str, int]:
    """Per topic: how many of the messages ``sent`` the node's counters do not count received."""
    received = per_topic(node_counts, 'received')
    return {topic: n - received[topic] for topic, n in sent.items()}


@dataclass(frozen=True)
class OfflineRun:
    """A bag through the core in this process: its labels, scores and segment events."""

    frames: ReplayResult
    scores: FrameScores
    raw_scores: Optional[FrameScores]  # the classifier's own labels, when decoding is on
    segments: SegmentTally
    seconds: float
    skipped: dict[str, int]  # windows skipped and samples rejected, by counter
    missing: dict[str, int]  # input samples missing from the bag's stamps, per topic
    confirmed_scores: Optional[FrameScores] = None  # the confirmed labels, when there are any


@dataclass(frozen=True)
class LiveRun:
    """A bag through the installed node over DDS: its labels, scores and segment events."""

    result: LiveResult
    scores: FrameScores
    segments: SegmentTally
    latency_ms: dict[str, float]  # p50, p95, p99
    dropped: dict[str, int]  # per topic: sent, never received
    missing: dict[str, int]  # per topic: what the node counted missing from the stamps
    confirmed_scores: Optional[FrameScores] = None


@dataclass(frozen=True)
class Agreement:
    """Offline and live labels compared on the frames the live run scored."""

    compared: int
    agreeing: int
    live_only: int  # live labels with no offline label at the same stamp
    # late / out-of-order / dropped input, counted
    input_anomalies: dict[str, int] = field(default_factory=dict)

    @property
    def share(self) -> float:
        return self.agreeing / self.compared if self.compared else float('nan')

    @property
    def explained(self) -> bool:
        """Return True when late, out-of-order or dropped input lies behind each disagreement."""
        return self.agreeing == self.compared or sum(self.input_anomalies.values()) > 0


@dataclass(frozen=True)
class EventAgreement:
    """Offline segment events and how many of them the live node published identically."""

    offline: int
    identical: int
    live: int


@dataclass
class BagEvaluation:
    """One bag's evaluation: offline, live, or both and how far they agree."""

    bag: Path
    segments: list[Segment]  # indexed into the model's classes
    classes: tuple[str, ...]  # the model's
    duration_s: float
    offline: Optional[OfflineRun] = None
    live: Optional[LiveRun] = None
    agreement: Optional[Agreement] = None  # both modes
    event_agreement: Optional[EventAgreement] = None  # both modes
    confirmed_agreement: Optional[Agreement] = None  # both modes, with confirmed labels
    lag_s: float = DEFAULT_LAG_S  # how far back the confirmed labels were, offline and live


def duration(contents: BagContents) -> float:
    """Return the seconds between a bag's first and last input stamps."""
    stamps = [m.stamp for m in contents.messages]
    return (max(stamps) - min(stamps)) if stamps else 0.0


def offline_run(
    contents: BagContents,
    model: Path,
    segments: list[Segment],
    *,
    lag_s: float = DEFAULT_LAG_S,
    segments_from: SegmentSource = 'causal',
    reorder_allowance_s: float = DEFAULT_REORDER_S,
) -> OfflineRun:
    """Push a bag through a fresh recognizer of ``model`` and score it against ``segments``.

    ``segments`` index the model's classes; the recognizer reads grippers in the range of
    the mapping the bag was read with, confirms labels ``lag_s`` back (the node's default),
    issues segment events from the ``segments_from`` labels and takes the messages in stamp
    order within ``reorder_allowance_s`` (the node's parameters).
    """
    started = time.perf_counter()
    mapping = contents.mapping
    recognizer = OnlineRecognizer(
        load_model(model, row_kind='online'),
        gripper_range=(mapping.gripper_closed, mapping.gripper_open),
        lag_s=lag_s,
        segments_from=segments_from,
    )
    classes = recognizer.model.classes
    frames = replay(contents, recognizer, reorder_allowance_s=reorder_allowance_s)
    seconds = time.perf_counter() - started
    confirmed = None
    if recognizer.labels.smoother is not None:
        confirmed = score(
            frames.confirmed_stamps, frames.confirmed_labels, segments=segments, classes=classes
        )
    return OfflineRun(
        frames,
        score(frames.stamps, frames.labels, segments=segments, classes=classes),
        None
        if recognizer.labels.decoder is None
        else score(frames.stamps, frames.raw_labels, segments=segments, classes=classes),
        events_tally(frames.events, segments),
        seconds,
        {k: v for k, v in recognizer.counts.items() if k.startswith(('skipped', 'rejected'))},
        missing_per_topic(recognizer.counts),
        confirmed,
    )


def live_run(result: LiveResult, segments: list[Segment], classes: tuple[str, ...]) -> LiveRun:
    """Score what the node said during a live replay against ``segments`` (of ``classes``)."""
    return LiveRun(
        result,
        score(result.stamps, result.labels, segments=segments, classes=classes),
        events_tally(result.events, segments),
        latency_ms(result.latencies_s),
        result.dropped(),
        missing_per_topic(result.node_counts),
        score(result.confirmed_stamps, result.confirmed_labels, segments=segments, classes=classes)
        if len(result.confirmed_stamps)
        else None,
    )


def compare(offline: ReplayResult, live: LiveResult, *, confirmed: bool = False) -> Agreement:
    """Return how often the live node said what the offline replay says at the same stamp.

    ``confirmed``: compare the confirmed labels instead of the causal ones.
    """
    if confirmed:
        offline_labels = zip(offline.confirmed_stamps, offline.confirmed_labels, strict=True)
        live_stamps, live_labels = live.confirmed_stamps, live.confirmed_labels
    else:
        offline_labels = zip(offline.stamps, offline.labels, strict=True)
        live_stamps, live_labels = live.stamps, live.labels
    offline = {stamp_key(s): int(label) for s, label in offline_labels}
    matched = [
        (offline[stamp_key(s)], int(label))
        for s, label in zip(live_stamps, live_labels, strict=True)
        if stamp_key(s) in offline
    ]
    anomalies = {
        k: int(v)
        for k, v in live.node_counts.items()
        if k.startswith(ANOMALY_PREFIXES) and int(v) > 0
    }
    anomalies.update({f'dropped_{k}': v for k, v in live.dropped().items() if v > 0})
    return Agreement(
        len(matched), sum(a == b for a, b in matched), len(live_stamps) - len(matched), anomalies
    )


def event_key(event: SegmentEvent) -> tuple[object, ...]:
    """Identify a segment event by everything it says (stamps to the nanosecond)."""
    end = None if event.end is None else stamp_key(event.end)
    failure = None if event.failure_probability is None else round(event.failure_probability, 9)
    return (
        event.kind,
        event.surgeme,
        stamp_key(event.start),
        end,
        stamp_key(event.stamp),
        event.frames,
        failure,
        event.failed,
    )


def compare_events(offline: list[SegmentEvent], live: list[SegmentEvent]) -> EventAgreement:
    """Return how many offline segment events the live node published identically."""
    live_keys = Counter(event_key(e) for e in live)
    same = 0
    for event in offline:
        key = event_key(event)
        if live_keys[key]:
            live_keys[key] -= 1
            same += 1
    return EventAgreement(len(offline), same, len(live))


def latency_ms(latencies_s: np.ndarray) -> dict[str, float]:
    """Return p50, p95 and p99 of latencies, in milliseconds."""
    if len(latencies_s) == 0:
        return {'p50': float('nan'), 'p95': float('nan'), 'p99': float('nan')}
    return {f'p{q}': float(1e3 * np.percentile(latencies_s, q)) for q in (50, 95, 99)}


def missing_per_topic(counts: dict[str, int]) -> dict[str, int]:
    """Return the input samples counted missing (gaps in the stamps) per topic; zeros left out."""
    return {topic: int(n) for topic, n in sorted(per_topic(counts, 'missing').items()) if n}
