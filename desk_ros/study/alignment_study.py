# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Does aligning the training labels to the gripper help a new operator? Leave-one-subject-out.

Each held-out operator is one fold. The markers (which annotated ends a gripper event marks)
are learned from the training operators' trials alone (or given by the vocabulary); with them
every trial's offset is estimated from its own annotations and gripper (never from a model's
predictions) and its segments moved by it. Online rows are built from both label sets, the
classifier is fitted on the training operators' rows of each, and each fit is scored on the
held-out operator's rows of each: four schemes, :data:`SCHEMES`, named for what trained and
what scored. ``scored as annotated`` is the figure a new operator's annotated data gives;
``scored aligned`` is against labels moved to the held-out operator's own gripper events.

Nested (:data:`NESTED_SCHEMES`, one classifier): whether to align is chosen inside the training
operators, by leave-one-subject-out among them scored as annotated (each inner fold's markers
learned without its own held-out operator), and the choice is scored on the outer one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Optional

from joblib import delayed
import numpy as np

from desk_ros.core.alignment import (
    Marker,
    OffsetEstimate,
    learn_markers,
    shifted,
    trial_estimates,
)
from desk_ros.core.features import FeatureSpec
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.trial import Trial
from desk_ros.study.classifiers import fit
from desk_ros.study.config import FitSettings
from desk_ros.study.dataset import Dataset, build
from desk_ros.study.experiments import (
    FoldJob,
    FoldResult,
    HeldOutSubject,
    fold_result,
    pooled_accuracy,
    run_folds,
)

__all__ = [
    'ALIGNED',
    'ANNOTATED',
    'AlignmentFold',
    'AlignmentStudy',
    'InnerSubject',
    'NESTED_SCHEMES',
    'SCHEMES',
    'aligned_trials',
    'alignment_folds',
    'alignment_study',
    'is_alignment',
    'study_steps',
]

ANNOTATED = 'as annotated'  # the labels as the annotator drew them
ALIGNED = 'aligned'  # each trial's labels moved by its offset from the gripper
# (training labels, scored labels) -> scheme
SCHEMES = {
    (trained, scored): f'loso, trained {trained}, scored {scored}'
    for trained in (ANNOTATED, ALIGNED)
    for scored in (ANNOTATED, ALIGNED)
}


# scored labels -> scheme of the nested study (the training labels chosen inside the training)
NESTED_SCHEMES = {
    scored: f'nested, training labels chosen, scored {scored}' for scored in (ANNOTATED, ALIGNED)
}


def is_alignment(scheme: str) -> bool:
    """Whether ``scheme`` is one of the alignment study's."""
    return scheme in (*SCHEMES.values(), *NESTED_SCHEMES.values())


@dataclass(frozen=True)
class AlignmentFold:
    """One held-out operator: the markers the fold's training trials gave, every trial's offset.

    ``outside``: an inner fold's outer operator, held out of its fits too ('' for an outer fold).
    """

    subject: str
    markers: tuple[Marker, ...]
    offsets: tuple[OffsetEstimate, ...]  # of every trial, by these markers
    outside: str = ''

    @property
    def held_out_offset(self) -> Optional[float]:
        """The held-out operator's median trial offset (s), None if no trial has one."""
        own = [e.offset for e in self.offsets if e.subject == self.subject]
        found = [offset for offset in own if offset is not None]
        return float(np.median(found)) if found else None


@dataclass(frozen=True)
class AlignmentStudy:
    """The outer folds, and what the nested study chose for each and on what grounds."""

    folds: list[AlignmentFold]
    nested_classifier: str
    inner: dict[tuple[str, str], float]  # (outer operator, training labels) -> inner accuracy
    chosen: dict[str, str]  # outer operator -> the training labels chosen inside its training


def alignment_folds(
    trials: list[Trial], *, given: tuple[Marker, ...] = (), outside: str = ''
) -> list[AlignmentFold]:
    """Return each held-out operator's markers (``given``, else learned without it) and offsets.

    ``outside``: an outer fold's operator, neither held out nor learned from (inner folds).
    """
    folds = []
    for subject in sorted({t.subject for t in trials} - {outside}):
        training = [t for t in trials if t.subject not in (subject, outside)]
        markers = given or learn_markers(training)
        offsets = tuple(trial_estimates(trials, markers))
        folds.append(AlignmentFold(subject, markers, offsets, outside))
    return folds


def aligned_trials(trials: list[Trial], offsets: tuple[OffsetEstimate, ...]) -> list[Trial]:
    """Return ``trials`` each moved by its own offset (one without an offset as annotated)."""
    by_name = {e.name: e.offset for e in offsets}
    return [
        shifted(t, by_name[t.name])[0] if by_name.get(t.name) is not None else t for t in trials
    ]


def study_steps(subjects: int, classifiers: int) -> int:
    """Return the jobs of a study: each classifier's outer folds, the nested one's inner folds."""
    return classifiers * subjects + subjects * (subjects - 1)


def alignment_study(
    trials: list[Trial],
    *,
    spec: FeatureSpec,
    classifiers: tuple[str, ...],
    nested_classifier: str,
    settings: FitSettings = FitSettings(),
    given: tuple[Marker, ...] = (),
    annotated: Optional[Dataset] = None,
    tick: Optional[Callable[[str], None]] = None,
) -> tuple[list[FoldResult], AlignmentStudy]:
    """Score each classifier on every held-out operator, trained and scored on both label sets.

    ``nested_classifier`` (one of ``classifiers``) is also scored nested. ``annotated``: the
    trials' online rows as annotated, when the run has them already. Rows of the aligned labels
    are built once per set of markers the folds learned. Each (classifier, held-out operator)
    and each inner fold is one job of the run's engine, all run at once.
    """
    if annotated is None:
        annotated = build(trials, 'online', spec, stride=settings.stride)
    aligned: dict[tuple[Marker, ...], Dataset] = {}

    def label_sets(fold: AlignmentFold) -> dict[str, Dataset]:
        if fold.markers not in aligned:
            moved = aligned_trials(trials, fold.offsets)
            aligned[fold.markers] = build(moved, 'online', spec, stride=settings.stride)
        return {ANNOTATED: annotated, ALIGNED: aligned[fold.markers]}

    folds = alignment_folds(trials, given=given)
    outer = (
        FoldJob(
            delayed(_held_out)(label_sets(fold), fold.subject, classifier=c, seed=settings.seed)
        )
        for c in classifiers
        for fold in folds
    )
    inner_folds = [
        inner for o in folds for inner in alignment_folds(trials, given=given, outside=o.subject)
    ]
    inner = (
        FoldJob(
            delayed(_held_out)(
                label_sets(fold),
                fold.subject,
                classifier=nested_classifier,
                seed=settings.seed,
                outside=fold.outside,
            )
        )
        for fold in inner_folds
    )
    every = run_folds([*outer, *inner], settings, tick)  # at once: no worker waits between them
    results = [r for r in every if not isinstance(r.fold, InnerSubject)]
    inner_results = [r for r in every if isinstance(r.fold, InnerSubject)]
    study = _nested_choice(folds, inner_results, nested_classifier)
    return results + _nested_results(results, study), study


def _nested_choice(
    folds: list[AlignmentFold],
    inner_results: list[FoldResult],
    classifier: str,
) -> AlignmentStudy:
    """Return each outer operator's choice: the training labels scoring best as annotated inside.

    An inner fold's figure is pooled over its held-out frames; ties keep the labels as annotated.
    """
    inner, chosen = {}, {}
    for fold in folds:
        for trained in (ANNOTATED, ALIGNED):
            scheme = SCHEMES[trained, ANNOTATED]
            mine = [
                r for r in inner_results if r.scheme == scheme and r.fold.outer == fold.subject
            ]
            inner[fold.subject, trained] = pooled_accuracy(mine)
        better = inner[fold.subject, ALIGNED] > inner[fold.subject, ANNOTATED]
        chosen[fold.subject] = ALIGNED if better else ANNOTATED
    return AlignmentStudy(folds, classifier, inner, chosen)


def _nested_results(results: list[FoldResult], study: AlignmentStudy) -> list[FoldResult]:
    """Return the nested schemes' results: each outer fold's, from the training labels chosen."""
    return [
        replace(r, scheme=NESTED_SCHEMES[scored])
        for r in results
        if r.classifier == study.nested_classifier
        for scored in (ANNOTATED, ALIGNED)
        if r.scheme == SCHEMES[study.chosen[str(r.fold)], scored]
    ]


@dataclass(frozen=True)
class InnerSubject:
    """An inner fold: ``subject`` held out of the training operators of outer fold ``outer``."""

    outer: str
    subject: str

    def __str__(self) -> str:
        return f'{self.outer}/{self.subject}'


def _held_out(
    rows: dict[str, Dataset], subject: str, *, classifier: str, seed: int, outside: str = ''
) -> list[FoldResult]:
    """Fit on each label set's training rows; score each fit on both of the held-out's sets.

    ``outside``: an inner fold's outer operator, left out of the training rows too.
    """
    fold = InnerSubject(outside, subject) if outside else HeldOutSubject(subject)
    results = []
    for trained, data in rows.items():
        train = data.subset((data.subjects != subject) & (data.subjects != outside))
        model, n_train = fit(classifier, train, seed=seed, n_jobs=1)  # a job of the engine
        for scored, test_rows in rows.items():
            test = test_rows.subset(test_rows.subjects == subject)
            proba = class_probabilities(
                model.predict_proba(test.features), model.classes_, len(data.classes)
            )
            results.append(
                fold_result(
                    'online',
                    classifier,
                    scheme=SCHEMES[trained, scored],
                    fold=fold,
                    n_train=n_train,
                    test=test,
                    predicted=proba.argmax(axis=1),
                )
            )
    return results
