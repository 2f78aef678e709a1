# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Frame-by-frame scores of recognised surgemes against annotations."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike

from desk_ros.core.segments import SegmentEvent
from desk_ros.core.trial import Segment, label_at

__all__ = [
    'FrameScores',
    'JudgedAttempt',
    'MATCH_OVERLAP',
    'OVERLAPS',
    'RETRY_WITHIN',
    'SEGMENTAL_OVERLAPS',
    'SegmentTally',
    'Span',
    'auroc',
    'confusion_matrix',
    'coverage_of',
    'covered',
    'edit_score',
    'end_spans',
    'events_tally',
    'f1_at',
    'f1_per_class',
    'interval_iou',
    'judged_attempts',
    'match_spans',
    'runs',
    'score',
    'segment_tally',
]


def edit_score(truth: np.ndarray, predicted: np.ndarray) -> float:
    """Segmental edit score (0-100): 100 (1 - Levenshtein / longer length) of the run sequences."""
    a, b = [r[0] for r in runs(truth)], [r[0] for r in runs(predicted)]
    if not a and not b:
        return 100.0
    dist = np.arange(len(b) + 1, dtype=float)
    for i, x in enumerate(a, start=1):
        prev, dist[0] = dist.copy(), i
        for j, y in enumerate(b, start=1):
            dist[j] = min(prev[j] + 1, dist[j - 1] + 1, prev[j - 1] + (x != y))
    return float(100.0 * (1.0 - dist[-1] / max(len(a), len(b))))


SEGMENTAL_OVERLAPS = (10, 25, 50)  # the k of the frame scores' segmental F1@k, in %


@dataclass(frozen=True)
class FrameScores:
    """Scores of per-frame labels against annotations; frames no segment covers are not scored.

    ``frame_accuracy`` and ``macro_f1`` are shares (0-1), ``edit_score`` and ``f1`` (segmental
    F1@k of the label runs, keyed by k in %) are 0-100.
    """

    frames_scored: int
    frames_unlabelled: int
    frame_accuracy: float
    macro_f1: float
    per_class_f1: dict[str, float]
    edit_score: float
    f1: dict[int, float]
    confusion: np.ndarray  # (classes, classes): row annotated, column predicted

    def to_json(self) -> dict[str, object]:
        """Return the scores as JSON values."""
        return {
            'frames_scored': self.frames_scored,
            'frames_unlabelled': self.frames_unlabelled,
            'frame_accuracy': self.frame_accuracy,
            'macro_f1': self.macro_f1,
            'per_class_f1': dict(self.per_class_f1),
            'edit_score': self.edit_score,
            **{f'f1@{k}': v for k, v in self.f1.items()},
            'confusion': self.confusion.tolist(),
        }


def score(
    stamps: np.ndarray, predicted: np.ndarray, *, segments: list[Segment], classes: tuple[str, ...]
) -> FrameScores:
    """Score predictions at ``stamps`` against ``segments``; both index ``classes``."""
    truth = label_at(segments, np.asarray(stamps, dtype=float))
    scored = truth >= 0
    t, p = truth[scored], np.asarray(predicted)[scored]
    confusion = confusion_matrix(t, p, len(classes))
    per_class = f1_per_class(confusion)
    return FrameScores(
        int(scored.sum()),
        int((~scored).sum()),
        float(np.mean(t == p)) if len(t) else float('nan'),
        float(np.mean(per_class)),
        {classes[i]: float(v) for i, v in enumerate(per_class)},
        edit_score(t, p),
        {k: f1_at(t, p, k / 100) for k in SEGMENTAL_OVERLAPS},
        confusion,
    )


def confusion_matrix(truth: np.ndarray, predicted: np.ndarray, n_classes: int) -> np.ndarray:
    """Count (n_classes, n_classes): row = annotated class index, column = predicted."""
    truth, predicted = np.asarray(truth, dtype=int), np.asarray(predicted, dtype=int)
    return np.bincount(truth * n_classes + predicted, minlength=n_classes**2).reshape(
        n_classes, n_classes
    )


def f1_per_class(confusion: np.ndarray) -> np.ndarray:
    """F1 of each class from a confusion matrix; 0 for a class neither annotated nor predicted."""
    hits = np.diag(confusion).astype(float)
    denominator = confusion.sum(axis=0) + confusion.sum(axis=1)
    return np.divide(2 * hits, denominator, out=np.zeros_like(hits), where=denominator > 0)


def runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """(label, first index, last index + 1) of each run of equal labels."""
    labels = np.asarray(labels)
    if len(labels) == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(labels)]])
    return [(int(labels[s]), int(s), int(e)) for s, e in zip(starts, ends, strict=True)]


def f1_at(truth: np.ndarray, predicted: np.ndarray, overlap: float) -> float:
    """Segmental F1@overlap (0-100, Lea et al. 2017) of predicted runs against annotated runs."""
    true_runs = [Span(*r) for r in runs(truth)]
    pred_runs = [Span(*r) for r in runs(predicted)]
    hits = len(match_spans(pred_runs, true_runs, overlap=overlap))
    precision = hits / len(pred_runs) if pred_runs else 0.0
    recall = hits / len(true_runs) if true_runs else 0.0
    return float(100 * 2 * precision * recall / (precision + recall)) if hits else 0.0


OVERLAPS = (0.1, 0.25, 0.5)
# the overlap at which segment events are matched to annotated segments for their timing
MATCH_OVERLAP = 0.5


@dataclass(frozen=True)
class Span:
    """A labelled stretch of time: ``label`` a class index, ``start`` and ``end`` in seconds."""

    label: int
    start: float
    end: float


def covered(span: Span, coverage: list[tuple[float, float]]) -> float:
    """Return the seconds of ``span`` inside the (start, end) intervals of ``coverage``."""
    return sum(max(0.0, min(span.end, e) - max(span.start, b)) for b, e in coverage)


def coverage_of(spans: list[Span]) -> list[tuple[float, float]]:
    """Return the union of ``spans``' time as sorted, disjoint (start, end) intervals."""
    merged = []
    for start, end in sorted((s.start, s.end) for s in spans):
        if merged and start <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    return merged


def interval_iou(
    predicted: Span, annotated: Span, coverage: Optional[list[tuple[float, float]]] = None
) -> float:
    """Return the intersection over union of two spans' time (0 if they do not overlap).

    With ``coverage`` (the annotated time), the predicted span counts only inside it, as
    frame scores leave out the frames no segment covers.
    """
    inner = max(0.0, min(predicted.end, annotated.end) - max(predicted.start, annotated.start))
    own = predicted.end - predicted.start if coverage is None else covered(predicted, coverage)
    outer = own + (annotated.end - annotated.start) - inner
    return inner / outer if outer > 0 else 0.0


def match_spans(
    predicted: list[Span],
    annotated: list[Span],
    *,
    overlap: float,
    coverage: Optional[list[tuple[float, float]]] = None,
) -> list[tuple[int, int]]:
    """Return (predicted index, annotated index) pairs matched at ``overlap``, in time order.

    Each predicted span, in order, is a hit when the annotated span of its label it overlaps
    most is not yet matched and their IoU (:func:`interval_iou`) reaches ``overlap`` (the
    rule of F1@k, Lea et al. 2017, as MS-TCN's evaluation computes it).
    """
    used, pairs = set(), []
    for i, p in enumerate(predicted):
        best, best_iou = None, 0.0
        for j, a in enumerate(annotated):
            if a.label != p.label:
                continue
            iou = interval_iou(p, a, coverage)
            if iou > best_iou:
                best, best_iou = j, iou
        if best is not None and best_iou >= overlap and best not in used:
            used.add(best)
            pairs.append((i, best))
    return pairs


@dataclass
class SegmentTally:
    """Segment events against annotated segments, summable over trials.

    IoU is measured on the annotated time (a predicted segment counts only where some
    annotated segment is; ``predicted`` counts those with any annotated time), as frame
    scores leave out unannotated frames. ``hits`` counts the matches at each of
    :data:`OVERLAPS`, ``wall_hits`` those at :data:`MATCH_OVERLAP` with IoU on all time (of
    ``wall_predicted`` predicted segments). The timings are of the matches at
    :data:`MATCH_OVERLAP`: start and end errors (predicted - annotated, s) and delays (when
    the end event was issued - the annotated end, s).
    """

    predicted: int = 0
    annotated: int = 0
    hits: dict[float, int] = field(default_factory=lambda: dict.fromkeys(OVERLAPS, 0))
    wall_predicted: int = 0
    wall_hits: int = 0
    start_errors: list[float] = field(default_factory=list)
    end_errors: list[float] = field(default_factory=list)
    delays: list[float] = field(default_factory=list)

    def __add__(self, other: 'SegmentTally') -> 'SegmentTally':
        return SegmentTally(
            self.predicted + other.predicted,
            self.annotated + other.annotated,
            {k: self.hits[k] + other.hits[k] for k in OVERLAPS},
            self.wall_predicted + other.wall_predicted,
            self.wall_hits + other.wall_hits,
            self.start_errors + other.start_errors,
            self.end_errors + other.end_errors,
            self.delays + other.delays,
        )

    def precision(self, overlap: float = MATCH_OVERLAP) -> float:
        return 100.0 * self.hits[overlap] / self.predicted if self.predicted else 0.0

    def recall(self, overlap: float = MATCH_OVERLAP) -> float:
        return 100.0 * self.hits[overlap] / self.annotated if self.annotated else 0.0

    def f1(self, overlap: float = MATCH_OVERLAP) -> float:
        p, r = self.precision(overlap), self.recall(overlap)
        return 2 * p * r / (p + r) if p + r else 0.0

    def wall_f1(self) -> float:
        """F1 at MATCH_OVERLAP with IoU on all time, unannotated stretches included."""
        total = self.wall_predicted + self.annotated
        return 200.0 * self.wall_hits / total if total else 0.0

    @staticmethod
    def median(values: list[float], absolute: bool = False) -> float:
        values = np.abs(values) if absolute else np.asarray(values)
        return float(np.median(values)) if len(values) else float('nan')


def segment_tally(
    predicted: list[Span], issued: list[float], segments: list[Segment]
) -> SegmentTally:
    """Score one trial's predicted spans (end events issued at ``issued``) against ``segments``."""
    annotated = [Span(s.label, s.start, s.end) for s in segments]
    coverage = coverage_of(annotated)
    inside = [i for i, p in enumerate(predicted) if covered(p, coverage) > 0]
    kept = [predicted[i] for i in inside]
    tally = SegmentTally(len(kept), len(annotated))
    tally.wall_predicted = len(predicted)
    tally.wall_hits = len(match_spans(predicted, annotated, overlap=MATCH_OVERLAP))
    for overlap in OVERLAPS:
        pairs = match_spans(kept, annotated, overlap=overlap, coverage=coverage)
        tally.hits[overlap] = len(pairs)
        if overlap == MATCH_OVERLAP:
            for i, j in pairs:
                tally.start_errors.append(kept[i].start - annotated[j].start)
                tally.end_errors.append(kept[i].end - annotated[j].end)
                tally.delays.append(issued[inside[i]] - annotated[j].end)
    return tally


# the baseline's retry: the same surgeme again within this many following segments (a failed
# lift is followed by a new grasp, then the lift)
RETRY_WITHIN = 2


@dataclass(frozen=True)
class JudgedAttempt:
    """An annotated attempt, the recognised segment matched to it and that segment's outcome.

    ``retry_delay``: seconds from the annotated end to the start of a recognised segment of
    the same surgeme among the next :data:`RETRY_WITHIN` (the baseline's evidence of a
    failure; inf when none follows).
    """

    segment: Segment
    end: SegmentEvent
    outcome: Optional[SegmentEvent]
    retry_delay: float

    @property
    def failed(self) -> bool:
        return not self.segment.passed


def end_spans(events: list[SegmentEvent], segments: list[Segment]) -> list[Span]:
    """Return the spans of the end events among ``events``, in order, labelled as ``segments``.

    An event whose class no annotated segment has gets label -1: it matches none.
    """
    index = {s.surgeme: s.label for s in segments}
    return [Span(index.get(e.surgeme, -1), e.start, e.end) for e in events if e.kind == 'end']


def events_tally(events: list[SegmentEvent], segments: list[Segment]) -> SegmentTally:
    """Score one replay's end events against the annotated segments."""
    return segment_tally(
        end_spans(events, segments), [e.stamp for e in events if e.kind == 'end'], segments
    )


def judged_attempts(events: list[SegmentEvent], segments: list[Segment]) -> list[JudgedAttempt]:
    """Match one trial's end events to its annotated attempts, each with its outcome event.

    A match is an IoU of at least MATCH_OVERLAP on the annotated time; the outcome event is
    None when it was not issued.
    """
    ordered = sorted(segments, key=lambda s: (s.start, s.end))
    annotated = [Span(a.label, a.start, a.end) for a in ordered]
    ends = [e for e in events if e.kind == 'end']
    outcomes = {(e.surgeme, e.start): e for e in events if e.kind == 'outcome'}
    attempts = []
    for i, j in match_spans(
        end_spans(ends, segments),
        annotated,
        overlap=MATCH_OVERLAP,
        coverage=coverage_of(annotated),
    ):
        end, seg = ends[i], ordered[j]
        retry = next(
            (e for e in ends[i + 1 : i + 1 + RETRY_WITHIN] if e.surgeme == end.surgeme), None
        )
        attempts.append(
            JudgedAttempt(
                seg,
                end,
                outcomes.get((end.surgeme, end.start)),
                float('inf') if retry is None else retry.start - seg.end,
            )
        )
    return attempts


def auroc(failed: ArrayLike, scores: ArrayLike) -> float:
    """Return the area under the ROC curve of ``scores`` for ``failed`` (nan with one class).

    The Mann-Whitney statistic: the chance that a failed attempt scores above a passed one,
    ties counting half.
    """
    failed, scores = np.asarray(failed, dtype=bool), np.asarray(scores, dtype=float)
    positive, negative = scores[failed], scores[~failed]
    if not len(positive) or not len(negative):
        return float('nan')
    above = (positive[:, None] > negative[None, :]).sum()
    ties = (positive[:, None] == negative[None, :]).sum()
    return float((above + 0.5 * ties) / (len(positive) * len(negative)))
