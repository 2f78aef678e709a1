# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Segment events, the confidence gate and failure prediction on unseen operators.

Built on a nested run (:mod:`desk_ros.study.selection`): for each held-out (outer) subject the
setting its inner folds chose publishes probabilities from the fits without it. On those:

- the **confidence gate**'s per-class thresholds are chosen on the inner folds (the fits
  without the outer subject and one more, scored on that one), by coordinate ascent on the
  pooled segment F1@50 among thresholds that keep the inner frame accuracy within
  :data:`GATE_ACCURACY_MARGIN` points of the ungated labels; then scored once on the outer
  subject, gated and ungated;
- **segment events** come from a :class:`~desk_ros.core.segments.SegmentTracker` over the
  published labels, as in the node, scored against the annotations (F1 at IoU 0.1/0.25/0.5,
  start and end error, delay from the annotated end to the end event);
- the **outcome model** learns from the annotated segments of the training subjects (its
  alarm threshold from leave-one-subject-out among them) and gives every end event a
  failure probability; it is scored per surgeme on the outer subject's annotated segments
  (true boundaries) and on its matched end events (recognised boundaries, with the time the
  event came), beside the baseline "a retry of the same surgeme follows".
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial
from typing import Callable, Optional

import numpy as np
from sklearn.linear_model import LogisticRegression

from desk_ros.core.scoring import (
    RETRY_WITHIN,
    SegmentTally,
    auroc,
    events_tally,
    judged_attempts,
)
from desk_ros.core.segments import (
    LOOK_AHEAD_S,
    OUTCOME_FEATURES,
    OutcomeModel,
    SegmentEvent,
    SegmentTracker,
    gated,
    outcome_features,
)
from desk_ros.core.trial import ARMS, REFERENCE_ARM, Segment, Trial, classes_of, label_at
from desk_ros.io.engine import in_order
from desk_ros.study.choice import OuterFold, Setting, Tally, inner_folds
from desk_ros.study.config import FitSettings
from desk_ros.study.selection import (
    NestedResult,
    Published,
    outer_fold_keys,
    published_probabilities,
)

__all__ = [
    'CATCH_SECONDS',
    'GATE_ACCURACY_MARGIN',
    'GATE_LEVELS',
    'GATE_PASSES',
    'OUTCOME_C',
    'OutcomeRecord',
    'OutcomeRows',
    'SegmentStudy',
    'SubjectSegments',
    'attempts',
    'choose_gate',
    'fitted_outcome_model',
    'frames_at',
    'learn_outcome_model',
    'model_gate',
    'outcome_auroc',
    'outcome_rows',
    'outcome_threshold',
    'run_segment_study',
    'segment_metrics',
]

GATE_LEVELS = (0.0, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
GATE_ACCURACY_MARGIN = 1.0  # points of inner frame accuracy the gate may cost
GATE_PASSES = 2
CATCH_SECONDS = (0.5, 1.0, 2.0, 5.0)
OUTCOME_C = 0.3  # inverse regularisation of the logistic failure model, fixed before any run


@dataclass
class OutcomeRecord:
    """One attempt scored for failure: annotated, or an end event matched to one."""

    subject: str
    kind: int
    failed: bool
    probability: float  # the learned model's failure probability
    alarm: bool  # the probability reaches the model's alarm threshold
    retry: bool  # the baseline: the same surgeme follows within RETRY_WITHIN segments
    delay: float = 0.0  # end event (learned) after the annotated end, s
    retry_delay: float = float('inf')  # start of the recognised retry after the annotated end


@dataclass
class SubjectSegments:
    """One outer subject: the gate chosen, labels and segment events scored with and without."""

    subject: str
    setting: Setting
    thresholds: np.ndarray
    frames: dict[str, Tally]  # 'ungated' / 'gated'
    segments: dict[str, SegmentTally]  # 'ungated' / 'gated'
    outcome_threshold: float


@dataclass
class SegmentStudy:
    """Every outer subject's figures, and the outcome records pooled over them."""

    classes: tuple[str, ...] = ()  # what the records' kinds index
    subjects: list[SubjectSegments] = field(default_factory=list)
    annotated: list[OutcomeRecord] = field(default_factory=list)  # on annotated attempts
    events: list[OutcomeRecord] = field(default_factory=list)  # on matched recognised ones

    def pooled_frames(self, gate: str) -> Tally:
        return sum((s.frames[gate] for s in self.subjects), Tally())

    def pooled_segments(self, gate: str) -> SegmentTally:
        return sum((s.segments[gate] for s in self.subjects), SegmentTally())


def frames_at(trial: Trial, times: np.ndarray) -> np.ndarray:
    """Return each arm's newest frame at each of ``times`` (n, arms, 7), as the node holds them."""
    out = np.empty((len(times), len(ARMS), 7))
    for a, arm in enumerate(ARMS):
        series = trial.arms[arm]
        index = np.clip(np.searchsorted(series.time, times, side='right') - 1, 0, len(series) - 1)
        out[:, a] = series.frame[index]
    return out


def attempts(trial: Trial) -> list[tuple[Segment, np.ndarray, bool]]:
    """Return (segment, features, retried) of each annotated attempt with two frames or more.

    The features are those the node computes: both arms' newest frames at each reference-arm
    stamp inside the segment and in the LOOK_AHEAD_S after it.
    """
    ordered = trial.segments_in_order
    stamps = trial.arms[REFERENCE_ARM].time
    out = []
    for i, seg in enumerate(ordered):
        inside = stamps[(stamps >= seg.start) & (stamps <= seg.end)]
        if len(inside) < 2:
            continue
        after = stamps[(stamps > inside[-1]) & (stamps <= inside[-1] + LOOK_AHEAD_S)]
        features = outcome_features(
            inside,
            frames_at(trial, inside),
            after_stamps=after,
            after_frames=frames_at(trial, after),
        )
        retried = any(s.surgeme == seg.surgeme for s in ordered[i + 1 : i + 1 + RETRY_WITHIN])
        out.append((seg, features, retried))
    return out


@dataclass(frozen=True)
class OutcomeRows:
    """Failure-model rows: features, surgeme and outcome of each annotated attempt."""

    features: np.ndarray
    kinds: np.ndarray
    failed: np.ndarray
    subjects: np.ndarray
    retried: np.ndarray
    classes: tuple[str, ...]  # what the kinds index

    def where(self, keep: np.ndarray) -> 'OutcomeRows':
        arrays = ('features', 'kinds', 'failed', 'subjects', 'retried')
        return replace(self, **{f: getattr(self, f)[keep] for f in arrays})


def outcome_rows(trials: list[Trial]) -> OutcomeRows:
    """Return the failure-model rows of every annotated attempt of ``trials``."""
    classes = classes_of(trials)
    rows = [
        (features, seg.label, not seg.passed, t.subject, retried)
        for t in trials
        for seg, features, retried in attempts(t)
    ]
    if not rows:
        empty = np.empty(0)
        features = np.empty((0, len(OUTCOME_FEATURES)))
        return OutcomeRows(features, empty, empty, empty, empty, classes)
    columns = list(zip(*rows, strict=True))
    return OutcomeRows(
        np.array(columns[0]),
        np.array(columns[1], dtype=int),
        np.array(columns[2], dtype=bool),
        np.array(columns[3]),
        np.array(columns[4], dtype=bool),
        classes,
    )


def learn_outcome_model(rows: OutcomeRows, threshold: float = 0.5) -> OutcomeModel:
    """Fit the logistic failure model."""
    n, n_classes = rows.features.shape[1], len(rows.classes)
    mean, scale = np.zeros((n_classes, n)), np.ones((n_classes, n))
    overall_mean = rows.features.mean(axis=0) if len(rows.features) else np.zeros(n)
    overall_scale = rows.features.std(axis=0) if len(rows.features) else np.ones(n)
    for k in range(n_classes):
        own = rows.features[rows.kinds == k]
        mean[k] = own.mean(axis=0) if len(own) > 1 else overall_mean
        scale[k] = own.std(axis=0) if len(own) > 1 else overall_scale
    scale = np.maximum(scale, 1e-6)
    if rows.failed.all() or not rows.failed.any():
        rate = float(rows.failed.mean()) if len(rows.failed) else 0.0
        logit = np.log(max(rate, 1e-3) / max(1 - rate, 1e-3))
        failures = int(rows.failed.sum())
        return OutcomeModel(
            mean,
            scale,
            np.zeros(n),
            np.full(n_classes, logit),
            threshold,
            failures,
            len(rows.failed),
        )
    standard = (rows.features - mean[rows.kinds]) / scale[rows.kinds]
    design = np.hstack([standard, np.eye(n_classes)[rows.kinds]])
    fitted = LogisticRegression(
        C=OUTCOME_C, class_weight='balanced', fit_intercept=False, max_iter=2000
    ).fit(design, rows.failed)
    coefficients = fitted.coef_[0]
    return OutcomeModel(
        mean,
        scale,
        coefficients[:n],
        coefficients[n:],
        threshold,
        int(rows.failed.sum()),
        len(rows.failed),
    )


def outcome_threshold(rows: OutcomeRows) -> float:
    """Choose the alarm threshold: best F1 of leave-one-subject-out probabilities on ``rows``."""
    subjects = sorted(set(rows.subjects))
    if len(subjects) < 2 or not rows.failed.any():
        return 0.5
    probability = np.empty(len(rows.failed))
    for s in subjects:
        test = rows.subjects == s
        model = learn_outcome_model(rows.where(~test))
        probability[test] = [
            model.probability(k, f)
            for k, f in zip(rows.kinds[test], rows.features[test], strict=True)
        ]
    best, best_f1 = 0.5, -1.0
    for threshold in np.unique(np.round(probability, 3)):
        alarm = probability >= threshold
        hits = np.sum(alarm & rows.failed)
        f1 = 2 * hits / (alarm.sum() + rows.failed.sum())
        if f1 > best_f1:
            best, best_f1 = float(threshold), f1
    return best


def fitted_outcome_model(rows: OutcomeRows) -> OutcomeModel:
    """Return the failure model of ``rows`` with its LOSO-chosen alarm threshold."""
    return learn_outcome_model(rows, outcome_threshold(rows))


def _events(classes, stamps, *, labels, probabilities, frames, outcome) -> list[SegmentEvent]:
    """Every segment event of one trial's labels through a SegmentTracker, flushed at its end."""
    tracker = SegmentTracker(classes, outcome)
    events = []
    for i, stamp in enumerate(stamps):
        events += tracker.push(stamp, labels[i], probabilities=probabilities[i], frames=frames[i])
    return events + tracker.flush(stamps[-1]) if len(stamps) else events


def _trial_scores(
    trial: Trial, times, *, probabilities, thresholds, arm_frames, outcome
) -> tuple[Tally, SegmentTally, list[SegmentEvent]]:
    """Gate one trial's published probabilities; score its labels and segment events."""
    labels = gated(thresholds, probabilities)
    truth = label_at(trial.segments, times)
    scored = truth >= 0
    events = _events(
        trial.classes,
        times,
        labels=labels,
        probabilities=probabilities,
        frames=arm_frames,
        outcome=outcome,
    )
    return (
        Tally.of(truth[scored], labels[scored]),
        events_tally(events, trial.segments),
        events,
    )


def _gate_score(
    published: dict[str, Published], trials: dict[str, Trial], thresholds: np.ndarray
) -> tuple[Tally, SegmentTally]:
    """Pooled (frame Tally, SegmentTally) of gated labels over the trials in ``published``."""
    frames, segments = Tally(), SegmentTally()
    for name, (times, probabilities) in published.items():
        no_kinematics = np.broadcast_to(0.0, (len(times), len(ARMS), 7))
        tally, tallied, _ = _trial_scores(
            trials[name],
            times,
            probabilities=probabilities,
            thresholds=thresholds,
            arm_frames=no_kinematics,
            outcome=None,
        )
        frames += tally
        segments += tallied
    return frames, segments


def choose_gate(published: dict[str, Published], trials: dict[str, Trial]) -> np.ndarray:
    """Choose per-class thresholds on ``published`` (training folds' trials) by coordinate ascent.

    The objective is the pooled segment F1@50 among thresholds whose frame accuracy stays within
    GATE_ACCURACY_MARGIN points of the ungated labels'; all zeros (no gate) is where it starts.
    """
    n_classes = len(classes_of(list(trials.values())))
    thresholds = np.zeros(n_classes)
    base_frames, base_segments = _gate_score(published, trials, thresholds)
    floor = base_frames.accuracy - GATE_ACCURACY_MARGIN
    best = base_segments.f1()
    for _ in range(GATE_PASSES):
        changed = False
        for k in range(n_classes):
            for level in GATE_LEVELS:
                if level == thresholds[k]:
                    continue
                trial_thresholds = thresholds.copy()
                trial_thresholds[k] = level
                frames, segments = _gate_score(published, trials, trial_thresholds)
                if frames.accuracy >= floor and segments.f1() > best + 1e-9:
                    thresholds, best, changed = trial_thresholds, segments.f1(), True
        if not changed:
            break
    return thresholds


def model_gate(
    trials: list[Trial],
    result: NestedResult,
    *,
    setting: Setting,
    subjects: list[str],
    held_out: frozenset,
) -> np.ndarray:
    """Choose a written model's gate: leave-one-subject-out over ``subjects`` under ``setting``.

    The model leaves out ``held_out`` (at most one subject, whose pair fits the nested run
    has); the fold of subject ``u`` is the fit without ``held_out`` and ``u``.
    """
    published = {}
    for without, u in inner_folds(subjects, held_out):
        published.update(
            published_probabilities(trials, result, setting=setting, held_out=without, side=u)
        )
    return choose_gate(published, {t.name: t for t in trials})


def run_segment_study(
    trials: list[Trial],
    result: NestedResult,
    *,
    settings: FitSettings = FitSettings(),
    tick: Optional[Callable[[str], None]] = None,
) -> SegmentStudy:
    """Run the study of the module docstring on the outer folds of ``result``.

    Each outer subject is one job of the run's engine (``settings.jobs`` / ``backend``); the
    subjects come back in the nested run's order, so the study does not depend on the engine.
    """
    trials = [t for t in trials if t.segments]
    rows = outcome_rows(trials)
    study = SegmentStudy(rows.classes)
    subjects = sorted({t.subject for t in trials})
    # each job is sent its fold's predictions only
    jobs = ((f, result.keeping(outer_fold_keys(f, subjects))) for f in result.folds)
    work = partial(_outer_subject, trials, rows)
    for subject, events, annotated in in_order(
        work, jobs, jobs=settings.jobs, backend=settings.backend
    ):
        study.subjects.append(subject)
        study.events += events
        study.annotated += annotated
        if tick:
            tick(f'segments of {subject.subject}')
    return study


def _outer_subject(
    trials: list[Trial], rows: OutcomeRows, job: tuple[OuterFold, NestedResult]
) -> tuple[SubjectSegments, list[OutcomeRecord], list[OutcomeRecord]]:
    """Score one outer fold: its subject's figures, end-event and annotated outcome records.

    ``job``: the fold and the nested result holding its predictions.
    """
    fold, result = job
    by_name = {t.name: t for t in trials}
    s, setting = fold.subject, fold.chosen
    inner = {}
    for without, u in inner_folds(sorted({t.subject for t in trials}), frozenset([s])):
        inner.update(
            published_probabilities(trials, result, setting=setting, held_out=without, side=u)
        )
    thresholds = choose_gate(inner, by_name)
    outer = published_probabilities(
        trials, result, setting=setting, held_out=frozenset([s]), side=s
    )
    outcome = fitted_outcome_model(rows.where(rows.subjects != s))
    frames = {'ungated': Tally(), 'gated': Tally()}
    segments = {'ungated': SegmentTally(), 'gated': SegmentTally()}
    events = []
    for name, (times, probabilities) in outer.items():
        trial = by_name[name]
        arm_frames = frames_at(trial, times)
        for gate, levels in (('ungated', np.zeros_like(thresholds)), ('gated', thresholds)):
            tally, tallied, found = _trial_scores(
                trial,
                times,
                probabilities=probabilities,
                thresholds=levels,
                arm_frames=arm_frames,
                outcome=outcome,
            )
            frames[gate] += tally
            segments[gate] += tallied
            if gate == 'ungated':
                events += _event_records(s, found, trial)
    mine = rows.where(rows.subjects == s)
    probabilities = [
        outcome.probability(k, x) for x, k in zip(mine.features, mine.kinds, strict=True)
    ]
    annotated = [
        OutcomeRecord(s, k, bool(f), p, p >= outcome.threshold, bool(r))
        for p, k, f, r in zip(probabilities, mine.kinds, mine.failed, mine.retried, strict=True)
    ]
    subject = SubjectSegments(s, setting, thresholds, frames, segments, outcome.threshold)
    return subject, events, annotated


def _event_records(subject: str, events: list[SegmentEvent], trial: Trial) -> list[OutcomeRecord]:
    """Outcome records of the recognised segments matched to annotated attempts."""
    return [
        OutcomeRecord(
            subject,
            a.segment.label,
            a.failed,
            a.outcome.failure_probability,
            a.outcome.failed,
            bool(np.isfinite(a.retry_delay)),
            a.outcome.stamp - a.segment.end,
            a.retry_delay,
        )
        for a in judged_attempts(events, trial.segments)
    ]


def outcome_auroc(records: list[OutcomeRecord], score: Callable) -> float:
    """Return the AUROC of ``score(record)`` for failure over ``records`` (nan: one class)."""
    return auroc([r.failed for r in records], [score(r) for r in records])


def segment_metrics(study: SegmentStudy, label: str) -> dict[str, str]:
    """Return a model card's lines for the study: segment events and failure prediction."""
    ungated, gated_ = study.pooled_segments('ungated'), study.pooled_segments('gated')
    # DESK's grasp (S2), the surgeme the retry baseline was measured on, when the vocabulary has it
    grasp = study.classes.index('S2') if 'S2' in study.classes else None
    grasps = [r for r in study.events if r.kind == grasp]
    metrics = {
        'segment events, nested outer folds': (
            f'F1@50 {ungated.f1():.1f} (confidence gate on: {gated_.f1():.1f}), '
            f'F1@10 {ungated.f1(0.1):.1f}, end event {ungated.median(ungated.delays):.2f} s '
            f'after the annotated end (median) ({label})'
        ),
        'failure prediction, nested outer folds': (
            f'AUROC {outcome_auroc(study.annotated, lambda r: r.probability):.2f} on annotated '
            f'attempts, {outcome_auroc(study.events, lambda r: r.probability):.2f} on recognised '
            f'ones'
            + (
                f'; grasps (S2) {outcome_auroc(grasps, lambda r: r.probability):.2f} (baseline '
                f'"a retry follows" {outcome_auroc(grasps, lambda r: r.retry):.2f})'
                if grasp is not None
                else ''
            )
            + f' ({label})'
        ),
    }
    return metrics
