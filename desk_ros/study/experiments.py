# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The study's evaluation protocols over a :class:`~desk_ros.study.dataset.Dataset`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Optional, Union

import numpy as np
from sklearn.base import ClassifierMixin
from sklearn.model_selection import train_test_split

from desk_ros.core.decoder import TaskModel, decode_segments
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.manifest import RowKind
from desk_ros.core.trial import Trial
from desk_ros.study.classifiers import MAX_TRAIN_ROWS, make_classifier, single_threaded
from desk_ros.study.dataset import Dataset, build
from desk_ros.study.errors import StudyError

__all__ = [
    'CALIBRATIONS',
    'Fold',
    'FoldResult',
    'HeldOutSubject',
    'RandomSplit',
    'TransferSplit',
    'fit',
    'leave_one_subject_out',
    'random_splits',
    'summarise',
    'transfer_sweep',
]


@dataclass(frozen=True)
class RandomSplit:
    """A stratified random split of the rows, drawn with ``seed``."""

    seed: int

    def __str__(self) -> str:
        return str(self.seed)


@dataclass(frozen=True)
class HeldOutSubject:
    """Leave-one-subject-out: every subject but ``subject`` trains, ``subject`` is tested."""

    subject: str

    def __str__(self) -> str:
        return self.subject


@dataclass(frozen=True)
class TransferSplit:
    """Sim-to-real: the real trials split by seed ``split``, ``real_share`` of their pool added."""

    split: int
    real_share: float

    def __str__(self) -> str:
        return f'{self.real_share:g}'


Fold = Union[RandomSplit, HeldOutSubject, TransferSplit]


@dataclass
class FoldResult:
    """The outcome of one train/test split."""

    row_kind: RowKind
    classifier: str
    scheme: str  # 'random', 'loso', 'loso, order-decoded' or a CALIBRATIONS scheme
    fold: Fold
    accuracy: float
    n_train: int
    n_test: int
    y_true: np.ndarray
    y_pred: np.ndarray

    @property
    def split(self) -> int:
        """Which real-trial split of a transfer sweep scored this (0 for other folds)."""
        return self.fold.split if isinstance(self.fold, TransferSplit) else 0


CALIBRATIONS = {'per-domain': 'transfer', 'shared': 'transfer, shared calibration'}  # -> scheme


def fit(
    classifier: str, train: Dataset, *, seed: int, n_jobs: int = 2, lagged: bool = False
) -> tuple[ClassifierMixin, int]:
    """Fit ``classifier`` on ``train``, subsampled where :data:`MAX_TRAIN_ROWS` says.

    ``lagged``: at a lagged classifier's size (:func:`make_classifier`). The model trains on
    ``n_jobs`` and comes back predicting on one thread: a forest's threads add its trees'
    probabilities in the order they finish, which moved a tie's label between two runs of
    the same fit (one frame in 1,109 of the synthetic study's rf fold of S4).
    """
    rows = np.arange(len(train))
    cap = MAX_TRAIN_ROWS.get(classifier)
    if cap is not None and len(rows) > cap:
        rows = np.random.default_rng(seed).choice(rows, cap, replace=False)
    model = make_classifier(classifier, seed, n_jobs, lagged=lagged)
    return single_threaded(model.fit(train.features[rows], train.labels[rows])), len(rows)


def _result(
    row_kind: RowKind,
    classifier: str,
    *,
    scheme: str,
    fold: Fold,
    n_train: int,
    test: Dataset,
    predicted: np.ndarray,
) -> FoldResult:
    return FoldResult(
        row_kind,
        classifier,
        scheme,
        fold,
        float(np.mean(predicted == test.labels)),
        n_train,
        len(test),
        test.labels,
        predicted,
    )


def _score(
    row_kind: RowKind,
    classifier: str,
    *,
    scheme: str,
    fold: Fold,
    train: Dataset,
    test: Dataset,
    seed: int,
) -> FoldResult:
    model, n_train = fit(classifier, train, seed=seed)
    return _result(
        row_kind,
        classifier,
        scheme=scheme,
        fold=fold,
        n_train=n_train,
        test=test,
        predicted=model.predict(test.features),
    )


def random_splits(
    data: Dataset,
    row_kind: RowKind,
    classifier: str,
    *,
    repeats: int = 5,
    test_size: float = 0.2,
    tick: Optional[Callable] = None,
) -> list[FoldResult]:
    """Score the study's protocol: ``repeats`` stratified random 80/20 splits of the rows."""
    results = []
    for seed in range(repeats):
        train_rows, test_rows = train_test_split(
            np.arange(len(data)), test_size=test_size, random_state=seed, stratify=data.labels
        )
        results.append(
            _score(
                row_kind,
                classifier,
                scheme='random',
                fold=RandomSplit(seed),
                train=data.subset(train_rows),
                test=data.subset(test_rows),
                seed=seed,
            )
        )
        if tick:
            tick()
    return results


def leave_one_subject_out(
    data: Dataset,
    row_kind: RowKind,
    *,
    classifier: str,
    tick: Optional[Callable] = None,
    task_models: Optional[dict[str, TaskModel]] = None,
    seed: int = 0,
) -> list[FoldResult]:
    """Train on all subjects but one, test on that one, for each subject (fits seeded ``seed``).

    With ``task_models`` (held-out subject -> :class:`~desk_ros.core.decoder.TaskModel`
    learned without that subject) and sequence rows, each fold is scored a
    second time with the segments of each held-out trial decoded in order
    (scheme ``loso, order-decoded``), from the same fitted classifier.
    """
    results = []
    for subject in np.unique(data.subjects):
        held = data.subjects == subject
        fold = HeldOutSubject(str(subject))
        train, test = data.subset(~held), data.subset(held)
        model, n_train = fit(classifier, train, seed=seed)
        proba = class_probabilities(
            model.predict_proba(test.features), model.classes_, len(data.classes)
        )
        results.append(
            _result(
                row_kind,
                classifier,
                scheme='loso',
                fold=fold,
                n_train=n_train,
                test=test,
                predicted=proba.argmax(axis=1),
            )
        )
        if task_models is not None:
            decoded = np.empty(len(test), dtype=np.int64)
            for name in np.unique(test.trials):
                rows = np.flatnonzero(test.trials == name)  # a trial's segments, in time order
                decoded[rows] = decode_segments(task_models[subject], proba[rows])
            results.append(
                _result(
                    row_kind,
                    classifier,
                    scheme='loso, order-decoded',
                    fold=fold,
                    n_train=n_train,
                    test=test,
                    predicted=decoded,
                )
            )
        if tick:
            tick()
    return results


def transfer_sweep(
    simulated: list[Trial],
    real: list[Trial],
    *,
    row_kind: RowKind,
    classifier: str,
    spec: FeatureSpec,
    ratios: tuple[float, ...],
    splits: tuple[int, ...] = (0,),
    calibrations: tuple[str, ...] = ('per-domain',),
    stride: int = 1,
    test_share: float = 0.3,
    tick: Optional[Callable] = None,
) -> list[FoldResult]:
    """Sim-to-real: train on every simulated trial plus a growing share of real ones.

    For each seed in ``splits`` the real trials are split once, by trial, into a training pool
    and a held-out test set; ``ratio`` is the share of the pool added to the simulated trials
    (0: simulated only, 1: all of the pool). Each of ``calibrations`` says whose
    :func:`~desk_ros.core.features.domain_calibration` each domain's features use: ``per-domain``
    (scheme ``transfer``), the simulated trials their own and the real ones the pool's;
    ``shared`` (scheme ``transfer, shared calibration``), both the pool's. The test trials never
    enter a calibration, and no calibration reads annotations.
    """
    unknown = [c for c in calibrations if c not in CALIBRATIONS]
    if unknown:
        raise StudyError(f'unknown calibration {unknown[0]!r}; known: {", ".join(CALIBRATIONS)}')
    # the simulated trials' own calibration does not depend on the split
    own_sim_rows = (
        build(simulated, row_kind, replace(spec, **domain_calibration(simulated)), stride=stride)
        if 'per-domain' in calibrations
        else None
    )
    results = []
    for split in splits:
        test, pool_rows, pool_names, real_spec = _real_split(
            real, split=split, row_kind=row_kind, spec=spec, stride=stride, test_share=test_share
        )
        for calibration in calibrations:
            sim_rows = (
                own_sim_rows
                if calibration == 'per-domain'
                else build(simulated, row_kind, real_spec, stride=stride)
            )
            for ratio in ratios:
                chosen = pool_names[: int(round(ratio * len(pool_names)))]
                train = Dataset.concat(
                    [sim_rows, pool_rows.subset(np.isin(pool_rows.trials, chosen))]
                )
                results.append(
                    _score(
                        row_kind,
                        classifier,
                        scheme=CALIBRATIONS[calibration],
                        fold=TransferSplit(int(split), float(ratio)),
                        train=train,
                        test=test,
                        seed=split,
                    )
                )
                if tick:
                    tick()
    return results


def _real_split(
    real: list[Trial],
    *,
    split: int,
    row_kind: RowKind,
    spec: FeatureSpec,
    stride: int,
    test_share: float,
) -> tuple[Dataset, Dataset, np.ndarray, FeatureSpec]:
    """Split the real trials by trial with seed ``split``: a test set and a training pool.

    Returns the test rows, the pool's rows, the pool's trial names in the order they join
    the training data, and the pool's calibration of ``spec`` (both row sets use it).
    """
    names = sorted(t.name for t in real)
    rng = np.random.default_rng(split)
    test_names = set(rng.choice(names, max(1, int(round(test_share * len(names)))), replace=False))
    pool = [t for t in real if t.name not in test_names]
    real_spec = replace(spec, **domain_calibration(pool))
    pool_rows = build(pool, row_kind, real_spec, stride=stride)
    test = build([t for t in real if t.name in test_names], row_kind, real_spec, stride=stride)
    return test, pool_rows, rng.permutation(sorted(t.name for t in pool)), real_spec


def summarise(results: list[FoldResult]) -> dict[tuple[str, str, str], dict[str, float]]:
    """Mean and standard deviation of accuracy per (row kind, classifier, scheme).

    LOSO accuracy is pooled over all held-out rows (each subject weighted by
    its rows); random splits report the mean and std over the repeats.
    """
    table = {}
    for key in sorted({(r.row_kind, r.classifier, r.scheme) for r in results}):
        group = [r for r in results if (r.row_kind, r.classifier, r.scheme) == key]
        accs = np.array([r.accuracy for r in group])
        pooled = float(np.mean(np.concatenate([r.y_true == r.y_pred for r in group])))
        table[key] = {
            'mean': float(accs.mean()),
            'std': float(accs.std()),
            'pooled': pooled,
            'folds': len(group),
        }
    return table
