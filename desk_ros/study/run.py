# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""One training run: read the data, run the stages it asks for, write the report and the model.

What the ``train`` command does once it has built its
:class:`~desk_ros.study.config.TrainConfig`; callable from Python the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import os
from pathlib import Path
import platform
import sys
import time
from typing import Callable, Optional

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.manifest import ROW_KINDS
from desk_ros.core.trial import REFERENCE_ARM, Trial
from desk_ros.errors import DeskError
from desk_ros.io import synthetic
from desk_ros.io.errors import output_folder
from desk_ros.io.progress import Progress, progress_callback
from desk_ros.io.readers import FORMATS
from desk_ros.io.sources import (
    Recordings,
    input_mapping,
    is_bag_folder,
    load_data,
    read_vocabulary,
)
from desk_ros.io.synthetic import is_synthetic
from desk_ros.study.classifiers import MAX_TRAIN_ROWS, takes_series
from desk_ros.study.config import TrainConfig, TrainProtocol
from desk_ros.study.dataset import Dataset, build, build_mirrored, fingerprint
from desk_ros.study.folds import Folds, fold_groups
from desk_ros.study.grids import DECODER_WEIGHT, DEFAULT_SEQUENCE, TRANSFER_SEEDS, nested_grid
from desk_ros.study.names import DEFAULT_ONLINE
from desk_ros.study.report import ReportContext, write_report
from desk_ros.study.stages import Experiments, plan
from desk_ros.study.trained_model import write_trained_model

__all__ = [
    'TrainResult',
    'feature_specs',
    'mirrored_rows',
    'read_data',
    'runnable_protocols',
    'simulated_domain',
    'synthetic_folder',
    'train',
    'transfer_note',
]


@dataclass
class TrainResult:
    """What a training run produced."""

    report: Path
    model: Optional[Path]
    config: TrainConfig  # as run: the data folder resolved, the protocols that could run
    experiments: Experiments


def _told(note: str) -> None:
    print(f'train: {note}', file=sys.stderr)


def train(config: TrainConfig, *, tell: Callable[[str], None] = _told) -> TrainResult:
    """Run the experiments ``config`` asks for, write their report (and the model); return them.

    Where the report and the model go is checked first: a file in their way is refused before
    any work. ``tell`` says what the run skipped or could not do (default: ``train: ...`` on
    standard error; a command that runs training names itself).
    """
    started = time.monotonic()
    if config.model is not None:
        output_folder(config.model.parent)
    output_folder(config.out)
    data = config.data or synthetic_folder(
        config.out / 'data' / 'yumi',
        'yumi',
        subjects=config.synthetic_subjects,
        trials=config.synthetic_trials,
        seed=config.seed,
    )
    loaded, trials = _annotated(config, data, tell)
    folds = fold_groups(trials, config.folds)
    trials = folds.trials
    if folds.note:
        tell(folds.note)
    protocols, limits = runnable_protocols(config.protocols, trials)
    limits = _with_series_note(limits, config.classifiers, protocols)
    if limits:
        tell(limits)
    config = replace(config, data=data, protocols=tuple(protocols))
    label = 'SYNTHETIC data' if is_synthetic(data) else 'real data'
    specs = feature_specs(config, domain_calibration(trials))
    rows = {
        p: build(trials, p, specs[p], stride=config.stride)
        for p in ROW_KINDS
        if p in config.protocols
    }
    copies = mirrored_rows(config, trials, rows=rows, specs=specs)
    sim_folder, sim_trials = simulated_domain(config, loaded)
    stages = plan(config, trials, rows=rows, specs=specs, sim_trials=sim_trials, copies=copies)
    progress = Progress(sum(stage.steps for stage in stages), 'experiments')
    found = Experiments()
    for stage in stages:
        stage.run(lambda what: progress.step(what, stage=stage.name), found)
    model_text = ''
    if config.model is not None:
        model_text = write_trained_model(
            config,
            trials,
            online=rows.get('online'),
            spec=specs['online'],
            found=found,
            label=label,
            data=loaded,
        )
    context = _report_context(
        config,
        loaded,
        label=label,
        trials=trials,
        found=found,
        specs=specs,
        limits=limits,
        simulated=(sim_folder, sim_trials),
        model_text=model_text,
        seconds=time.monotonic() - started,
        folds=folds,
    )
    return TrainResult(write_report(config.out, found.folds, context), config.model, config, found)


def mirrored_rows(
    config: TrainConfig,
    trials: list[Trial],
    *,
    rows: dict[str, Dataset],
    specs: dict[str, FeatureSpec],
) -> dict[str, Dataset]:
    """Return each row kind's rows of the mirrored copies (none with ``--mirror off``)."""
    if config.mirror == 'off':
        return {}
    return {p: build_mirrored(trials, p, specs[p], stride=config.stride) for p in rows}


def _annotated(
    config: TrainConfig, data: Path, tell: Callable[[str], None]
) -> tuple[Recordings, list[Trial]]:
    """Read ``data`` (saying what was skipped); return it and its annotated trials (some)."""
    loaded = read_data(config, data)
    for note in loaded.skipped:
        tell(f'skipped {note}')
    trials = [t for t in loaded.trials if t.segments]
    if not trials:
        raise DeskError(f'{data}: no annotated trials')
    return loaded, trials


def _report_context(
    config: TrainConfig,
    loaded: Recordings,
    *,
    label: str,
    trials: list[Trial],
    found: Experiments,
    specs: dict[str, FeatureSpec],
    limits: str,
    simulated: tuple[Optional[Path], Optional[list[Trial]]],
    model_text: str,
    seconds: float,
    folds: Folds,
) -> ReportContext:
    """Return what the report says besides the experiments' folds (``label``: the data's)."""
    data = config.data
    sim_folder, sim_trials = simulated
    return ReportContext(
        label=label,
        data=str(data),
        robot=loaded.robot,
        classes=loaded.vocabulary.classes,
        trials=len(trials),
        segments=sum(len(t.segments) for t in trials),
        fingerprint=fingerprint(trials),
        command=config.provenance(),
        seconds=seconds,
        machine=f'{platform.machine()}, {platform.python_version()}, {os.cpu_count()} cores',
        load_report=loaded.report.summary() + (f'\n\n{limits}' if limits else ''),
        specs={k: v.to_dict() for k, v in specs.items()},
        notes=f'Frame-level rows use every {config.stride}. reference-arm ({REFERENCE_ARM}) '
        f'sample; SVM trains on at most {MAX_TRAIN_ROWS["svm"]} random rows.',
        transfer_title=f'{sim_folder.name if sim_folder else "source"} -> {loaded.robot}, {label}',
        transfer_note=(
            transfer_note(config, sim_folder=sim_folder, sim_trials=sim_trials, label=label)
            if sim_trials is not None
            else ''
        ),
        model=model_text,
        decoding=found.decoding,
        decoder_weight=DECODER_WEIGHT,
        nested=found.nested,
        nested_grid=nested_grid(config),
        segment_study=found.segments,
        sequence_nested=found.sequence_nested,
        confirmed=found.confirmed,
        held_out=folds.held_out,
        folds_note=folds.note,
        derived_labels=sorted({t.derived_labels for t in trials if t.derived_labels}),
    )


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


def simulated_domain(
    config: TrainConfig, loaded: Recordings
) -> tuple[Optional[Path], Optional[list[Trial]]]:
    """Return the transfer sweep's source folder and annotated trials (or None, None).

    The source is ``config.sim`` (DESK files of any robot, or bags read as the target's are),
    else synthetic recordings of the target robot's simulator where the readers know one
    (``taurus`` -> ``taurus_sim``), else of the target robot.
    """
    if 'transfer' not in config.protocols:
        return None, None
    simulator = f'{loaded.robot}_sim' if f'{loaded.robot}_sim' in FORMATS else loaded.robot
    folder = config.sim or synthetic_folder(
        config.out / 'data' / f'{simulator}_synthetic',
        simulator,
        subjects=config.synthetic_subjects,
        trials=config.synthetic_trials,
        seed=config.seed + 1,
    )
    # DESK files say their own robot; bags are read on the target's mapping
    sim = read_data(config, folder, detect=loaded.inputs is None)
    if sim.vocabulary.classes != loaded.vocabulary.classes:
        raise DeskError(
            f'{folder}: annotated with {", ".join(sim.vocabulary.classes)}, the target '
            f'domain with {", ".join(loaded.vocabulary.classes)}'
        )
    return folder, [t for t in sim.trials if t.segments]


def read_data(config: TrainConfig, folder: Path, *, detect: bool = False) -> Recordings:
    """Read the DESK files or bags at ``folder`` as ``config`` maps them.

    ``detect``: DESK files say their robot by their names (``config.robot`` is the target's).
    """
    bags_options = config.topics or config.gripper_range or config.vocabulary
    robot = None if detect and not is_bag_folder(folder) else config.robot
    mapping = (
        input_mapping(robot, topics=dict(config.topics), gripper_range=config.gripper_range)
        if bags_options
        else None
    )
    vocabulary = read_vocabulary(config.vocabulary) if config.vocabulary else None
    return load_data(
        folder,
        robot,
        mapping=mapping,
        vocabulary=vocabulary,
        progress=progress_callback(f'reading {folder}'),
    )


def feature_specs(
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


def synthetic_folder(folder: Path, robot: str, *, subjects: int, trials: int, seed: int) -> Path:
    """Write a seeded synthetic recording set unless it is already there."""
    if not is_synthetic(folder):
        synthetic.generate(folder, robot, subjects=subjects, trials=trials, seed=seed)
    return folder


def runnable_protocols(
    protocols: tuple[TrainProtocol, ...], trials: list[Trial]
) -> tuple[list[TrainProtocol], str]:
    """Return the protocols these trials can score, and what was left out and why ('' if nothing).

    Leave-one-subject-out (``online``, ``decoding``) needs two subjects, ``nested`` three;
    random splits (``sequence``, ``frame``) and the sim-to-real sweep need two trials. A model
    can be written from any one trial.
    """
    subjects = sorted({t.subject for t in trials})
    dropped = {}
    if len(subjects) < 2:
        dropped.update(
            dict.fromkeys(('online', 'decoding'), 'two subjects (leave-one-subject-out)')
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


def transfer_note(
    config: TrainConfig, *, sim_folder: Path, sim_trials: list[Trial], label: str
) -> str:
    """Return the report's paragraph on the transfer sweep: what trained, what was tested."""
    return (
        'Sequence-wise for every classifier'
        + (
            f', online frame-wise for {config.model_classifier}'
            if 'online' in config.protocols
            else ''
        )
        + f'. Source domain: `{sim_folder}` '
        f'({"SYNTHETIC" if is_synthetic(sim_folder) else "as given"}, {len(sim_trials)} '
        f'trials, {sum(len(t.segments) for t in sim_trials)} segments). Target domain: '
        f'`{config.data}` ({label}). Each target group (a subject, or a trial with one '
        'operator) is held out in turn and scored; the column is the share of the other target '
        "trials' annotated seconds that trains (whole segments, in an order drawn by each of "
        f'{len(TRANSFER_SEEDS)} seeds) beside every source trial; cells are the mean ± '
        'standard deviation over the seeds of the accuracy pooled over the held-out groups. '
        "`transfer`: each domain's features use their own calibration (angle centres, position "
        "centre and scale: unsupervised statistics of that domain's kinematics; the target's "
        'from its training pool, never the held-out trials); `transfer, shared calibration`: '
        "the source trials use the target's, for comparison; `target only`: the shared target "
        'data alone, no source (from the first share above 0; a fold is left out where the '
        'shared rows are too few for the classifier to train on).'
    )
