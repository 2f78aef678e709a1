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
"""

from __future__ import annotations

from dataclasses import dataclass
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
from desk_ros.study.experiments import FoldResult, HeldOutSubject, fold_result, run_folds

__all__ = [
    'ALIGNED',
    'ANNOTATED',
    'AlignmentFold',
    'SCHEMES',
    'aligned_trials',
    'alignment_folds',
    'alignment_study',
    'is_alignment',
]

ANNOTATED = 'as annotated'  # the labels as the annotator drew them
ALIGNED = 'aligned'  # each trial's labels moved by its offset from the gripper
# (training labels, scored labels) -> scheme
SCHEMES = {
    (trained, scored): f'loso, trained {trained}, scored {scored}'
    for trained in (ANNOTATED, ALIGNED)
    for scored in (ANNOTATED, ALIGNED)
}


def is_alignment(scheme: str) -> bool:
    """Whether ``scheme`` is one of the alignment study's."""
    return scheme in SCHEMES.values()


@dataclass(frozen=True)
class AlignmentFold:
    """One held-out operator: the markers its training operators gave, every trial's offset."""

    subject: str
    markers: tuple[Marker, ...]
    offsets: tuple[OffsetEstimate, ...]  # of every trial, by these markers

    @property
    def held_out_offset(self) -> Optional[float]:
        """The held-out operator's median trial offset (s), None if no trial has one."""
        own = [e.offset for e in self.offsets if e.subject == self.subject]
        found = [offset for offset in own if offset is not None]
        return float(np.median(found)) if found else None


def alignment_folds(trials: list[Trial], *, given: tuple[Marker, ...] = ()) -> list[AlignmentFold]:
    """Return each held-out operator's markers (``given``, else learned without it) and offsets."""
    folds = []
    for subject in sorted({t.subject for t in trials}):
        training = [t for t in trials if t.subject != subject]
        markers = given or learn_markers(training)
        folds.append(AlignmentFold(subject, markers, tuple(trial_estimates(trials, markers))))
    return folds


def aligned_trials(trials: list[Trial], offsets: tuple[OffsetEstimate, ...]) -> list[Trial]:
    """Return ``trials`` each moved by its own offset (one without an offset as annotated)."""
    by_name = {e.name: e.offset for e in offsets}
    return [
        shifted(t, by_name[t.name])[0] if by_name.get(t.name) is not None else t for t in trials
    ]


def alignment_study(
    trials: list[Trial],
    *,
    spec: FeatureSpec,
    classifiers: tuple[str, ...],
    settings: FitSettings = FitSettings(),
    given: tuple[Marker, ...] = (),
    annotated: Optional[Dataset] = None,
    tick: Optional[Callable] = None,
) -> tuple[list[FoldResult], list[AlignmentFold]]:
    """Score each classifier on every held-out operator, trained and scored on both label sets.

    ``annotated``: the trials' online rows as annotated, when the run has them already. Rows of
    the aligned labels are built once per set of markers the folds learned. Each (classifier,
    held-out operator) is one job of the run's engine.
    """
    if annotated is None:
        annotated = build(trials, 'online', spec, stride=settings.stride)
    folds = alignment_folds(trials, given=given)
    rows: dict[tuple[Marker, ...], Dataset] = {}
    for fold in folds:
        if fold.markers not in rows:
            moved = aligned_trials(trials, fold.offsets)
            rows[fold.markers] = build(moved, 'online', spec, stride=settings.stride)
    jobs = (
        delayed(_held_out)(
            {ANNOTATED: annotated, ALIGNED: rows[fold.markers]},
            fold.subject,
            classifier=classifier,
            seed=settings.seed,
        )
        for classifier in classifiers
        for fold in folds
    )
    return run_folds(jobs, settings, tick), folds


def _held_out(
    rows: dict[str, Dataset], subject: str, *, classifier: str, seed: int
) -> list[FoldResult]:
    """Fit on each label set's training rows; score each fit on both of the held-out's sets."""
    results = []
    for trained, data in rows.items():
        train = data.subset(data.subjects != subject)
        model, n_train = fit(classifier, train, seed=seed, n_jobs=1)  # a job of the engine
        for scored, test_rows in rows.items():
            test = test_rows.subset(test_rows.subjects == subject)
            proba = model.predict_proba(test.features)
            results.append(
                fold_result(
                    'online',
                    classifier,
                    scheme=SCHEMES[trained, scored],
                    fold=HeldOutSubject(subject),
                    n_train=n_train,
                    test=test,
                    predicted=class_probabilities(proba, model.classes_, len(data.classes)).argmax(
                        axis=1
                    ),
                )
            )
    return results
