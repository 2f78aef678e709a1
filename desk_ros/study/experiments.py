# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The study's evaluation protocols over a :class:`~desk_ros.study.dataset.Dataset`."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Callable, Iterable, Optional, Union

from joblib import delayed
import numpy as np
from sklearn.model_selection import train_test_split

from desk_ros.core.decoder import TaskModel, decode_segments
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.manifest import RowKind
from desk_ros.core.trial import Trial
from desk_ros.io.engine import parallel_work
from desk_ros.study.classifiers import fit
from desk_ros.study.config import FitSettings
from desk_ros.study.dataset import Dataset, build
from desk_ros.study.errors import StudyError

__all__ = [
    'CALIBRATIONS',
    'Fold',
    'FoldJob',
    'MIRRORED',
    'FoldResult',
    'HeldOutSubject',
    'RandomSplit',
    'TARGET_ONLY',
    'TransferFold',
    'fit',
    'fold_result',
    'leave_one_subject_out',
    'pooled_accuracy',
    'random_splits',
    'run_folds',
    'shared_segments',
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
class TransferFold:
    """Domain transfer: target group ``held_out`` tested, ``share`` of the rest's data shared.

    ``seed`` drew the order the pool's segments are shared in.
    """

    held_out: str
    seed: int
    share: float

    def __str__(self) -> str:
        return f'{self.held_out} {self.share:g}'


Fold = Union[RandomSplit, HeldOutSubject, TransferFold]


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
        """Which seed of a transfer sweep scored this (0 for other folds)."""
        return self.fold.seed if isinstance(self.fold, TransferFold) else 0


@dataclass(frozen=True)
class FoldJob:
    """One job of the run's engine that scores folds: its call, and its progress.

    ``call`` is a joblib delayed call returning a list of :class:`FoldResult`; ``steps`` is how
    many progress steps it counts for, under ``name``.
    """

    call: Any
    name: str = ''
    steps: int = 1


def pooled_accuracy(results: Iterable[FoldResult]) -> float:
    """Return the share of every held-out row of ``results`` labelled right (rows weigh alike)."""
    return float(np.mean(np.concatenate([r.y_true == r.y_pred for r in results])))


CALIBRATIONS = {'per-domain': 'transfer', 'shared': 'transfer, shared calibration'}  # -> scheme
TARGET_ONLY = 'target only'  # the transfer sweep's baseline: the shared target data alone
MIRRORED = ', mirrored'  # a scheme whose training rows have their mirrored copies beside them


def fold_result(
    row_kind: RowKind,
    classifier: str,
    *,
    scheme: str,
    fold: Fold,
    n_train: int,
    test: Dataset,
    predicted: np.ndarray,
) -> FoldResult:
    """Return the result of one fold: ``predicted`` class indices against ``test``'s labels."""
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
    model, n_train = fit(classifier, train, seed=seed, n_jobs=1)  # a job of the run's engine
    return fold_result(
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
    copies: Optional[Dataset] = None,
) -> list[FoldJob]:
    """Return the jobs of the study's protocol: ``repeats`` stratified random 80/20 splits.

    Each split is drawn and its fit seeded with the split's number, and is one job of the run's
    engine (:func:`run_folds`). ``copies``: each row's mirrored copy, row for row (sequence
    rows: a mirrored trial keeps its segments): the training rows' copies join them (scheme
    ``random, mirrored``); a test row's copy never does.
    """
    if copies is not None and not np.array_equal(copies.labels, data.labels):
        raise StudyError('random splits take mirrored copies row for row (sequence rows)')
    return [
        FoldJob(
            delayed(_random_split)(
                data, row_kind, classifier, seed=seed, test_size=test_size, copies=copies
            ),
            _protocol_name(row_kind, classifier, copies),
        )
        for seed in range(repeats)
    ]


def _protocol_name(row_kind: RowKind, classifier: str, copies: Optional[Dataset]) -> str:
    """Name a protocol's jobs in the run's progress: row kind, classifier, mirrored or not."""
    return f'{row_kind} {classifier}' + (MIRRORED if copies is not None else '')


def _random_split(
    data: Dataset,
    row_kind: RowKind,
    classifier: str,
    *,
    seed: int,
    test_size: float,
    copies: Optional[Dataset],
) -> list[FoldResult]:
    """Score one stratified random split of the rows, drawn and fitted with ``seed``."""
    train_rows, test_rows = train_test_split(
        np.arange(len(data)), test_size=test_size, random_state=seed, stratify=data.labels
    )
    train = data.subset(train_rows)
    if copies is not None:
        train = Dataset.concat([train, copies.subset(train_rows)])
    result = _score(
        row_kind,
        classifier,
        scheme='random' + (MIRRORED if copies is not None else ''),
        fold=RandomSplit(seed),
        train=train,
        test=data.subset(test_rows),
        seed=seed,
    )
    return [result]


def leave_one_subject_out(
    data: Dataset,
    row_kind: RowKind,
    *,
    classifier: str,
    task_models: Optional[dict[str, TaskModel]] = None,
    seed: int = 0,
    copies: Optional[Dataset] = None,
) -> list[FoldJob]:
    """Return the jobs that train on all subjects but one and test on that one, for each subject.

    Each held-out subject is one job of the run's engine (:func:`run_folds`); every fit is
    seeded with ``seed``.

    With ``task_models`` (held-out subject -> :class:`~desk_ros.core.decoder.TaskModel`
    learned without that subject) and sequence rows, each fold is scored a
    second time with the segments of each held-out trial decoded in order
    (scheme ``loso, order-decoded``), from the same fitted classifier. ``copies``: the rows of
    the trials' mirrored copies; the training subjects' join the training rows (schemes
    ``… , mirrored``).
    """
    return [
        FoldJob(
            delayed(_held_out_subject)(
                data,
                row_kind,
                str(subject),
                classifier=classifier,
                seed=seed,
                task_model=task_models[subject] if task_models is not None else None,
                copies=copies,
            ),
            _protocol_name(row_kind, classifier, copies),
        )
        for subject in np.unique(data.subjects)
    ]


def run_folds(
    jobs: Iterable[FoldJob],
    settings: FitSettings = FitSettings(),
    tick: Optional[Callable[[str], None]] = None,
) -> list[FoldResult]:
    """Run ``jobs`` on the run's engine, all at once; return their results in order.

    ``tick(name)`` is called a job's ``steps`` times as its results come back (its progress).
    One call for all of a run's folds keeps every worker busy to the end: a protocol's five
    subjects on two workers would leave one idle for the last.
    """
    jobs, results = list(jobs), []
    with parallel_work(jobs=settings.jobs, backend=settings.backend) as parallel:
        for job, fold_results in zip(jobs, parallel(job.call for job in jobs), strict=True):
            results.extend(fold_results)
            for _ in range(job.steps if tick else 0):
                tick(job.name)
    return results


def _held_out_subject(
    data: Dataset,
    row_kind: RowKind,
    subject: str,
    *,
    classifier: str,
    seed: int,
    task_model: Optional[TaskModel],
    copies: Optional[Dataset],
) -> list[FoldResult]:
    """Score the fold that holds ``subject`` out (and its segments decoded in order)."""
    suffix = MIRRORED if copies is not None else ''
    held = data.subjects == subject
    fold = HeldOutSubject(subject)
    train, test = data.subset(~held), data.subset(held)
    if copies is not None:
        train = Dataset.concat([train, copies.subset(copies.subjects != subject)])
    model, n_train = fit(classifier, train, seed=seed, n_jobs=1)  # a job of the run's engine
    proba = class_probabilities(
        model.predict_proba(test.features), model.classes_, len(data.classes)
    )
    results = [
        fold_result(
            row_kind,
            classifier,
            scheme='loso' + suffix,
            fold=fold,
            n_train=n_train,
            test=test,
            predicted=proba.argmax(axis=1),
        )
    ]
    if task_model is not None:
        decoded = np.empty(len(test), dtype=np.int64)
        for name in np.unique(test.trials):
            rows = np.flatnonzero(test.trials == name)  # a trial's segments, in time order
            decoded[rows] = decode_segments(task_model, proba[rows])
        results.append(
            fold_result(
                row_kind,
                classifier,
                scheme='loso, order-decoded' + suffix,
                fold=fold,
                n_train=n_train,
                test=test,
                predicted=decoded,
            )
        )
    return results


def transfer_sweep(
    source: list[Trial],
    target: list[Trial],
    *,
    row_kind: RowKind,
    classifier: str,
    spec: FeatureSpec,
    shares: tuple[float, ...],
    seeds: tuple[int, ...] = (0,),
    calibrations: tuple[str, ...] = ('per-domain',),
    stride: int = FitSettings.stride,
) -> list[FoldJob]:
    """Return the jobs of domain transfer: every source trial with growing shares of the target's.

    Each target group (``Trial.subject``: an operator, or a trial when the study folds by
    trial) is held out in turn; the other target trials are the pool. ``share`` is the share of
    the pool's annotated seconds that trains, as whole segments in an order drawn with
    ``seed`` (0: none, 1: all), as the study's ratio counts data, not trials. Beside each
    calibration's scheme (``per-domain``: the source trials in their own calibration, the
    target's in the pool's; ``shared``: both in the pool's), ``target only`` trains on the
    shared target data alone (from the first share above 0; left out where those rows are too
    few for the classifier to train on). Neither the held-out trials nor any annotation enter a
    calibration.
    """
    unknown = [c for c in calibrations if c not in CALIBRATIONS]
    if unknown:
        raise StudyError(f'unknown calibration {unknown[0]!r}; known: {", ".join(CALIBRATIONS)}')
    own_source = (
        build(source, row_kind, replace(spec, **domain_calibration(source)), stride=stride)
        if 'per-domain' in calibrations
        else None
    )
    return [
        FoldJob(
            delayed(_transfer_group)(
                source,
                target,
                group,
                own_source=own_source,
                row_kind=row_kind,
                classifier=classifier,
                spec=spec,
                shares=shares,
                seed=seed,
                calibrations=calibrations,
                stride=stride,
            ),
            f'transfer {row_kind} {classifier}',
            steps=len(shares),
        )
        for group in sorted({t.subject for t in target})
        for seed in seeds
    ]


def _transfer_group(
    source: list[Trial],
    target: list[Trial],
    group: str,
    *,
    own_source: Optional[Dataset],
    row_kind: RowKind,
    classifier: str,
    spec: FeatureSpec,
    shares: tuple[float, ...],
    seed: int,
    calibrations: tuple[str, ...],
    stride: int,
) -> list[FoldResult]:
    """Score ``group`` held out of the target at every share drawn with ``seed`` (a job)."""
    pool = [t for t in target if t.subject != group]
    pool_spec = replace(spec, **domain_calibration(pool))
    test = build([t for t in target if t.subject == group], row_kind, pool_spec, stride=stride)
    sources = {
        CALIBRATIONS[c]: own_source
        if c == 'per-domain'
        else build(source, row_kind, pool_spec, stride=stride)
        for c in calibrations
    }
    results = []
    for share in shares:
        shared = _shared_rows(pool, share, seed, row_kind=row_kind, spec=pool_spec, stride=stride)
        training = {scheme: [rows] for scheme, rows in sources.items()}
        if share > 0:
            training[TARGET_ONLY] = []
        for scheme, parts in training.items():
            train = Dataset.concat(parts + ([shared] if shared is not None else []))
            try:
                scored = _score(
                    row_kind,
                    classifier,
                    scheme=scheme,
                    fold=TransferFold(group, seed, share),
                    train=train,
                    test=test,
                    seed=seed,
                )
            except ValueError:
                if scheme != TARGET_ONLY:
                    raise
                # a few shared segments can be too little for the classifier to train on at
                # all (an MLP's early-stopping split, an SVM's calibration folds): that cell
                # of the baseline is left out, not guessed
                continue
            results.append(scored)
    return results


def shared_segments(pool: list[Trial], share: float, seed: int) -> list[Trial]:
    """Return ``pool`` keeping whole segments for ``share`` of its annotated seconds.

    The segments are taken in an order drawn with ``seed`` until their seconds reach the share
    (none for 0, all for 1); a trial keeps its kinematics (the windows' history) either way.
    """
    keys = [(i, j) for i, t in enumerate(pool) for j in range(len(t.segments))]
    seconds = np.array([pool[i].segments[j].end - pool[i].segments[j].start for i, j in keys])
    order = np.random.default_rng([seed, 4099]).permutation(len(keys))
    reached = np.cumsum(seconds[order]) >= share * seconds.sum() - 1e-9
    count = 0 if share <= 0 else int(np.argmax(reached)) + 1
    kept = {keys[k] for k in order[:count]}
    return [
        replace(t, segments=[s for j, s in enumerate(t.segments) if (i, j) in kept])
        for i, t in enumerate(pool)
    ]


def _shared_rows(
    pool: list[Trial],
    share: float,
    seed: int,
    *,
    row_kind: RowKind,
    spec: FeatureSpec,
    stride: int,
) -> Optional[Dataset]:
    """Return the rows of the shared segments of ``pool`` (None when no segment is shared)."""
    kept = [t for t in shared_segments(pool, share, seed) if t.segments]
    return build(kept, row_kind, spec, stride=stride) if kept else None


def summarise(results: list[FoldResult]) -> dict[tuple[str, str, str], dict[str, float]]:
    """Mean and standard deviation of accuracy per (row kind, classifier, scheme).

    LOSO accuracy is pooled over all held-out rows (each subject weighted by
    its rows); random splits report the mean and std over the repeats.
    """
    table = {}
    for key in sorted({(r.row_kind, r.classifier, r.scheme) for r in results}):
        group = [r for r in results if (r.row_kind, r.classifier, r.scheme) == key]
        accs = np.array([r.accuracy for r in group])
        table[key] = {
            'mean': float(accs.mean()),
            'std': float(accs.std()),
            'pooled': pooled_accuracy(group),
            'folds': len(group),
        }
    return table
