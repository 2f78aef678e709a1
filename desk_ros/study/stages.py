# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The stages of a training run: each experiment the run asks for, its progress steps, its result.

:func:`plan` turns a run's :class:`~desk_ros.study.context.RunContext` into :class:`Stage`
objects in run order; running a stage fills its part of
:class:`~desk_ros.study.findings.Findings`.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import product
from typing import Callable, Optional

from desk_ros.core.alignment import markers_of
from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.study.alignment_study import alignment_study
from desk_ros.study.alignment_study import study_steps as alignment_steps
from desk_ros.study.choice import inner_folds
from desk_ros.study.config import TrainConfig
from desk_ros.study.confirmed_selection import confirmed_study, study_steps
from desk_ros.study.context import RunContext
from desk_ros.study.dataset import Dataset
from desk_ros.study.experiments import (
    FoldJob,
    leave_one_subject_out,
    random_splits,
    run_folds,
    transfer_sweep,
)
from desk_ros.study.findings import Findings
from desk_ros.study.grids import (
    DECODER_WEIGHT,
    SEQUENCE_GRID,
    STUDY_WEIGHTS,
    TRANSFER_SEEDS,
    TRANSFER_SHARES,
)
from desk_ros.study.names import takes_series
from desk_ros.study.online_study import default_choices, run_study
from desk_ros.study.segment_study import run_segment_study
from desk_ros.study.selection import (
    model_setting,
    nested_loso,
    outer_fold_keys,
    published_keys,
)
from desk_ros.study.sequence_selection import nested_sequence

__all__ = [
    'Stage',
    'Tick',
    'alignment_stage',
    'confirmed_stage',
    'decoding_stage',
    'fold_jobs',
    'folds_stage',
    'nested_stage',
    'plan',
    'segments_stage',
    'sequence_nested_stage',
    'transfer_stage',
    'transfer_sweeps',
]

Tick = Callable[[str], None]


@dataclass(frozen=True)
class Stage:
    """One experiment of a run: its name, its progress steps and what runs it."""

    name: str
    steps: int
    run: Callable[[Tick, Findings], None]


def plan(context: RunContext) -> list[Stage]:
    """Return the stages of a run, in order; the progress total is the sum of their steps."""
    protocols = context.config.protocols
    stages = [folds_stage(context)]
    if 'sequence-nested' in protocols:
        stages.append(sequence_nested_stage(context))
    if 'decoding' in protocols:
        stages.append(decoding_stage(context))
    if 'nested' in protocols:
        stages.append(nested_stage(context))
    if 'confirmed' in protocols:
        stages.append(confirmed_stage(context))
    if 'segments' in protocols:
        stages.append(segments_stage(context))
    if 'alignment' in protocols:
        stages.append(alignment_stage(context))
    if context.source is not None:
        stages.append(transfer_stage(context))
    return stages


def folds_stage(context: RunContext) -> Stage:
    """Return the stage of every protocol's random splits and leave-one-subject-out folds.

    Their jobs run on the engine at once, in the order of :func:`fold_jobs`. With mirrored
    copies (``--mirror`` on or choose) every protocol runs again with them beside its training
    rows.
    """
    copies = [None, context.copies] if context.copies else [None]
    jobs = [job for c in copies for job in fold_jobs(context, copies=c)]

    def run(tick: Tick, found: Findings) -> None:
        found.folds.extend(run_folds(jobs, context.fit_settings, tick))

    return Stage('', sum(job.steps for job in jobs), run)


def fold_jobs(
    context: RunContext, *, copies: Optional[dict[str, Dataset]] = None
) -> list[FoldJob]:
    """Return the random-split and leave-one-subject-out jobs of each protocol and classifier.

    ``copies``: the mirrored copies' rows join the training rows (random splits: sequence rows
    only, the ones that pair a copy with its row).
    """
    config, rows, subjects = context.config, context.rows, context.subjects
    task_models = context.task_models_at(DECODER_WEIGHT) if subjects else None
    jobs = []
    for row_kind, classifier in product(rows, config.classifiers):
        if takes_series(classifier) and row_kind != 'sequence':
            continue
        mirrored = {'copies': copies[row_kind]} if copies else {}
        if row_kind != 'online' and (not copies or row_kind == 'sequence'):
            jobs += random_splits(
                rows[row_kind], row_kind, classifier, repeats=config.repeats, **mirrored
            )
        if subjects:
            jobs += leave_one_subject_out(
                rows[row_kind],
                row_kind,
                classifier=classifier,
                task_models=task_models if row_kind == 'sequence' else None,
                seed=context.fit_settings.seed,
                **mirrored,
            )
    return jobs


def sequence_nested_stage(context: RunContext) -> Stage:
    """Return the stage of sequence-wise candidates chosen inside the training subjects."""

    def run(tick: Tick, found: Findings) -> None:
        found.sequence_nested = nested_sequence(
            context.trials,
            SEQUENCE_GRID,
            task_models=context.task_models,
            settings=context.fit_settings,
            tick=tick,
        )

    return Stage('sequence nested', SEQUENCE_GRID.steps(context.subjects), run)


def decoding_stage(context: RunContext) -> Stage:
    """Return the stage of the online feature and task-decoding study, leave-one-subject-out."""
    choices = default_choices(context.specs['online'])

    def run(tick: Tick, found: Findings) -> None:
        found.decoding = run_study(
            context.trials,
            choices,
            classifier=context.config.model_classifier,
            settings=context.fit_settings,
            tasks={w: context.task_models_at(w) for w in STUDY_WEIGHTS},
            tick=tick,
        )

    return Stage('decoding', len(choices) * len(context.subjects), run)


def nested_stage(context: RunContext) -> Stage:
    """Return the stage of online settings chosen inside the training subjects (nested).

    Of the fits' held-out probabilities it keeps those the later stages publish from: each
    outer fold's chosen setting's (confirmed labels, segments) and a written model's.
    """
    subjects, model_held_out = context.subjects, context.model_holdout

    def run(tick: Tick, found: Findings) -> None:
        result = nested_loso(
            context.trials, context.grid, settings=context.fit_settings, tick=tick
        )
        kept = set().union(*(outer_fold_keys(fold, subjects) for fold in result.folds))
        if model_held_out is not None:
            base = model_setting(result, context.grid, subjects=subjects, held_out=model_held_out)
            trained_without = [without for without, _ in inner_folds(subjects, model_held_out)]
            kept |= published_keys(base, trained_without)
            found.model_base = base
        found.nested = result.keeping(kept)

    return Stage('nested', context.grid.steps(subjects), run)


def confirmed_stage(context: RunContext) -> Stage:
    """Return the stage of confirmed labels at each lag on the nested folds (and a model's)."""
    config, subjects = context.config, context.subjects
    # a written model confirms DEFAULT_LAG_S back, chosen here
    held_out = context.model_holdout
    model_lag = DEFAULT_LAG_S if held_out is not None else None
    steps = study_steps(len(subjects), config.confirmed_lags, model_lag)

    def run(tick: Tick, found: Findings) -> None:
        done = 0

        def counted(what: str) -> None:
            nonlocal done
            done += 1
            tick(what)

        found.confirmed = confirmed_study(
            context.trials,
            found.nested,
            grid=context.grid,
            lags=config.confirmed_lags,
            settings=context.fit_settings,
            model_base=found.model_base,
            model_held_out=held_out or frozenset(),
            model_lag=model_lag,
            tick=counted,
        )
        for _ in range(steps - done):  # the fits outer folds shared ran once
            tick('')

    return Stage('confirmed', steps, run)


def segments_stage(context: RunContext) -> Stage:
    """Return the stage of segment events, gate and failure prediction on the nested folds."""

    def run(tick: Tick, found: Findings) -> None:
        found.segments = run_segment_study(
            context.trials, found.nested, settings=context.fit_settings, tick=tick
        )

    return Stage('', len(context.subjects), run)


def alignment_stage(context: RunContext) -> Stage:
    """Return the stage of training labels aligned to the gripper against as annotated."""
    config = context.config
    scored = [c for c in config.classifiers if not takes_series(c)]
    classifiers = tuple(dict.fromkeys([*scored, config.model_classifier]))  # it is nested too
    given = markers_of(dict(context.recordings.vocabulary.gripper_ends))

    def run(tick: Tick, found: Findings) -> None:
        results, found.alignment = alignment_study(
            context.trials,
            spec=context.specs['online'],
            classifiers=classifiers,
            nested_classifier=config.model_classifier,
            settings=context.fit_settings,
            given=given,
            annotated=context.rows.get('online'),
            tick=tick,
        )
        found.folds.extend(results)

    return Stage('alignment', alignment_steps(len(context.subjects), len(classifiers)), run)


def transfer_stage(context: RunContext) -> Stage:
    """Return the transfer sweeps' stage: source trials with shares of the target's data.

    Every sweep's jobs run on the engine at once.
    """
    _, source = context.source
    sweeps = transfer_sweeps(context.config)
    groups = len({t.subject for t in context.trials})

    def run(tick: Tick, found: Findings) -> None:
        jobs = [
            job
            for row_kind, classifier, calibrations in sweeps
            for job in transfer_sweep(
                source,
                context.trials,
                row_kind=row_kind,
                classifier=classifier,
                spec=context.specs[row_kind],
                shares=TRANSFER_SHARES,
                seeds=TRANSFER_SEEDS,
                calibrations=calibrations,
                stride=context.fit_settings.stride,
            )
        ]
        found.folds.extend(run_folds(jobs, context.fit_settings, tick))

    return Stage('', len(sweeps) * groups * len(TRANSFER_SHARES) * len(TRANSFER_SEEDS), run)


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
