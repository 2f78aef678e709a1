# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""How far a trial's annotations sit from the gripper events that physically mark them.

Annotations are drawn on video; the kinematics run on the robot's clock. A gripper is a
physical clock in the recording itself: a grasp ends when a gripper closes on the peg, a
placing when one opens. A :class:`Marker` says that the end of every segment of one label is
such an event; the offset of one boundary is the time of the nearest event of that kind (on
either arm, within :data:`SEARCH_S`) minus the annotated end, so a negative offset means the
annotation trails the gripper. Which labels are markers is learned from the data
(:func:`learn_markers`: the boundary types whose nearest event is found nearly always and at a
consistent lag) or given in a vocabulary file. :func:`estimate` summarises offsets per trial or
per operator (median, median absolute deviation, how many boundaries); :func:`shifted` moves a
trial's annotations by one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Iterable, Optional

import numpy as np

from desk_ros.core.trial import ARMS, Segment, Trial, recorded_span

__all__ = [
    'EVENTS',
    'GRASP',
    'MAX_LAG_S',
    'MAX_SPREAD_S',
    'MIN_COVERAGE',
    'MIS_SYNC_S',
    'RELEASE',
    'SEARCH_S',
    'BoundaryOffset',
    'GripperEvent',
    'Marker',
    'MarkerFit',
    'OffsetCheck',
    'OffsetEstimate',
    'boundary_offsets',
    'check_offsets',
    'consistent_markers',
    'estimate',
    'gripper_events',
    'learn_markers',
    'marker_fits',
    'markers_of',
    'mis_sync_note',
    'mis_synced',
    'moved_segments',
    'operator_estimates',
    'shifted',
    'trial_estimates',
]

GRASP = 'grasp'  # a gripper closing
RELEASE = 'release'  # a gripper opening
EVENTS = (GRASP, RELEASE)
# hysteresis on the opening (0 closed .. 1 open): a gripper closes below one, opens above the other
CLOSED_BELOW, OPEN_ABOVE = 0.3, 0.7
# a transition across a longer silence of the recording has no time to speak of (YuMi's logger
# pauses for 0.5 to 1.6 s while its gripper moves: those transitions are timed mid-pause)
LONGEST_STEP_S = 2.0
SEARCH_S = 2.5  # a boundary's event is looked for this far either side of it
# a learned marker: its event found at this share of its boundaries or more ...
MIN_COVERAGE = 0.75
# ... at a lag whose median absolute deviation over all trials is at most this ...
MAX_SPREAD_S = 0.5
# ... and no later than this after the annotated end (later, it belongs to the next segment)
MAX_LAG_S = 0.5
MIS_SYNC_S = 1.0  # a trial this far from its operator's median offset is probably mis-synced


@dataclass(frozen=True)
class GripperEvent:
    """A gripper closing (``grasp``) or opening (``release``) at ``time`` on one arm."""

    time: float
    kind: str
    arm: str


@dataclass(frozen=True)
class Marker:
    """The end of each ``label`` segment is a gripper ``event`` (grasp or release)."""

    label: str
    event: str

    def __str__(self) -> str:
        return f'{self.label} end = {self.event}'


@dataclass(frozen=True)
class BoundaryOffset:
    """One annotated end and its nearest marking event: ``offset`` s (None: none was found)."""

    trial: str
    subject: str
    marker: Marker
    end: float
    offset: Optional[float]


@dataclass(frozen=True)
class MarkerFit:
    """How consistently one candidate marker's event follows its boundaries over trials."""

    marker: Marker
    boundaries: int
    found: int
    median: float  # nan when nothing was found
    spread: float  # median absolute deviation, s

    @property
    def coverage(self) -> float:
        """The share of boundaries with an event within the search."""
        return self.found / self.boundaries if self.boundaries else 0.0

    @property
    def consistent(self) -> bool:
        """Whether the data make this candidate a marker (see :func:`learn_markers`)."""
        return (
            self.coverage >= MIN_COVERAGE
            and self.spread <= MAX_SPREAD_S
            and self.median <= MAX_LAG_S
        )


@dataclass(frozen=True)
class OffsetEstimate:
    """The offset of one trial's (or one operator's) annotations: median over its boundaries."""

    name: str
    subject: str
    offsets: tuple[float, ...]  # the boundaries that found their event
    missed: int  # boundaries with no event within the search

    @property
    def boundaries(self) -> int:
        """How many boundaries the estimate rests on."""
        return len(self.offsets)

    @property
    def offset(self) -> Optional[float]:
        """The median offset (s, negative: the annotations trail the gripper), None if none."""
        return float(np.median(self.offsets)) if self.offsets else None

    @property
    def spread(self) -> Optional[float]:
        """The median absolute deviation of the offsets (s), None if none."""
        if not self.offsets:
            return None
        values = np.asarray(self.offsets)
        return float(np.median(np.abs(values - np.median(values))))


def gripper_events(trial: Trial) -> list[GripperEvent]:
    """Return every gripper closing and opening of both arms, by time.

    The gripper is closed below :data:`CLOSED_BELOW` and open above :data:`OPEN_ABOVE`; between
    the two it keeps its last state. A transition is timed midway between the last sample
    before it and the first after; one across a silence longer than :data:`LONGEST_STEP_S` is
    left out (its time is unknown).
    """
    events = []
    for arm in ARMS:
        series = trial.arms[arm]
        opening, times = series.frame[:, 6], series.time
        # 1 closed, 0 open, -1 in between (the last state holds)
        state = np.where(opening < CLOSED_BELOW, 1, np.where(opening > OPEN_ABOVE, 0, -1))
        judged = np.maximum.accumulate(np.where(state >= 0, np.arange(len(state)), 0))
        held = np.where(state[judged] >= 0, state[judged], -1)  # -1: no state judged yet
        turns = np.flatnonzero((held[:-1] >= 0) & (held[1:] != held[:-1])) + 1
        turns = turns[times[turns] - times[turns - 1] <= LONGEST_STEP_S]
        events += [
            GripperEvent(
                float(times[i - 1] + times[i]) / 2, GRASP if held[i] == 1 else RELEASE, arm
            )
            for i in turns
        ]
    return sorted(events, key=lambda e: (e.time, e.arm))


def _nearest(events: list[GripperEvent], kind: str, at: float) -> Optional[float]:
    """Return the offset of the event of ``kind`` nearest ``at`` within the search, or None."""
    near = [e.time - at for e in events if e.kind == kind and abs(e.time - at) <= SEARCH_S]
    return min(near, key=abs) if near else None


def boundary_offsets(trial: Trial, markers: Iterable[Marker]) -> list[BoundaryOffset]:
    """Return the offset of every annotated end that a marker names, in time order."""
    events = gripper_events(trial)
    by_label = {m.label: m for m in markers}
    return [
        BoundaryOffset(
            trial.name,
            trial.subject,
            by_label[s.surgeme],
            s.end,
            _nearest(events, by_label[s.surgeme].event, s.end),
        )
        for s in trial.segments_in_order
        if s.surgeme in by_label
    ]


def marker_fits(trials: list[Trial]) -> list[MarkerFit]:
    """Return every label-and-event candidate's fit over ``trials``, by label then event."""
    labels = sorted({s.surgeme for t in trials for s in t.segments})
    candidates = [Marker(label, event) for label in labels for event in EVENTS]
    found: dict[Marker, list[Optional[float]]] = {m: [] for m in candidates}
    for trial in trials:
        events = gripper_events(trial)
        for segment in trial.segments:
            for event in EVENTS:
                marker = Marker(segment.surgeme, event)
                found[marker].append(_nearest(events, event, segment.end))
    fits = []
    for marker, offsets in found.items():
        values = np.array([o for o in offsets if o is not None])
        median = float(np.median(values)) if len(values) else float('nan')
        spread = float(np.median(np.abs(values - median))) if len(values) else float('nan')
        fits.append(MarkerFit(marker, len(offsets), len(values), median, spread))
    return fits


def learn_markers(trials: list[Trial]) -> tuple[Marker, ...]:
    """Return the labels whose ends the gripper marks, learned from ``trials``.

    A candidate is a marker when its event is found within the search at
    :data:`MIN_COVERAGE` of its boundaries or more, with a median absolute deviation over all
    trials of at most :data:`MAX_SPREAD_S` and a median lag of no more than
    :data:`MAX_LAG_S` after the end; of a label's two events the more consistent (smaller
    deviation) is kept.
    """
    return consistent_markers(marker_fits(trials))


def consistent_markers(fits: Iterable[MarkerFit]) -> tuple[Marker, ...]:
    """Return the markers :func:`learn_markers` keeps among candidates' ``fits``."""
    best: dict[str, MarkerFit] = {}
    for fit in fits:
        label = fit.marker.label
        if fit.consistent and (label not in best or fit.spread < best[label].spread):
            best[label] = fit
    return tuple(best[label].marker for label in sorted(best))


def estimate(name: str, subject: str, offsets: Iterable[BoundaryOffset]) -> OffsetEstimate:
    """Return the estimate over ``offsets`` (found and missed boundaries alike)."""
    offsets = list(offsets)
    found = tuple(o.offset for o in offsets if o.offset is not None)
    return OffsetEstimate(name, subject, found, len(offsets) - len(found))


def trial_estimates(trials: list[Trial], markers: Iterable[Marker]) -> list[OffsetEstimate]:
    """Return one estimate per trial, in the trials' order."""
    markers = tuple(markers)
    return [estimate(t.name, t.subject, boundary_offsets(t, markers)) for t in trials]


def operator_estimates(per_trial: list[OffsetEstimate]) -> list[OffsetEstimate]:
    """Return one estimate per operator over all its trials' boundaries, by subject."""
    subjects = sorted({e.subject for e in per_trial})
    return [
        OffsetEstimate(
            subject,
            subject,
            tuple(o for e in per_trial if e.subject == subject for o in e.offsets),
            sum(e.missed for e in per_trial if e.subject == subject),
        )
        for subject in subjects
    ]


def mis_synced(per_trial: list[OffsetEstimate]) -> list[tuple[OffsetEstimate, float]]:
    """Return the trials whose offset differs from their operator's by more than a second.

    Each comes with its operator's median offset (over all the operator's boundaries).
    """
    operators = {e.subject: e.offset for e in operator_estimates(per_trial)}
    return [
        (e, operators[e.subject])
        for e in per_trial
        if e.offset is not None
        and operators[e.subject] is not None
        and abs(e.offset - operators[e.subject]) > MIS_SYNC_S
    ]


@dataclass(frozen=True)
class OffsetCheck:
    """Every annotated trial's and operator's offset, and the markers they rest on."""

    markers: tuple[Marker, ...]
    learned: bool  # the markers were learned from these trials (not given)
    fits: list[MarkerFit]
    trials: list[OffsetEstimate]
    operators: list[OffsetEstimate]
    mis_synced: list[tuple[OffsetEstimate, float]]


def check_offsets(
    trials: list[Trial], *, markers: Optional[tuple[Marker, ...]] = None
) -> OffsetCheck:
    """Return the offsets of the annotated ``trials`` by ``markers`` (default: learned)."""
    annotated = [t for t in trials if t.segments]
    fits = marker_fits(annotated)
    chosen = markers if markers else consistent_markers(fits)
    per_trial = trial_estimates(annotated, chosen)
    return OffsetCheck(
        tuple(chosen),
        not markers,
        fits,
        per_trial,
        operator_estimates(per_trial),
        mis_synced(per_trial),
    )


def markers_of(gripper_ends: dict[str, str]) -> tuple[Marker, ...]:
    """Return the markers a vocabulary's ``gripper_ends`` give (label -> grasp or release)."""
    return tuple(Marker(label, event) for label, event in sorted(gripper_ends.items()))


def moved_segments(
    segments: list[Segment], offset: float, span: tuple[float, float]
) -> tuple[list[Optional[Segment]], int]:
    """Return each segment moved by ``offset`` s, and how many the recording's ``span`` clipped.

    A segment moved past either end of the recording is clipped to it, as a CSV's segments
    must lie inside the recording; one moved wholly outside is None (and not counted as
    clipped).
    """
    first, last = span
    moved, clipped = [], 0
    for s in segments:
        start, end = max(s.start + offset, first), min(s.end + offset, last)
        if end < start:
            moved.append(None)
            continue
        clipped += (start, end) != (s.start + offset, s.end + offset)
        moved.append(replace(s, start=start, end=end))
    return moved, clipped


def mis_sync_note(trial: OffsetEstimate, operator: float) -> str:
    """Say that ``trial`` sits more than a second off its ``operator``'s median offset."""
    return (
        f'{trial.name}: its annotations sit {trial.offset:+.2f} s from its gripper events, '
        f"its operator {trial.subject}'s {operator:+.2f} s: more than {MIS_SYNC_S:g} s apart, "
        'probably a mis-synced recording'
    )


def shifted(trial: Trial, offset: float) -> tuple[Trial, int]:
    """Return ``trial`` with every segment moved by ``offset`` s, and how many were clipped."""
    span = recorded_span(trial.arms[a].time for a in ARMS)
    moved, clipped = moved_segments(trial.segments, offset, span)
    return replace(trial, segments=[s for s in moved if s is not None]), clipped
