# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Segments of the published label stream: events, a confidence gate, failure probabilities.

:class:`ConfidenceGate` holds the published label until another surgeme is confident enough
(per-class thresholds; the authors' YuMi execution code gates its surgemes the same way).
:class:`SegmentTracker` turns the stream of labels into segment events: a ``start`` event at
a segment's first frame and an ``end`` event once the next segment begins, with the segment's
stamps, mean confidence and, when the model carries an :class:`OutcomeModel`, the probability
that the attempt failed, computed from the kinematics inside the segment.

Events travel as JSON text (:meth:`SegmentEvent.to_json`, :func:`parse_segment_event`); the
schema is in the README (Segment events).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
import json
import sys
from typing import Literal, Optional

import numpy as np
from numpy.typing import ArrayLike

from desk_ros.core.errors import SegmentEventError
from desk_ros.core.fields import Fields, refuse_constant, shorten

__all__ = [
    'ANY_NUMBER',
    'ARM_FEATURES',
    'ConfidenceGate',
    'DWELL_SPEED',
    'EVENT_FIELDS',
    'EVENT_KINDS',
    'EventKind',
    'LOOK_AHEAD_S',
    'OUTCOME_FEATURES',
    'OutcomeModel',
    'SEGMENT_GAP_S',
    'SegmentEvent',
    'SegmentTracker',
    'gated',
    'outcome_features',
    'parse_segment_event',
]

# a pause between two labelled frames longer than this ends the open segment
SEGMENT_GAP_S = 2.0
# an arm slower than this (m/s) dwells
DWELL_SPEED = 0.01
# a stamp, start or confidence may be any finite number
ANY_NUMBER = sys.float_info.max
EventKind = Literal['start', 'end', 'outcome']
EVENT_KINDS: tuple[EventKind, ...] = ('start', 'end', 'outcome')
EVENT_FIELDS = (
    'kind',
    'surgeme',
    'start',
    'end',
    'stamp',
    'frames',
    'confidence',
    'failure_probability',
    'failed',
)
ARM_FEATURES = (
    'path_m',
    'net_m',
    'z_change_m',
    'z_rise_m',
    'dwell_share',
    'rotation_rad',
    'gripper_first',
    'gripper_last',
    'gripper_min',
    'gripper_max',
    'gripper_reversals',
)
# the outcome of an attempt is judged on its own frames and this many seconds after it (what
# follows a failed grasp: the gripper opening again instead of the lift)
LOOK_AHEAD_S = 1.0
OUTCOME_FEATURES = ('duration_s',) + tuple(
    f'{part}{role}_{name}'
    for part in ('', 'after_')
    for role in ('active', 'other')
    for name in ARM_FEATURES
)


@dataclass(frozen=True)
class SegmentEvent:
    """A segment began (``start``), ended (``end``) or was judged (``outcome``).

    ``start`` and ``end`` are the stamps of the segment's first and last frames (``end`` is
    None in a start event), ``stamp`` the frame at which the event was issued (a start event
    at its first frame, an end event at the first frame of the next segment or after a
    pause, an outcome event :data:`LOOK_AHEAD_S` after the segment's last frame),
    ``confidence`` the mean published probability of the surgeme over the segment's frames.
    Only outcome events carry ``failure_probability`` and ``failed`` (the probability at or
    above the model's threshold).
    """

    kind: EventKind
    surgeme: str
    start: float
    end: Optional[float]
    stamp: float
    frames: int
    confidence: float
    failure_probability: Optional[float] = None
    failed: Optional[bool] = None

    def to_json(self) -> str:
        """Return the event as one JSON object (the ``~/segment_events`` payload)."""
        return json.dumps(asdict(self), separators=(',', ':'))


def parse_segment_event(text: str, where: str = 'segment event') -> SegmentEvent:
    """Read a ``~/segment_events`` payload (``where``: the topic it came on, for messages).

    Raises:
        SegmentEventError: the text is not JSON, or names the field that is wrong.
    """
    try:
        data = json.loads(text, parse_constant=refuse_constant)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError is a ValueError
        raise SegmentEventError(f'{where}: not JSON: {shorten(str(exc))}') from exc
    event = Fields(data, where, name='event', error=SegmentEventError)
    event.only(set(EVENT_FIELDS))
    kind = event.string('kind', choices=EVENT_KINDS)
    end = event.number('end', low=-ANY_NUMBER, high=ANY_NUMBER, optional=True)
    if (end is None) != (kind == 'start'):
        event.fail('end', 'is null for a start event and a stamp for the others')
    failure = event.number('failure_probability', low=0.0, high=1.0, optional=True)
    failed = event.get('failed', optional=True)
    if failed is not None and not isinstance(failed, bool):
        event.fail('failed', f'expected true, false or null, got {failed!r}')
    if (kind == 'outcome') != (failure is not None) or (kind == 'outcome') != (failed is not None):
        event.fail('', 'has failure_probability and failed on an outcome event, and only there')
    return SegmentEvent(
        kind,
        event.string('surgeme'),
        event.number('start', low=-ANY_NUMBER, high=ANY_NUMBER),
        end,
        event.number('stamp', low=-ANY_NUMBER, high=ANY_NUMBER),
        event.integer('frames', low=1, high=2**63 - 1),
        event.number('confidence', low=-ANY_NUMBER, high=ANY_NUMBER),
        failure,
        failed,
    )


class ConfidenceGate:
    """Hold the published label until another class's probability reaches its threshold.

    The first frame's most probable class is taken as it is; after that the label moves to
    a frame's most probable class ``c`` only when its probability is at least
    ``thresholds[c]`` (all zeros: the gate passes every label).
    """

    def __init__(self, thresholds: ArrayLike):
        self.thresholds = np.asarray(thresholds, dtype=float)
        self.reset()

    def reset(self) -> None:
        """Forget the held label."""
        self.label: Optional[int] = None

    def step(self, probabilities: np.ndarray) -> int:
        """Return the published class index of one frame."""
        best = int(np.argmax(probabilities))
        if self.label is None or probabilities[best] >= self.thresholds[best]:
            self.label = best
        return self.label


def gated(thresholds: ArrayLike, probabilities: np.ndarray) -> np.ndarray:
    """Return the gated class indices of one trial's frames (n, k), in order."""
    gate = ConfidenceGate(thresholds)
    return np.array([gate.step(p) for p in probabilities], dtype=np.int64)


def _wrapped(angles: np.ndarray) -> np.ndarray:
    return (angles + np.pi) % (2 * np.pi) - np.pi


def _arm_features(stamps: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """ARM_FEATURES (arms, features) of every arm's (n, arms, 7) frames at ``stamps``."""
    position, gripper = frames[:, :, :3], frames[:, :, 6]
    steps = np.sqrt(np.square(position[1:] - position[:-1]).sum(axis=2))  # (n - 1, arms)
    dt = np.maximum(stamps[1:] - stamps[:-1], 1e-6)[:, None]
    closed = gripper < 0.5
    out = np.empty((frames.shape[1], len(ARM_FEATURES)))
    out[:, 0] = steps.sum(axis=0)
    out[:, 1] = np.sqrt(np.square(position[-1] - position[0]).sum(axis=1))
    out[:, 2] = position[-1, :, 2] - position[0, :, 2]
    out[:, 3] = position[:, :, 2].max(axis=0) - position[0, :, 2]
    out[:, 4] = (steps / dt < DWELL_SPEED).mean(axis=0) if len(steps) else 1.0
    out[:, 5] = np.abs(_wrapped(frames[1:, :, 3:6] - frames[:-1, :, 3:6])).sum(axis=(0, 2))
    out[:, 6] = gripper[0]
    out[:, 7] = gripper[-1]
    out[:, 8] = gripper.min(axis=0)
    out[:, 9] = gripper.max(axis=0)
    out[:, 10] = np.count_nonzero(closed[1:] != closed[:-1], axis=0)
    return out


def outcome_features(
    stamps: np.ndarray, frames: np.ndarray, *, after_stamps: np.ndarray, after_frames: np.ndarray
) -> np.ndarray:
    """Return the OUTCOME_FEATURES of one attempt.

    ``frames`` (n, arms, 7) are the attempt's at ``stamps``, ``after_*`` those of the
    :data:`LOOK_AHEAD_S` after it (possibly none). The arm that travelled further inside the
    attempt is the active one, so that a transfer from left to right and one from right to
    left give the same features. The features after it are measured from the attempt's last
    frame.
    """
    stamps = np.asarray(stamps, dtype=float)
    arms = _arm_features(stamps, frames)
    active = int(np.argmax(arms[:, 0]))
    after_stamps = np.concatenate([stamps[-1:], np.asarray(after_stamps, dtype=float)])
    after_frames = np.concatenate(
        [frames[-1:], np.asarray(after_frames).reshape(-1, *frames.shape[1:])]
    )
    after = _arm_features(after_stamps, after_frames)
    return np.concatenate(
        [
            [stamps[-1] - stamps[0]],
            arms[active],
            arms[1 - active],
            after[active],
            after[1 - active],
        ]
    )


@dataclass(frozen=True)
class OutcomeModel:
    """Logistic failure model over OUTCOME_FEATURES, standardised per surgeme.

    Each feature is standardised by the mean and spread of its surgeme's training segments
    (so "long for a grasp" and "long for an exchange" read alike); the score adds a term per
    surgeme (its failure rate) to the weighted features.
    """

    mean: np.ndarray  # (classes, features)
    scale: np.ndarray  # (classes, features)
    coefficients: np.ndarray  # (features,)
    surgeme_terms: np.ndarray  # (classes,)
    threshold: float  # failure probability from which an attempt is called failed
    failures: int = 0  # failed attempts it was learned from
    segments: int = 0

    def standardised(self, kind: int, features: np.ndarray) -> np.ndarray:
        """Return ``features`` standardised by surgeme ``kind``'s training segments."""
        return (np.asarray(features) - self.mean[kind]) / self.scale[kind]

    def probability(self, kind: int, features: np.ndarray) -> float:
        """Return the failure probability of one segment of surgeme ``kind``."""
        score = self.standardised(kind, features) @ self.coefficients + self.surgeme_terms[kind]
        return float(1.0 / (1.0 + np.exp(-np.clip(score, -50.0, 50.0))))

    def describe(self, classes: tuple[str, ...]) -> list[str]:
        """Lines for a model card."""
        # ties in feature order, on any numpy (quicksort orders them differently by version)
        heaviest = np.argsort(-np.abs(self.coefficients), kind='stable')[:5]
        return [
            f'- learned from {self.segments} annotated segments, {self.failures} of them failed; '
            f'an attempt is called failed from a failure probability of {self.threshold:.2f}',
            '- strongest features (standardised per surgeme): '
            + ', '.join(f'{OUTCOME_FEATURES[i]} {self.coefficients[i]:+.2f}' for i in heaviest),
            '- surgeme terms: '
            + ', '.join(f'{c} {t:+.2f}' for c, t in zip(classes, self.surgeme_terms, strict=True)),
        ]


@dataclass
class _Attempt:
    """A segment's frames; once it ended, the frames of the look-ahead after it."""

    label: int
    stamps: list[float]
    frames: list[np.ndarray]
    confidence: float = 0.0
    after_stamps: list[float] = field(default_factory=list)
    after_frames: list[np.ndarray] = field(default_factory=list)


class SegmentTracker:
    """Turn published labels into segment events, one frame at a time.

    A segment is a run of one label; a pause longer than :data:`SEGMENT_GAP_S` or
    :meth:`interrupt` also ends it. With an outcome model, each ended segment's ``outcome``
    event follows at the first frame :data:`LOOK_AHEAD_S` or more after its last frame.
    """

    def __init__(self, classes: tuple[str, ...], outcome: Optional[OutcomeModel] = None):
        self.classes = tuple(classes)
        self.outcome = outcome
        self.open: Optional[_Attempt] = None
        self.pending: list[_Attempt] = []  # ended attempts waiting for their look-ahead
        self.interrupted = False

    def interrupt(self) -> None:
        """End the open segment at its last frame; its end event comes with the next frame."""
        self.interrupted = True

    def push(
        self,
        stamp: float,
        label: int,
        *,
        probabilities: np.ndarray,
        frames: np.ndarray,
        issued: Optional[float] = None,
    ) -> list[SegmentEvent]:
        """Record one frame (its label, published probabilities, arms' frames (arms, 7)).

        Return the events it issues, in this order: outcomes now due, the end of the previous
        segment and the start of a new one (when the label changed or the stream paused).
        ``issued``: when they are issued (default ``stamp``; a confirmed frame's are issued
        when it is confirmed).
        """
        stamp, frames = float(stamp), np.array(frames, dtype=float)
        now = stamp if issued is None else float(issued)
        events = []
        waiting = []
        for attempt in self.pending:
            if stamp <= attempt.stamps[-1] + LOOK_AHEAD_S:
                attempt.after_stamps.append(stamp)
                attempt.after_frames.append(frames)
            if stamp >= attempt.stamps[-1] + LOOK_AHEAD_S:
                events.append(self.outcome_event(attempt, now))
            else:
                waiting.append(attempt)
        self.pending = waiting
        current = self.open
        if current is not None and (
            label != current.label
            or self.interrupted
            or stamp - current.stamps[-1] > SEGMENT_GAP_S
        ):
            events.append(self._event('end', current, end=current.stamps[-1], stamp=now))
            if self.outcome is not None:
                self.pending.append(current)
            current = self.open = None
        self.interrupted = False
        if current is None:
            current = self.open = _Attempt(int(label), [], [])
        current.stamps.append(stamp)
        current.frames.append(frames)
        current.confidence += float(probabilities[current.label])
        if len(current.stamps) == 1:
            events.append(self._event('start', current, end=None, stamp=now))
        return events

    def flush(self, stamp: float) -> list[SegmentEvent]:
        """End the open segment and issue every waiting outcome at ``stamp`` (the stream ended)."""
        events = []
        if self.open is not None:
            events.append(self._event('end', self.open, end=self.open.stamps[-1], stamp=stamp))
            if self.outcome is not None:
                self.pending.append(self.open)
            self.open = None
        events += [self.outcome_event(a, stamp) for a in self.pending]
        self.pending = []
        return events

    def outcome_event(self, attempt: _Attempt, stamp: float) -> SegmentEvent:
        """Return an ended attempt's outcome event, issued at ``stamp``."""
        features = outcome_features(
            np.array(attempt.stamps),
            np.array(attempt.frames),
            after_stamps=np.array(attempt.after_stamps),
            after_frames=np.array(attempt.after_frames),
        )
        failure = self.outcome.probability(attempt.label, features)
        return self._event(
            'outcome',
            attempt,
            end=attempt.stamps[-1],
            stamp=stamp,
            failure=failure,
            failed=failure >= self.outcome.threshold,
        )

    def _event(
        self,
        kind: EventKind,
        attempt: _Attempt,
        *,
        end: Optional[float],
        stamp: float,
        failure: Optional[float] = None,
        failed: Optional[bool] = None,
    ) -> SegmentEvent:
        return SegmentEvent(
            kind,
            self.classes[attempt.label],
            attempt.stamps[0],
            end,
            float(stamp),
            len(attempt.stamps),
            attempt.confidence / len(attempt.stamps),
            failure,
            failed,
        )
