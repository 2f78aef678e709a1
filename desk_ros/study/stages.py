# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The stages of a training run: each experiment the run asks for, its progress steps, its result.

:func:`plan` turns a :class:`~desk_ros.study.config.TrainConfig` and the rows it reads into
:class:`Stage` objects in run order; running a stage fills its part of :class:`Experiments`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.decoder import held_out_task_models
from desk_ros.core.features import FeatureSpec
from desk_ros.core.trial import Trial, classes_of
from desk_ros.study.classifiers import takes_series
from desk_ros.study.config import TrainConfig
from desk_ros.study.confirmed_selection import ConfirmedStudy, confirmed_study, study_steps
from desk_ros.study.dataset import Dataset
from desk_ros.study.experiments import (
    MIRRORED,
    FoldResult,
    leave_one_subject_out,
    random_splits,
    transfer_sweep,
)
from desk_ros.study.grids import (
    DECODER_WEIGHT,
    SEQUENCE_GRID,
    STUDY_WEIGHTS,
    TRANSFER_SEEDS,
    TRANSFER_SHARES,
    nested_grid,
)
from desk_ros.study.online_study import StudyResult, default_choices, run_study
from desk_ros.study.segment_study import SegmentStudy, run_segment_study
from desk_ros.study.selection import NestedResult, model_setting, nested_loso
from desk_ros.study.sequence_selection import SequenceNested, nested_sequence

__all__ = [
    'Experiments',
    'Stage',
    'Tick',
    'confirmed_stage',
    'decoding_stage',
    'fold_stage',
    'fold_stages',
    'nested_stage',
    'plan',
    'segments_stage',
    'sequence_nested_stage',
    'transfer_stages',
    'transfer_sweeps',
]

Tick = Callable[[str], None]


@dataclass
class Experiments:
    """What the stages of a run found, each stage filling its part."""

    folds: list[FoldResult] = field(default_factory=list)
    decoding: list[StudyResult] = field(default_factory=list)
    nested: Optional[NestedResult] = None
    confirmed: Optional[ConfirmedStudy] = None
    segments: Optional[SegmentStudy] = None
    sequence_nested: Optional[SequenceNested] = None


@dataclass(frozen=True)
class Stage:
    """One experiment of a run: its name, its progress steps and what runs it."""

    name: str
    steps: int
    run: Callable[[Tick, Experiments], None]


def plan(
    config: TrainConfig,
    trials: list[Trial],
    *,
    rows: dict[str, Dataset],
    specs: dict[str, FeatureSpec],
    sim_trials: Optional[list[Trial]],
    copies: Optional[dict[str, Dataset]] = None,
) -> list[Stage]:
    """Return the stages of a run, in order; the progress total is the sum of their steps.

    ``copies``: each row kind's rows of the trials' mirrored copies (``--mirror`` on or
    choose): every fold stage runs again with them beside its training rows.
    """
    protocols = config.protocols
    subjects = sorted({t.subject for t in trials})
    # leave-one-subject-out folds, none with one subject
    subjects = subjects if len(subjects) > 1 else []
    stages = fold_stages(config, trials, rows=rows, subjects=subjects)
    if copies:
        stages += fold_stages(config, trials, rows=rows, subjects=subjects, copies=copies)
    if 'sequence-nested' in protocols:
        stages.append(sequence_nested_stage(config, trials, subjects))
    if 'decoding' in protocols:
        stages.append(decoding_stage(config, trials, spec=specs['online'], subjects=subjects))
    if 'nested' in protocols:
        stages.append(nested_stage(config, trials, subjects))
    if 'confirmed' in protocols:
        stages.append(confirmed_stage(config, trials, subjects))
    if 'segments' in protocols:
        stages.append(segments_stage(trials, subjects))
    if sim_trials is not None:
        stages += transfer_stages(config, trials, specs=specs, sim_trials=sim_trials)
    return stages


def fold_stages(
    config: TrainConfig,
    trials: list[Trial],
    *,
    rows: dict[str, Dataset],
    subjects: list[str],
    copies: Optional[dict[str, Dataset]] = None,
) -> list[Stage]:
    """Return the random-split and leave-one-subject-out stages of each protocol and classifier.

    ``copies``: the mirrored copies' rows join the training rows (random splits: sequence rows
    only, the ones that pair a copy with its row).
    """
    task_models = (
        held_out_task_models(trials, len(classes_of(trials)), DECODER_WEIGHT)
        if 'sequence' in config.protocols and subjects
        else None
    )
    stages = []
    for row_kind in rows:
        for classifier in config.classifiers:
            if takes_series(classifier) and row_kind != 'sequence':
                continue
            name = f'{row_kind} {classifier}' + (MIRRORED if copies else '')
            mirrored = {'copies': copies[row_kind]} if copies else {}
            if row_kind != 'online' and (not copies or row_kind == 'sequence'):
                stages.append(
                    fold_stage(
                        name,
                        config.repeats,
                        random_splits,
                        rows[row_kind],
                        row_kind,
                        classifier,
                        repeats=config.repeats,
                        **mirrored,
                    )
                )
            if subjects:
                stages.append(
                    fold_stage(
                        name,
                        len(subjects),
                        leave_one_subject_out,
                        rows[row_kind],
                        row_kind,
                        classifier=classifier,
                        task_models=task_models if row_kind == 'sequence' else None,
                        seed=config.seed,
                        **mirrored,
                    )
                )
    return stages


def sequence_nested_stage(config: TrainConfig, trials: list[Trial], subjects: list[str]) -> Stage:
    """Return the stage of sequence-wise candidates chosen inside the training subjects."""

    def run(tick: Tick, found: Experiments) -> None:
        found.sequence_nested = nested_sequence(trials, SEQUENCE_GRID, seed=config.seed, tick=tick)

    return Stage('sequence nested', SEQUENCE_GRID.steps(subjects), run)


def decoding_stage(
    config: TrainConfig, trials: list[Trial], *, spec: FeatureSpec, subjects: list[str]
) -> Stage:
    """Return the stage of the online feature and task-decoding study, leave-one-subject-out."""
    choices = default_choices(spec)

    def run(tick: Tick, found: Experiments) -> None:
        found.decoding = run_study(
            trials,
            choices,
            classifier=config.model_classifier,
            stride=config.stride,
            weights=STUDY_WEIGHTS,
            seed=config.seed,
            tick=tick,
        )

    return Stage('decoding', len(choices) * len(subjects), run)


def nested_stage(config: TrainConfig, trials: list[Trial], subjects: list[str]) -> Stage:
    """Return the stage of online settings chosen inside the training subjects (nested)."""

    def run(tick: Tick, found: Experiments) -> None:
        found.nested = nested_loso(
            trials,
            nested_grid(config),
            stride=config.stride,
            seed=config.seed,
            n_jobs=config.jobs,
            backend=config.backend,
            tick=tick,
        )

    return Stage('nested', nested_grid(config).steps(subjects), run)


def confirmed_stage(config: TrainConfig, trials: list[Trial], subjects: list[str]) -> Stage:
    """Return the stage of confirmed labels at each lag on the nested folds (and a model's)."""
    # a written model confirms DEFAULT_LAG_S back, chosen here (one subject held out at most)
    writes = config.model is not None and len(config.model_holdout) <= 1
    model_lag = DEFAULT_LAG_S if writes else None
    steps = study_steps(len(subjects), config.confirmed_lags, model_lag)

    def run(tick: Tick, found: Experiments) -> None:
        done = 0

        def counted(what: str) -> None:
            nonlocal done
            done += 1
            tick(what)

        base, held_out = None, frozenset(config.model_holdout)
        if model_lag is not None:
            base = model_setting(
                found.nested, nested_grid(config), subjects=subjects, held_out=held_out
            )
        found.confirmed = confirmed_study(
            trials,
            found.nested,
            grid=nested_grid(config),
            lags=config.confirmed_lags,
            stride=config.stride,
            seed=config.seed,
            n_jobs=config.jobs,
            model_base=base,
            model_held_out=held_out,
            model_lag=model_lag,
            tick=counted,
        )
        for _ in range(steps - done):  # the fits outer folds shared ran once
            tick('')

    return Stage('confirmed', steps, run)


def segments_stage(trials: list[Trial], subjects: list[str]) -> Stage:
    """Return the stage of segment events, gate and failure prediction on the nested folds."""

    def run(tick: Tick, found: Experiments) -> None:
        found.segments = run_segment_study(trials, found.nested, tick=tick)

    return Stage('', len(subjects), run)


def transfer_stages(
    config: TrainConfig,
    trials: list[Trial],
    *,
    specs: dict[str, FeatureSpec],
    sim_trials: list[Trial],
) -> list[Stage]:
    """Return the transfer sweeps' stages: source trials with shares of the target's data."""
    groups = len({t.subject for t in trials})
    return [
        fold_stage(
            f'transfer {row_kind} {classifier}',
            groups * len(TRANSFER_SHARES) * len(TRANSFER_SEEDS),
            transfer_sweep,
            sim_trials,
            trials,
            row_kind=row_kind,
            classifier=classifier,
            spec=specs[row_kind],
            shares=TRANSFER_SHARES,
            seeds=TRANSFER_SEEDS,
            calibrations=calibrations,
            stride=config.stride if row_kind == 'online' else 1,
        )
        for row_kind, classifier, calibrations in transfer_sweeps(config)
    ]


def fold_stage(
    name: str, steps: int, experiment: Callable[..., list[FoldResult]], *args, **kwargs
) -> Stage:
    """Return a stage of ``experiment(*args, **kwargs)``, which ticks ``steps`` times."""

    def run(tick: Tick, found: Experiments) -> None:
        found.folds.extend(experiment(*args, tick=lambda: tick(''), **kwargs))

    return Stage(name, steps, run)


def transfer_sweeps(config: TrainConfig) -> list[tuple[str, str, tuple[str, ...]]]:
    """List (row kind, classifier, calibrations) of each transfer sweep.

    Every classifier sequence-wise with per-domain calibration; the model's classifier with both
    calibrations, sequence-wise and online.
    """
    both = ('per-domain', 'shared')
    sweeps = [
        ('sequence', classifier, both if classifier == config.model_classifier else both[:1])
        for classifier in config.classifiers
    ]
    if config.model_classifier not in config.classifiers:
        sweeps.append(('sequence', config.model_classifier, both))
    if 'online' in config.protocols:
        sweeps.append(('online', config.model_classifier, both))
    return sweeps
