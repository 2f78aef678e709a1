# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What every stage of a training run shares, built once: the settings, the data and its rows.

:func:`run_context` reads a run's data as its :class:`~desk_ros.study.config.TrainConfig`
says, groups the folds, keeps the protocols the trials can score, and builds the feature specs,
the rows of each row kind (and of the mirrored copies), the transfer sweep's source domain and
the nested grid. The stages, the written model and the report take the frozen
:class:`RunContext` instead of each part handed on by hand.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable, Optional

from desk_ros.core.decoder import TaskModel, held_out_task_models
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.manifest import ROW_KINDS
from desk_ros.core.trial import Trial
from desk_ros.errors import DeskError
from desk_ros.io import synthetic
from desk_ros.io.errors import output_folder
from desk_ros.io.readers import FORMATS
from desk_ros.io.sources import Recordings, read_training_data
from desk_ros.io.synthetic import is_synthetic
from desk_ros.study.choice import Grid, check_model_holdout
from desk_ros.study.config import FitSettings, TrainConfig, TrainProtocol
from desk_ros.study.dataset import Dataset, build, build_mirrored
from desk_ros.study.errors import StudyError
from desk_ros.study.folds import Folds, fold_groups
from desk_ros.study.grids import DEFAULT_SEQUENCE, nested_grid
from desk_ros.study.names import DEFAULT_ONLINE, takes_series

__all__ = [
    'RunContext',
    'run_context',
]


@dataclass(frozen=True)
class RunContext:
    """One training run's settings and data, as every stage, the model and the report see them."""

    config: TrainConfig  # as run: the data folder resolved, the protocols the trials can score
    recordings: Recordings  # what was read: robot, vocabulary, inputs, load report
    folds: Folds  # the annotated trials as the folds group them
    specs: dict[str, FeatureSpec]  # of each row kind, calibrated on every trial
    task_models: dict[str, TaskModel]  # each subject's, learned without it (none: one subject)
    rows: dict[str, Dataset]  # of each row kind a protocol of the run scores
    copies: dict[str, Dataset]  # the mirrored copies' rows (none with --mirror off)
    source: Optional[tuple[Path, list[Trial]]]  # the transfer sweep's folder and trials
    grid: Grid  # what nested selection chooses among
    label: str  # 'SYNTHETIC data' or 'real data'
    limits: str  # what the trials could not score, and why ('' if nothing)
    model_holdout: Optional[frozenset]  # the subjects a written model leaves out (None: no model)

    @property
    def trials(self) -> list[Trial]:
        """The annotated trials, grouped as the folds hold them out."""
        return self.folds.trials

    @property
    def fit_settings(self) -> FitSettings:
        """How every fit of the run is made."""
        return self.config.fit_settings

    def task_models_at(self, weight: float) -> dict[str, TaskModel]:
        """Return each subject's held-out task model with ``weight`` on the classifier."""
        return {s: replace(m, weight=float(weight)) for s, m in self.task_models.items()}

    @property
    def subjects(self) -> list[str]:
        """The leave-one-subject-out folds' subjects (none when there is one)."""
        return self.folds.subjects


def run_context(config: TrainConfig, *, tell: Callable[[str], None]) -> RunContext:
    """Read ``config``'s data and build what the run's stages share; ``tell`` what was left out.

    Where the report and the model go is checked first: a file in their way is refused before
    any work; the subjects the model leaves out, before any rows are built. Without
    ``config.data`` the run writes seeded synthetic YuMi recordings under ``config.out``.
    """
    if config.model is not None:
        output_folder(config.model.parent)
    output_folder(config.out)
    data = config.data or _synthetic(config, 'yumi', 'yumi', seed=config.seed)
    loaded = read_training_data(data, **_reading(config))
    recordings, trials = _annotated(loaded, data, tell)
    folds = fold_groups(trials, config.folds)
    if folds.note:
        tell(folds.note)
    protocols, limits = _runnable_protocols(config.protocols, folds.trials)
    limits = _with_series_note(limits, config.classifiers, protocols)
    if limits:
        tell(limits)
    config = replace(config, data=data, protocols=tuple(protocols))
    holdout = None if config.model is None else _model_holdout(config, folds.trials)
    specs = _feature_specs(config, domain_calibration(folds.trials))
    task_models = held_out_task_models(folds.trials) if folds.subjects else {}
    rows = {
        p: build(folds.trials, p, specs[p], **_row_work(config))
        for p in ROW_KINDS
        if p in config.protocols
    }
    return RunContext(
        config=config,
        recordings=recordings,
        folds=folds,
        specs=specs,
        task_models=task_models,
        rows=rows,
        copies=_mirrored_rows(config, folds.trials, rows=rows, specs=specs),
        grid=nested_grid(config),
        source=_source_domain(config, recordings, tell),
        label='SYNTHETIC data' if is_synthetic(data) else 'real data',
        limits=limits,
        model_holdout=holdout,
    )


def _model_holdout(config: TrainConfig, trials: list[Trial]) -> frozenset:
    """Return the subjects the written model leaves out, each of whom must have trials.

    Where nested selection chooses the model's setting, it can leave out one subject at most.
    """
    holdout = frozenset(config.model_holdout)
    unknown = holdout - {t.subject for t in trials}
    if unknown:
        raise DeskError(
            f'--model-holdout: no trials of {", ".join(sorted(unknown))} in {config.data}'
        )
    if 'nested' in config.protocols:
        try:
            check_model_holdout(holdout)
        except StudyError as error:
            raise DeskError(f'--model-holdout: {error}') from error
    return holdout


def _mirrored_rows(
    config: TrainConfig,
    trials: list[Trial],
    *,
    rows: dict[str, Dataset],
    specs: dict[str, FeatureSpec],
) -> dict[str, Dataset]:
    """Return each row kind's rows of the mirrored copies (none with ``--mirror off``)."""
    if config.mirror == 'off':
        return {}
    return {p: build_mirrored(trials, p, specs[p], **_row_work(config)) for p in rows}


def _row_work(config: TrainConfig) -> dict[str, object]:
    """How the run's rows are built: every ``stride``-th frame, ``jobs`` trials at a time."""
    return {'stride': config.stride, 'jobs': config.jobs, 'backend': config.backend}


def _annotated(
    loaded: Recordings, data: Path, tell: Callable[[str], None], *, role: str = ''
) -> tuple[Recordings, list[Trial]]:
    """Return what was read at ``data`` and its annotated trials (some); tell what it noticed.

    ``role`` leads each note, as ``'transfer source: '`` does the source domain's.
    """
    for note in loaded.skipped:
        tell(f'skipped {role}{note}')
    for note in loaded.warnings:
        tell(f'warning: {role}{note}')
    trials = [t for t in loaded.trials if t.segments]
    if not trials:
        raise DeskError(f'{data}: no annotated trials')
    return loaded, trials


def _with_series_note(limits: str, classifiers: tuple[str, ...], protocols: list[str]) -> str:
    """Add to ``limits`` that series classifiers are scored sequence-wise only, when asked more."""
    series = [c for c in classifiers if takes_series(c)]
    elsewhere = [p for p in ('frame', 'online') if p in protocols]
    if not (series and elsewhere):
        return limits
    note = (
        f'{", ".join(series)} scored sequence-wise only, not '
        f'{" or ".join(elsewhere)} (it classifies raw series, not FFT coefficients; '
        'nested selection scores it online with --nested-families)'
    )
    return f'{limits}; {note}' if limits else note


def _source_domain(
    config: TrainConfig, loaded: Recordings, tell: Callable[[str], None]
) -> Optional[tuple[Path, list[Trial]]]:
    """Return the transfer sweep's source folder and annotated trials (None: no sweep).

    The source is ``config.sim`` (DESK files of any robot, or bags read as the target's are),
    else synthetic recordings of the target robot's simulator where the readers know one
    (``taurus`` -> ``taurus_sim``), else of the target robot. What its reading skipped or
    noticed is told as the target's is.
    """
    if 'transfer' not in config.protocols:
        return None
    simulator = f'{loaded.robot}_sim' if f'{loaded.robot}_sim' in FORMATS else loaded.robot
    folder = config.sim or _synthetic(
        config, f'{simulator}_synthetic', simulator, seed=config.seed + 1
    )
    # DESK files say their own robot; bags are read on the target's mapping
    sim = read_training_data(folder, **_reading(config), detect=loaded.inputs is None)
    if sim.vocabulary.classes != loaded.vocabulary.classes:
        raise DeskError(
            f'{folder}: annotated with {", ".join(sim.vocabulary.classes)}, the target '
            f'domain with {", ".join(loaded.vocabulary.classes)}'
        )
    _, trials = _annotated(sim, folder, tell, role='transfer source: ')
    return folder, trials


def _reading(config: TrainConfig) -> dict[str, object]:
    """How the run's recordings are read: its robot, bag mapping and workers."""
    return {
        'robot': config.robot,
        'topics': dict(config.topics),
        'gripper_range': config.gripper_range,
        'vocabulary': config.vocabulary,
        'jobs': config.jobs,
        'backend': config.backend,
    }


def _feature_specs(
    config: TrainConfig, calibration: dict[str, tuple[float, ...]]
) -> dict[str, FeatureSpec]:
    """Features of the sequence, frame and online rows (the online windows from ``config``)."""
    online = {
        **DEFAULT_ONLINE,
        'window_seconds': config.window,
        'extra_windows': config.extra_windows,
    }
    return {
        'sequence': FeatureSpec(**DEFAULT_SEQUENCE, **calibration),
        'frame': FeatureSpec('raw', frames=1, **calibration),
        'online': FeatureSpec(**online, **calibration),
    }


def _synthetic(config: TrainConfig, name: str, robot: str, *, seed: int) -> Path:
    """Return the run's seeded synthetic recordings of ``robot``, ``--out``'s data/``name``."""
    return synthetic.generated_folder(
        config.out / 'data' / name,
        robot,
        subjects=config.synthetic_subjects,
        trials=config.synthetic_trials,
        seed=seed,
    )


def _runnable_protocols(
    protocols: tuple[TrainProtocol, ...], trials: list[Trial]
) -> tuple[list[TrainProtocol], str]:
    """Return the protocols these trials can score, and what was left out and why ('' if nothing).

    Leave-one-subject-out (``online``, ``decoding``, ``alignment``) needs two subjects,
    ``nested`` three; random splits (``sequence``, ``frame``) and the sim-to-real sweep need two
    trials. A model can be written from any one trial.
    """
    subjects = sorted({t.subject for t in trials})
    dropped = {}
    if len(subjects) < 2:
        dropped.update(
            dict.fromkeys(
                ('online', 'decoding', 'alignment'), 'two subjects (leave-one-subject-out)'
            )
        )
    if len(subjects) < 3:
        dropped['nested'] = 'three subjects (leave-one-subject-out inside leave-one-subject-out)'
        dropped['sequence-nested'] = dropped['nested']
    if 'nested' in dropped or 'nested' not in protocols:
        dropped['segments'] = 'the nested protocol in the same run (it scores its outer folds)'
        dropped['confirmed'] = dropped['segments']
    if len(trials) < 2:
        dropped.update(
            dict.fromkeys(('sequence', 'frame', 'transfer'), 'two trials (held-out splits)')
        )
    left_out = [p for p in protocols if p in dropped]
    if not left_out:
        return list(protocols), ''
    what = '; '.join(f'{p} needs {dropped[p]}' for p in left_out)
    scope = (
        f'{len(trials)} annotated trial{"s" if len(trials) != 1 else ""} of '
        f'{len(subjects)} subject{"s" if len(subjects) != 1 else ""}'
    )
    extra = (
        ' (sequence and frame are scored on random splits only)'
        if len(subjects) < 2 <= len(trials)
        else ''
    )
    return [p for p in protocols if p not in dropped], f'{scope}: not run: {what}{extra}'
