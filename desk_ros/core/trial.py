# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The robot-agnostic representation every reader produces.

A :class:`Trial` holds, per arm, a time series in the common frame (see
:mod:`desk_ros.core.frames`), the annotated segments in the same clock and the classes their
labels index. Nothing downstream of a reader needs to know which robot a trial came from, or
how many classes its vocabulary has.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Iterable, Literal, Optional

import numpy as np

from desk_ros.core.errors import CoreError

__all__ = [
    'ARMS',
    'Arm',
    'ArmSeries',
    'LoadReport',
    'REFERENCE_ARM',
    'Segment',
    'Trial',
    'classes_of',
    'disjoint_segments',
    'label_at',
    'recorded_span',
]

Arm = Literal['left', 'right']
ARMS: tuple[Arm, ...] = ('left', 'right')
# the arm whose poses trigger classification: every training row ends at one of its samples
REFERENCE_ARM = 'left'


@dataclass(frozen=True)
class ArmSeries:
    """One arm's samples: strictly increasing ``time`` (s) and ``frame`` (n, 7).

    ``frame`` columns are x y z (m), roll pitch yaw (rad, unwrapped) and the
    gripper opening in [0, 1]. ``joints`` (n, k) in radians, when recorded.
    """

    time: np.ndarray
    frame: np.ndarray
    joints: Optional[np.ndarray] = None

    def __post_init__(self):
        if self.frame.ndim != 2 or self.frame.shape != (len(self.time), 7):
            raise CoreError(f'frame must be ({len(self.time)}, 7), got {self.frame.shape}')
        if len(self.time) > 1 and not np.all(np.diff(self.time) > 0):
            raise CoreError('arm time stamps must be strictly increasing')

    def __len__(self) -> int:
        return len(self.time)


@dataclass(frozen=True)
class Segment:
    """One annotated segment: its class ``surgeme`` and index ``label``, seconds, end inclusive.

    ``label`` indexes the classes of the trial (or model) the segment is scored against;
    ``line`` is where the annotation came from (file line, or 0).
    """

    surgeme: str
    start: float
    end: float
    passed: bool
    line: int
    label: int

    def indexed(self, classes: tuple[str, ...]) -> 'Segment':
        """Return this segment with its label's index in ``classes`` (ValueError if absent)."""
        if self.surgeme not in classes:
            raise CoreError(f'label {self.surgeme!r} is not one of {", ".join(classes)}')
        return replace(self, label=classes.index(self.surgeme))


def recorded_span(times: Iterable[np.ndarray]) -> tuple[float, float]:
    """Return the first and the last stamp over several inputs' increasing ``times``."""
    times = list(times)
    return min(float(t[0]) for t in times), max(float(t[-1]) for t in times)


def disjoint_segments(
    segments: list[Segment], first: float, last: float
) -> tuple[list[Segment], int]:
    """Return ``segments`` in time order as an annotation CSV may hold them, and how many moved.

    An overlapped segment ends where the next one starts (frame labels do not change: the later
    segment already wins there) and every segment is clipped to the recording, ``first`` to
    ``last``; one left with no time is dropped. DESK's files may overlap; a CSV may not, so
    both routes train on the same segments.
    """
    ordered = sorted(segments, key=lambda s: (s.start, s.end))
    out, changed = [], 0
    for i, seg in enumerate(ordered):
        start, end = max(seg.start, first), min(seg.end, last)
        if i + 1 < len(ordered):
            end = min(end, ordered[i + 1].start)
        if (start, end) != (seg.start, seg.end):
            changed += 1
        if end >= start:
            out.append(replace(seg, start=start, end=end))
    return out, changed


@dataclass
class LoadReport:
    """What a reader repaired, skipped or found missing, counted by kind."""

    counts: Counter = field(default_factory=Counter)
    notes: list[str] = field(default_factory=list)

    def count(self, kind: str, n: int = 1, note: Optional[str] = None) -> None:
        """Add ``n`` occurrences of ``kind``; keep ``note`` for the summary."""
        if n:
            self.counts[kind] += n
            if note:
                self.notes.append(note)

    def merge(self, other: 'LoadReport') -> None:
        """Fold another report into this one."""
        self.counts.update(other.counts)
        self.notes.extend(other.notes)

    def summary(self) -> str:
        """One line per kind, sorted by name."""
        if not self.counts:
            return 'nothing repaired, skipped or missing'
        return '\n'.join(f'{kind}: {n}' for kind, n in sorted(self.counts.items()))


@dataclass
class Trial:
    """One recorded peg transfer of one subject on one robot."""

    robot: str
    subject: str
    trial: str
    arms: dict[str, Arm]
    segments: list[Segment]
    classes: tuple[str, ...]  # what the segments' labels index
    source_files: tuple[str, ...]
    report: LoadReport = field(default_factory=LoadReport)
    outcomes_given: bool = True  # False: the segments' outcomes are unknown (read as passed)
    derived_labels: str = ''  # where labels not drawn by an annotator came from ('' if drawn)

    def with_classes(self, classes: tuple[str, ...]) -> 'Trial':
        """Return this trial with its segments indexed into ``classes``."""
        try:
            segments = [s.indexed(classes) for s in self.segments]
        except ValueError as exc:
            raise CoreError(f'{self.name}: {exc}') from None
        return replace(self, segments=segments, classes=tuple(classes))

    @property
    def name(self) -> str:
        """``<robot>/<subject>_<trial>``, unique within a data set."""
        return f'{self.robot}/{self.subject}_{self.trial}'

    @property
    def segments_in_order(self) -> list[Segment]:
        """The annotated segments by start time (then end): the order the task ran in."""
        return sorted(self.segments, key=lambda s: (s.start, s.end))

    @property
    def start(self) -> float:
        """The latest first sample over the arms: both arms are known from here."""
        return max(float(self.arms[a].time[0]) for a in ARMS)

    @property
    def end(self) -> float:
        """The earliest last sample over the arms."""
        return min(float(self.arms[a].time[-1]) for a in ARMS)


def classes_of(trials: list[Trial]) -> tuple[str, ...]:
    """Return the classes every trial's labels index; raise CoreError if they differ."""
    found = {t.classes for t in trials}
    if len(found) != 1:
        raise CoreError(
            'trials of different vocabularies: ' + ' / '.join(','.join(c) for c in sorted(found))
            if found
            else 'no trials'
        )
    return found.pop()


def label_at(segments: list[Segment], times: np.ndarray) -> np.ndarray:
    """Class index at each time, -1 where no segment covers it.

    Where segments overlap, the one that started last wins: it is the
    operator's current attempt.
    """
    labels = np.full(len(times), -1, dtype=np.int64)
    for seg in sorted(segments, key=lambda s: s.start):
        labels[(times >= seg.start) & (times <= seg.end)] = seg.label
    return labels
