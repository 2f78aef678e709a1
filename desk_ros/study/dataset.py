# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Labelled feature matrices of the study's three protocols, built from trials.

- ``sequence``: one row per annotated segment, resampled over its span;
- ``frame``: one row per reference-arm sample, its 14 instantaneous values
  (the study's frame-wise protocol);
- ``online``: one row per reference-arm sample, the causal window ending
  there (what the live recognizer computes); with a ``lag``, labelled with the
  annotation ``lag`` seconds before the window's end (what a confirmed label's
  lagged classifier learns).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial
import hashlib
from pathlib import Path

import numpy as np

from desk_ros.core.features import (
    FeatureSpec,
    causal_features,
    domain_calibration,
    sample_arms,
    segment_features,
    window_features,
)
from desk_ros.core.manifest import ROW_KINDS, RowKind
from desk_ros.core.trial import ARMS, REFERENCE_ARM, Trial, label_at
from desk_ros.io.engine import Backend, in_order
from desk_ros.study.augment import mirrored
from desk_ros.study.errors import StudyError

__all__ = [
    'Dataset',
    'build',
    'build_mirrored',
    'fingerprint',
    'trial_rows',
    'trigger_times',
]


@dataclass
class Dataset:
    """Rows of features with their class index into ``classes``, subject and trial name."""

    features: np.ndarray
    labels: np.ndarray
    subjects: np.ndarray
    trials: np.ndarray
    classes: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.labels)

    def subset(self, mask: np.ndarray) -> 'Dataset':
        """Return the rows where ``mask`` holds."""
        return Dataset(
            self.features[mask],
            self.labels[mask],
            self.subjects[mask],
            self.trials[mask],
            self.classes,
        )

    @staticmethod
    def concat(parts: list[Dataset]) -> Dataset:
        """All rows of ``parts`` in order (they must share one vocabulary)."""
        classes = {p.classes for p in parts}
        if len(classes) != 1:
            raise StudyError(f'rows of different vocabularies: {sorted(classes)}')
        return Dataset(
            *(
                np.concatenate([getattr(p, f) for p in parts])
                for f in ('features', 'labels', 'subjects', 'trials')
            ),
            classes.pop(),
        )


def trigger_times(trial: Trial, spec: FeatureSpec) -> np.ndarray:
    """Reference-arm stamps at which a full causal window exists for both arms."""
    stamps = trial.arms[REFERENCE_ARM].time
    first = max(float(trial.arms[a].time[0]) for a in ARMS)
    lead = spec.window_seconds or 0.0
    return stamps[stamps - lead >= first]


def trial_rows(
    trial: Trial, row_kind: RowKind, spec: FeatureSpec, *, stride: int = 1, lag: float = 0.0
) -> Dataset:
    """One trial's labelled rows of ``row_kind``; unlabelled frames are left out.

    ``lag`` (online rows only): label each window with the annotation ``lag`` seconds before
    its end. Rows are float64: float32 rows make an MLP's fit depend on how many BLAS threads
    run it (5 of S3's 1,992 real held-out frames moved between one and two), so a run's results
    would depend on its --jobs.
    """
    if lag and row_kind != 'online':
        raise StudyError(f'a lag labels online rows only, not {row_kind} rows')
    if row_kind == 'sequence':
        features, labels = segment_features(trial, spec)
    else:
        times = trigger_times(trial, spec)[::stride]
        labels = label_at(trial.segments, times - lag)
        times, labels = times[labels >= 0], labels[labels >= 0]
        if not len(times):  # no frame labelled: a trial's shared segments may lie before them
            features = np.empty((0, spec.size))
        elif row_kind == 'frame':
            features = window_features(
                sample_arms(trial.arms, times[:, None]), spec, np.zeros(len(times))
            )
        elif row_kind == 'online':
            features = causal_features(trial.arms, times, spec)
        else:
            raise StudyError(f'unknown protocol {row_kind!r}; known: {", ".join(ROW_KINDS)}')
    n = len(labels)
    return Dataset(
        features.reshape(n, -1) if n else features,
        np.asarray(labels, dtype=np.int64),
        np.full(n, trial.subject),
        np.full(n, trial.name),
        trial.classes,
    )


def build(
    trials: list[Trial],
    row_kind: RowKind,
    spec: FeatureSpec,
    *,
    stride: int = 1,
    lag: float = 0.0,
    mirror: bool = False,
    jobs: int = 1,
    backend: Backend = 'loky',
) -> Dataset:
    """Rows of every trial; trials without annotations contribute nothing.

    ``lag``: see :func:`trial_rows`. ``mirror`` (training rows only): followed by the rows of
    the trials' mirrored copies (:func:`build_mirrored`). Each trial's rows are built on their
    own, ``jobs`` trials at a time on the engine's ``backend``, in order.
    """
    annotated = [t for t in trials if t.segments]
    if not annotated:
        raise StudyError('no annotated trials to build a data set from')
    work = partial(trial_rows, row_kind=row_kind, spec=spec, stride=stride, lag=lag)
    parts = list(in_order(work, annotated, jobs=jobs, backend=backend))
    if mirror:
        parts.append(
            build_mirrored(
                trials, row_kind, spec, stride=stride, lag=lag, jobs=jobs, backend=backend
            )
        )
    return Dataset.concat(parts)


def build_mirrored(
    trials: list[Trial],
    row_kind: RowKind,
    spec: FeatureSpec,
    *,
    stride: int = 1,
    lag: float = 0.0,
    jobs: int = 1,
    backend: Backend = 'loky',
) -> Dataset:
    """Rows of the trials' mirrored copies (:func:`desk_ros.study.augment.mirrored`).

    The copies are a domain of their own: their features use their own calibration, as a
    robot's do in the transfer sweep, so that an arm's angles and positions centre where the
    recorded trials' do. Sequence rows follow the trials' own row for row.
    """
    copies = [mirrored(t) for t in trials if t.segments]
    calibrated = replace(spec, **domain_calibration(copies))
    return build(copies, row_kind, calibrated, stride=stride, lag=lag, jobs=jobs, backend=backend)


def fingerprint(trials: list[Trial]) -> str:
    """Return a short hash of the files the trials were read from: which data a model saw.

    The bytes read, not the floats computed from them (those change in their last digit
    between machines); a bag is hashed file by file.
    """
    digest = hashlib.sha256()
    for trial in sorted(trials, key=lambda t: t.name):
        digest.update(trial.name.encode())
        for source in sorted(trial.source_files):
            path = Path(source)
            for file in sorted(path.rglob('*')) if path.is_dir() else [path]:
                if file.is_file():
                    digest.update(file.name.encode())
                    digest.update(file.read_bytes())
    return digest.hexdigest()[:16]
