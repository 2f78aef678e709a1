# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""One training run: build its context, run the stages it asks for, write the report and model.

What the ``train`` command does once it has built its
:class:`~desk_ros.study.config.TrainConfig`; callable from Python the same way.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import platform
import sys
import time
from typing import Callable, Optional

from desk_ros.core.trial import REFERENCE_ARM, Trial
from desk_ros.io.progress import Progress
from desk_ros.io.synthetic import is_synthetic
from desk_ros.study.classifiers import capped_fits
from desk_ros.study.config import TrainConfig
from desk_ros.study.context import RunContext, run_context
from desk_ros.study.dataset import fingerprint
from desk_ros.study.findings import Findings
from desk_ros.study.grids import DECODER_WEIGHT, TRANSFER_SEEDS
from desk_ros.study.report import ReportContext, write_report
from desk_ros.study.stages import plan
from desk_ros.study.trained_model import write_trained_model

__all__ = ['TrainResult', 'train']


@dataclass
class TrainResult:
    """What a training run produced."""

    report: Path
    model: Optional[Path]
    config: TrainConfig  # as run: the data folder resolved, the protocols that could run
    findings: Findings


def _told(note: str) -> None:
    print(f'train: {note}', file=sys.stderr)


def train(config: TrainConfig, *, tell: Callable[[str], None] = _told) -> TrainResult:
    """Run the experiments ``config`` asks for, write their report (and the model); return them.

    Where the report and the model go, and the subjects the model leaves out, are checked
    first (:func:`~desk_ros.study.context.run_context`). ``tell`` says what the run skipped or
    could not do (default: ``train: ...`` on standard error; a command that runs training names
    itself).
    """
    started = time.monotonic()
    context = run_context(config, tell=tell)
    stages = plan(context)
    progress = Progress(sum(stage.steps for stage in stages), 'experiments')
    found = Findings()
    for stage in stages:
        stage.run(lambda what: progress.step(what, stage=stage.name), found)
    model_text = '' if config.model is None else write_trained_model(context, found)
    report = _report_context(context, found, model_text, seconds=time.monotonic() - started)
    return TrainResult(
        write_report(config.out, found.folds, report), config.model, context.config, found
    )


def _report_context(
    context: RunContext, found: Findings, model_text: str, *, seconds: float
) -> ReportContext:
    """Return what the report says besides the experiments' folds."""
    config, loaded, trials, label = (
        context.config,
        context.recordings,
        context.trials,
        context.label,
    )
    sim_folder, sim_trials = context.source or (None, None)
    return ReportContext(
        label=label,
        data=str(config.data),
        robot=loaded.robot,
        classes=loaded.vocabulary.classes,
        trials=len(trials),
        segments=sum(len(t.segments) for t in trials),
        fingerprint=fingerprint(trials),
        command=config.provenance(),
        seconds=seconds,
        machine=f'{platform.machine()}, {platform.python_version()}, {os.cpu_count()} cores',
        load_report=loaded.report.summary() + (f'\n\n{context.limits}' if context.limits else ''),
        specs={k: v.to_dict() for k, v in context.specs.items()},
        notes=f'Frame-level rows use every {config.stride}. reference-arm ({REFERENCE_ARM}) '
        f'sample; {capped_fits()}.',
        transfer_title=f'{sim_folder.name if sim_folder else "source"} -> {loaded.robot}, {label}',
        transfer_note=(
            _transfer_note(config, sim_folder=sim_folder, sim_trials=sim_trials, label=label)
            if sim_trials is not None
            else ''
        ),
        model=model_text,
        decoding=found.decoding,
        decoder_weight=DECODER_WEIGHT,
        nested=found.nested,
        nested_grid=context.grid,
        segment_study=found.segments,
        sequence_nested=found.sequence_nested,
        confirmed=found.confirmed,
        held_out=context.folds.held_out,
        folds_note=context.folds.note,
        derived_labels=sorted({t.derived_labels for t in trials if t.derived_labels}),
        alignment=found.alignment,
    )


def _transfer_note(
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
