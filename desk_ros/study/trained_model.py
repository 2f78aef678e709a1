# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The online model a training run writes: its setting, estimators, figures and provenance.

With a nested run the model takes the setting chosen on its own training subjects; with the
segment study it carries the confidence gate and the outcome model; with the confirmed study,
how it confirms labels (and the lagged classifier when that source was chosen).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import datetime
from pathlib import Path
from typing import Optional

from sklearn.base import ClassifierMixin

from desk_ros.core.confirmed import ConfirmedSetting
from desk_ros.core.decoder import TaskModel, learn_task_model
from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.manifest import InputEnvelope, Manifest
from desk_ros.core.segments import OutcomeModel
from desk_ros.core.trial import REFERENCE_ARM, Trial
from desk_ros.study.choice import Setting
from desk_ros.study.classifiers import make_estimator, single_threaded
from desk_ros.study.config import FitSettings, TrainConfig
from desk_ros.study.context import RunContext
from desk_ros.study.dataset import build, fingerprint
from desk_ros.study.experiments import summarise
from desk_ros.study.findings import Findings
from desk_ros.study.grids import DECODER_WEIGHT, NESTED_GRID
from desk_ros.study.model_export import ModelParts, write_model
from desk_ros.study.segment_study import (
    fitted_outcome_model,
    model_gate,
    outcome_rows,
    segment_metrics,
)

__all__ = [
    'ModelChoice',
    'model_choice',
    'model_metrics',
    'model_provenance',
    'write_trained_model',
    'written_text',
]


@dataclass(frozen=True)
class ModelChoice:
    """What the written model is: its classifier, decoder settings and features."""

    classifier: str
    families: tuple[str, ...]
    weight: float
    blend: float
    duration_scale: float
    spec: FeatureSpec
    setting: Optional[Setting] = None  # nested selection's choice, when a nested run chose
    mirrored: bool = False  # trained with the mirrored copies of its trials as well


def _trial_models(
    trials: list[Trial], choice: ModelChoice, *, recalibrate: bool
) -> tuple[FeatureSpec, TaskModel, InputEnvelope]:
    """Return what the model learns from ``trials`` besides its classifiers.

    That is its features (calibrated on ``trials`` when ``recalibrate``, else as chosen), the
    task decoder's model at the decoder setting ``choice`` names, and the input envelope.
    """
    spec = replace(choice.spec, **domain_calibration(trials)) if recalibrate else choice.spec
    task_model = learn_task_model(
        trials,
        weight=choice.weight,
        blend=choice.blend,
        duration_scale=choice.duration_scale,
    )
    return spec, task_model, input_envelope(trials, spec)


def write_trained_model(context: RunContext, found: Findings) -> str:
    """Write the run's online model (``config.model``); return the report's line on it.

    The model trains on the run's online rows where its setting is theirs, else on rows of its
    own; its card quotes the run's held-out figures, labelled as the data are (synthetic or not).
    """
    config, trials, label, settings = (
        context.config,
        context.trials,
        context.label,
        context.fit_settings,
    )
    holdout = context.model_holdout or frozenset()
    choice = model_choice(context, found)
    gate, outcome = _segment_models(trials, found, choice=choice, holdout=holdout)
    if holdout:
        trials = [t for t in trials if t.subject not in holdout]
    spec, task_model, envelope = _trial_models(trials, choice, recalibrate=bool(holdout))
    online = context.rows.get('online')
    if online is None or choice.setting is not None or holdout or choice.mirrored:
        online = build(trials, 'online', spec, stride=settings.stride, mirror=choice.mirrored)
    model = single_threaded(
        make_estimator(choice.families, settings.seed).fit(online.features, online.labels)
    )
    confirmed = found.confirmed.model_setting if found.confirmed is not None else None
    lagged = _lagged_classifier(settings, trials, spec=spec, choice=choice, confirmed=confirmed)
    parts = ModelParts(
        estimator=model,
        classifier=choice.classifier,
        spec=spec,
        reference_arm=REFERENCE_ARM,
        task_model=task_model,
        envelope=envelope,
        metrics=model_metrics(found, choice, spec=spec, confirmed=confirmed, label=label),
        provenance=model_provenance(
            config, trials, holdout=holdout, rows=len(online), label=label
        ),
        classes=context.recordings.vocabulary.classes,
        class_names=dict(context.recordings.vocabulary.names),
        inputs=context.recordings.inputs,
        gate_thresholds=gate,
        outcome_model=outcome,
        confirmed=confirmed,
        lagged=lagged,
    )
    written = write_model(config.model, parts, check_rows=online.features, measure_memory=True)
    return written_text(config.model, written.manifest, rows=len(online), holdout=holdout)


def _segment_models(
    trials: list[Trial], found: Findings, *, choice: ModelChoice, holdout: frozenset
) -> tuple[Optional[tuple[float, ...]], Optional[OutcomeModel]]:
    """Return the model's confidence-gate thresholds and outcome model, or None and None.

    Both are learned without the ``holdout`` subjects, and only beside a segment study.
    """
    if found.segments is None:
        return None, None
    kept = sorted({t.subject for t in trials} - holdout)
    gate = model_gate(
        trials, found.nested, setting=choice.setting, subjects=kept, held_out=holdout
    )
    outcome = fitted_outcome_model(outcome_rows([t for t in trials if t.subject not in holdout]))
    return tuple(gate), outcome


def model_choice(context: RunContext, found: Findings) -> ModelChoice:
    """Return the setting chosen on the model's own subjects (the options' without nested)."""
    config, spec, chosen = context.config, context.specs['online'], found.model_base
    if chosen is None:
        classifier = config.model_classifier
        mirrored = config.mirror == 'on'
        return ModelChoice(
            classifier, (classifier,), DECODER_WEIGHT, 1.0, 1.0, spec, mirrored=mirrored
        )
    return ModelChoice(
        chosen.family,
        tuple(m.family for m in chosen.members),
        chosen.weight,
        chosen.blend,
        chosen.duration_scale,
        replace(spec, **NESTED_GRID.features[chosen.features]),
        chosen,
        chosen.mirrored,
    )


def _lagged_classifier(
    settings: FitSettings,
    trials: list[Trial],
    *,
    spec: FeatureSpec,
    choice: ModelChoice,
    confirmed: Optional[ConfirmedSetting],
) -> Optional[ClassifierMixin]:
    """Return the classifier of the label ``lag`` back when the confirmed setting uses it."""
    if confirmed is None or confirmed.source != 'lagged':
        return None
    rows = build(
        trials, 'online', spec, stride=settings.stride, lag=confirmed.lag_s, mirror=choice.mirrored
    )
    model = make_estimator(choice.families, settings.seed, lagged=True)
    return single_threaded(model.fit(rows.features, rows.labels))


def model_metrics(
    found: Findings,
    choice: ModelChoice,
    *,
    spec: FeatureSpec,
    confirmed: Optional[ConfirmedSetting],
    label: str,
) -> dict[str, str]:
    """Return the held-out figures the model card quotes, from the run's experiments."""
    table = summarise(
        [
            r
            for r in found.folds
            if r.row_kind == 'online' and r.classifier == choice.classifier and r.scheme == 'loso'
        ]
    )
    metrics = {
        f'online {scheme} accuracy': (
            f'{100 * v["pooled"]:.1f} % (pooled over held-out rows, {label})'
        )
        for (_, _, scheme), v in table.items()
    }
    for study in found.decoding:
        if study.choice == spec.name and study.weight in (None, DECODER_WEIGHT):
            t = study.totals
            metrics[f'online loso, every frame, {study.decoding}'] = (
                f'frame accuracy {t["frame_accuracy"]:.1f} %, edit score {t["edit_score"]:.1f}, '
                f'F1@10/25/50 {t["f1@10"]:.1f}/{t["f1@25"]:.1f}/{t["f1@50"]:.1f} ({label})'
            )
    if found.nested is not None:
        decoded, raw = found.nested.pooled(), found.nested.pooled('raw')
        metrics['online nested loso, every frame'] = (
            f'frame accuracy {decoded.accuracy:.1f} % (classifier alone {raw.accuracy:.1f} %), '
            f'edit score {decoded.edit:.1f}; every setting chosen inside the training subjects '
            f'({label})'
        )
        metrics['setting'] = (
            f'{choice.setting.name} (leave-one-subject-out on its training subjects)'
        )
    if confirmed is not None:
        decoded = found.confirmed.pooled(confirmed.lag_s)
        metrics[f'confirmed labels {confirmed.lag_s:g} s back, nested loso'] = (
            f'frame accuracy {decoded.accuracy:.1f} %, edit score {decoded.edit:.1f}, '
            f'F1@50 {decoded.f1:.1f}, end-event delay {decoded.delay:.2f} s (median; {label})'
        )
        metrics['confirmed setting'] = (
            f'{confirmed.describe()} (leave-one-subject-out on its training subjects)'
        )
    if found.segments is not None:
        metrics |= segment_metrics(found.segments, label)
    return metrics


def model_provenance(
    config: TrainConfig, trials: list[Trial], *, holdout: frozenset, rows: int, label: str
) -> dict[str, str]:
    """Return where the model's data came from and how it was trained (``trials``: its own)."""
    return {
        'data_source': (
            f'{config.data} ({label}; {len(trials)} trials'
            + (f'; subjects {", ".join(sorted(holdout))} held out' if holdout else '')
            + f') {config.data_note}'
        ).strip(),
        'data_fingerprint': fingerprint(trials),
        'training_rows': f'{rows} online rows '
        f'(every {config.stride}. reference-arm sample), seed {config.seed}',
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'command': config.provenance(),
    }


def written_text(path: Path, manifest: Manifest, *, rows: int, holdout: frozenset) -> str:
    """Return the report's line on the model written at ``path``: its rows, files and sizes."""
    graph = manifest.graph
    lagged = manifest.confirmed.graph if manifest.confirmed is not None else None
    lagged_text = (
        f'; lagged classifier `{lagged.file}`, {lagged.stored_bytes / 1e6:.1f} MB'
        if lagged is not None
        else ''
    )
    trained = (
        f'{rows} online rows, {", ".join(sorted(holdout))} held out'
        if holdout
        else f'all {rows} online rows'
    )
    return (
        f'`{path}` (trained on {trained}; ONNX graph `{graph.file}`, '
        f'{graph.stored_bytes / 1e6:.1f} MB{lagged_text}), '
        f'card `{path.with_suffix(".md")}`'
    )
