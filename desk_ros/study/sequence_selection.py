# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Nested leave-one-subject-out for the sequence-wise protocol (whole annotated segments).

For each held-out (outer) subject every candidate (a feature choice and a classifier family,
or the mean of two families' probabilities) is scored by leave-one-subject-out among the
other subjects; the candidate with the best pooled inner accuracy is scored once on the
held-out subject, by its fit on all the others. Beside the outer score, each candidate's
plain leave-one-subject-out accuracy: what choosing on the reporting folds would report.

Every fit takes its calibration (angle centres, position centres and scales) from its own
training trials. A fit without subjects {a, b} serves two inner folds, as in
:mod:`desk_ros.study.selection`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
import itertools
import time
from typing import Callable, Mapping, Optional

import numpy as np

from desk_ros.core.decoder import TaskModel, decode_segments
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.trial import Trial
from desk_ros.io.engine import in_order
from desk_ros.study.choice import SequenceCandidate, SequenceGrid, held_out_sets, inner_folds
from desk_ros.study.classifiers import fit
from desk_ros.study.config import FitSettings
from desk_ros.study.dataset import Dataset, build
from desk_ros.study.selection import nested_subjects

__all__ = [
    'SequenceFold',
    'SequenceNested',
    'nested_sequence',
]


@dataclass
class SequenceFold:
    """One held-out subject: the candidate its inner folds chose and what it scored."""

    subject: str
    chosen: SequenceCandidate
    inner: float  # the chosen candidate's pooled accuracy on the inner folds
    accuracy: float  # on the held-out subject
    decoded: float  # the same, each trial's segments decoded in order
    rows: int


@dataclass
class SequenceNested:
    """The outer folds, and each candidate's plain leave-one-subject-out accuracy."""

    folds: list[SequenceFold]
    per_candidate: dict[SequenceCandidate, tuple[float, float]]  # pooled (raw, decoded)
    seconds: float

    def pooled(self, decoded: bool = False) -> float:
        """Return the outer accuracy pooled over every held-out segment."""
        rows = sum(f.rows for f in self.folds)
        hits = sum((f.decoded if decoded else f.accuracy) * f.rows for f in self.folds)
        return hits / max(rows, 1)


def nested_sequence(
    trials: list[Trial],
    grid: SequenceGrid,
    *,
    task_models: Mapping[str, TaskModel],
    settings: FitSettings = FitSettings(),
    tick: Optional[Callable[[str], None]] = None,
) -> SequenceNested:
    """Run sequence-wise nested leave-one-subject-out over ``grid`` (see the module docstring).

    ``task_models``: each subject's task model, learned without it (it decodes that subject's
    held-out segments).
    """
    started = time.monotonic()
    trials, subjects = nested_subjects(trials, 'sequence-wise nested leave-one-subject-out')
    predicted = _held_out_predictions(trials, subjects, grid=grid, settings=settings, tick=tick)

    def outer_hits(c: SequenceCandidate, subject: str) -> tuple[int, int, int]:
        """Return raw hits, order-decoded hits and rows of ``c``'s fit without ``subject``."""
        rows, proba = _probabilities(predicted, frozenset([subject]), c=c, subject=subject)
        decoded = np.empty(len(rows), dtype=np.int64)
        for name in np.unique(rows.trials):
            in_trial = np.flatnonzero(rows.trials == name)  # a trial's segments, in time order
            decoded[in_trial] = decode_segments(task_models[subject], proba[in_trial])
        raw = int(np.sum(proba.argmax(axis=1) == rows.labels))
        return raw, int(np.sum(decoded == rows.labels)), len(rows)

    outer = {(c, u): outer_hits(c, u) for c in grid.candidates for u in subjects}
    folds = []
    for u in subjects:
        inner = {}
        for c in grid.candidates:
            counts = [
                _hits(predicted, without, c=c, subject=v)
                for without, v in inner_folds(subjects, frozenset([u]))
            ]
            inner[c] = sum(h for h, _ in counts) / sum(n for _, n in counts)
        chosen = max(grid.candidates, key=lambda c: inner[c])  # ties: the first listed
        raw, decoded, n = outer[chosen, u]
        folds.append(SequenceFold(u, chosen, inner[chosen], raw / n, decoded / n, n))
    per_candidate = {}
    for c in grid.candidates:
        raw, decoded, n = (
            sum(column) for column in zip(*(outer[c, u] for u in subjects), strict=True)
        )
        per_candidate[c] = (raw / n, decoded / n)
    return SequenceNested(folds, per_candidate, time.monotonic() - started)


# (held out, features, family) -> (held-out rows, their class probabilities)
Predicted = dict[tuple[frozenset, str, str], tuple[Dataset, np.ndarray]]


def _held_out_predictions(
    trials: list[Trial],
    subjects: list[str],
    *,
    grid: SequenceGrid,
    settings: FitSettings,
    tick: Optional[Callable[[str], None]],
) -> Predicted:
    """Fit every family on every feature choice without each held-out set; predict the set.

    Each held-out set is one job of the run's engine; the sets come back in order.
    """
    sets = held_out_sets(subjects)
    work = partial(_predictions_without, trials, grid=grid, seed=settings.seed)
    predicted = {}
    found_by_set = in_order(work, sets, jobs=settings.jobs, backend=settings.backend)
    for held, found in zip(sets, found_by_set, strict=True):
        for (features, family), prediction in found.items():
            predicted[held, features, family] = prediction
            if tick:
                tick(f'{family}, {features} without {"+".join(sorted(held))}')
    return predicted


def _predictions_without(
    trials: list[Trial], held: frozenset, *, grid: SequenceGrid, seed: int
) -> dict[tuple[str, str], tuple[Dataset, np.ndarray]]:
    """Map (features, family) to the rows of ``held`` and the fit without them's probabilities."""
    train = [t for t in trials if t.subject not in held]
    test = [t for t in trials if t.subject in held]
    calibration = domain_calibration(train)
    found = {}
    for features, members in itertools.groupby(grid.members(), key=lambda m: m[0]):
        spec = FeatureSpec(**grid.features[features], **calibration)
        train_rows, test_rows = build(train, 'sequence', spec), build(test, 'sequence', spec)
        for _, family in members:
            model, _ = fit(family, train_rows, seed=seed, n_jobs=1)  # the same trees anywhere
            proba = class_probabilities(
                model.predict_proba(test_rows.features),
                model.classes_,
                len(train_rows.classes),
            )
            found[features, family] = (test_rows, proba)
    return found


def _probabilities(
    predicted: Predicted, held: frozenset, *, c: SequenceCandidate, subject: str
) -> tuple[Dataset, np.ndarray]:
    """Return ``subject``'s rows and ``c``'s probabilities of them (its families' mean)."""
    rows, _ = predicted[held, c.features, c.families[0]]
    mask = rows.subjects == subject
    mean = np.mean([predicted[held, c.features, f][1][mask] for f in c.families], axis=0)
    return rows.subset(mask), mean


def _hits(
    predicted: Predicted, held: frozenset, *, c: SequenceCandidate, subject: str
) -> tuple[int, int]:
    """Return how many of ``subject``'s rows ``c`` labels right, and how many there are."""
    rows, proba = _probabilities(predicted, held, c=c, subject=subject)
    return int(np.sum(proba.argmax(axis=1) == rows.labels)), len(rows)
