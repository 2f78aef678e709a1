# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The model card: a model's manifest as a page a person reads, written beside the model."""

from __future__ import annotations

from desk_ros.core.manifest import SCHEMA, SCHEMA_VERSION, Manifest
from desk_ros.core.spacing import RECENT_STEPS, TRAINING_QUANTILE

__all__ = ['model_card']


def model_card(manifest: Manifest, name: str) -> str:
    """Return the human-readable description of a model, generated from its manifest.

    The manifest is the one source of truth; the card is derived from it.
    """
    sections = (
        _features,
        _classes,
        _inputs,
        _task_model,
        _confirmed,
        _segment_events,
        _envelope,
        _metrics,
        _versions,
    )
    lines = _heading(manifest, name)
    for section in sections:
        lines += section(manifest)
    return '\n'.join(lines) + '\n'


def _heading(m: Manifest, name: str) -> list[str]:
    g, p = m.graph, m.provenance
    return [
        f'# Model card: {name}',
        '',
        f'Generated from `{name}` (schema `{SCHEMA}` {SCHEMA_VERSION}); edit nothing here.',
        '',
        f'- classifier: `{m.classifier}`',
        f'- protocol: `{m.row_kind}`',
        *(f'- {key.replace("_", " ")}: {value}' for key, value in p.items() if key != 'command'),
        f'- reproduce with: `{p["command"]}`'
        if p.get('command')
        else '- reproduce with: (not recorded)',
        f'- reference arm (classification trigger): {m.reference_arm}',
        f'- graph: `{g.file}` ({g.stored_bytes / 1e6:.1f} MB stored, {g.onnx_bytes / 1e6:.1f} MB '
        f'ONNX, sha256 `{g.sha256[:16]}`), run by onnxruntime on one thread',
    ]


def _features(m: Manifest) -> list[str]:
    lines = ['', '## Features', '']
    lines += [f'- {key}: `{value}`' for key, value in m.spec.to_dict().items()]
    return lines + [f'- channels: {", ".join(m.channels)}']


def _classes(m: Manifest) -> list[str]:
    return ['', '## Classes', ''] + [
        f'{i}. {c}' + (f' ({m.class_names[c]})' if c in m.class_names else '')
        for i, c in enumerate(m.classes)
    ]


def _inputs(m: Manifest) -> list[str]:
    lines = ['', '## Inputs', '']
    if m.inputs is None:
        return lines + [
            "- the node's own topics (desk/<arm>/pose, desk/<arm>/gripper), gripper 0..1"
        ]
    lines += [f'- robot table: {m.inputs.robot or "(mapped by hand)"}']
    lines += [f'- {name}: `{topic}`' for name, topic in m.inputs.topics.items()]
    return lines + [
        f'- gripper: closed {m.inputs.gripper_closed:g}, open {m.inputs.gripper_open:g} '
        '(position[0])'
    ]


def _task_model(m: Manifest) -> list[str]:
    lines = ['', '## Task model (causal decoding)', '']
    return lines + (m.task_model.describe(m.classes) if m.task_model is not None else ['- none'])


def _confirmed(m: Manifest) -> list[str]:
    lines = ['', '## Confirmed labels (`~/surgeme_confirmed`)', '']
    if m.confirmed is None:
        return lines + [
            '- the fixed-lag smoother over the causal classifier, blended as the task model'
        ]
    c = m.confirmed
    return lines + [
        f'- {c.setting.describe()}'
        + ('' if c.graph is None else f'; lagged classifier graph `{c.graph.file}`'),
        '- at another `lag`: the smoother over the causal classifier, blended as the task model',
    ]


def _segment_events(m: Manifest) -> list[str]:
    thresholds = (
        'none'
        if m.gate_thresholds is None
        else ', '.join(f'{c} {t:.2f}' for c, t in zip(m.classes, m.gate_thresholds, strict=True))
    )
    lines = ['', '## Segment events', '']
    lines += [f'- confidence gate (optional, parameter `confidence_gate`): {thresholds}']
    return lines + (
        m.outcome_model.describe(m.classes)
        if m.outcome_model is not None
        else ['- outcome model: none (end events carry no failure probability)']
    )


def _envelope(m: Manifest) -> list[str]:
    e = m.envelope
    lines = [
        '',
        '## Input envelope (training data, per channel: 0.1 / 99.9 percentile; mean ± std)',
        '',
        f'{e.samples} samples.',
        '',
        '| channel | low | high | mean | std |',
        '|---|---|---|---|---|',
    ]
    lines += [
        f'| {c} | {lo:.4g} | {hi:.4g} | {mu:.4g} | {sd:.3g} |'
        for c, lo, hi, mu, sd in zip(e.channels, e.low, e.high, e.mean, e.std, strict=True)
    ]
    lines += [
        '',
        f'Grippers: both closed on at most {100 * e.gripper_both_closed_max:.1f} % of a trial, '
        f'both open on at least {100 * e.gripper_both_open_min:.1f} %; a reading held unchanged '
        f'for at most {e.gripper_hold_max_s:.1f} s.',
    ]
    if e.spacing is None:
        return lines
    windows = m.spec.window_lengths
    return lines + [
        '',
        'Spacing of the training data (live input beyond it is not labelled): '
        f"an arm's recent step (median of its last {RECENT_STEPS}) "
        f'{e.spacing.recent_step_s:.3f} s '
        f'({TRAINING_QUANTILE:g} percentile over frames); longest step '
        + ', '.join(
            f'{step:.2f} s in the {seconds:g} s window'
            for seconds, step in zip(windows, e.spacing.longest_step_s, strict=True)
        )
        + '.',
    ]


def _metrics(m: Manifest) -> list[str]:
    lines = ['', '## Metrics (held-out data, see the report for protocol)', '']
    return lines + (
        [f'- {key}: {value}' for key, value in m.metrics.items()] or ['- none recorded']
    )


def _versions(m: Manifest) -> list[str]:
    return ['', '## Library versions at training', ''] + [
        f'- {key}: {value}' for key, value in m.versions.items()
    ]
