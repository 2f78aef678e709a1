# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The model manifest's validator: JSON values to a :class:`~desk_ros.core.manifest.Manifest`.

Every field is checked (types, lengths, ranges, finiteness); the first problem raises a
:class:`~desk_ros.core.errors.ModelError` that names the file and the field.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from desk_ros.core.confirmed import SOURCES, ConfirmedSetting
from desk_ros.core.decoder import MAX_STAGES, TaskModel
from desk_ros.core.errors import ModelError
from desk_ros.core.features import VARIANTS, FeatureSpec
from desk_ros.core.fields import Fields, finite, whole
from desk_ros.core.frames import FEATURE_CHANNELS
from desk_ros.core.inputs import INPUTS, InputMapping
from desk_ros.core.manifest import (
    MAX_GRAPH_BYTES,
    MAX_GRAPH_FILE_BYTES,
    READABLE_VERSIONS,
    ROW_KINDS,
    SCHEMA,
    ConfirmedModel,
    GraphFile,
    InputEnvelope,
    Manifest,
)
from desk_ros.core.segments import OUTCOME_FEATURES, OutcomeModel
from desk_ros.core.spacing import SpacingLimits
from desk_ros.core.trial import ARMS
from desk_ros.core.vocabulary import label_problem

__all__ = ['parse_manifest']


def parse_manifest(data: Any, where: str) -> Manifest:
    """Build a :class:`Manifest` from JSON values, every field checked.

    :class:`ModelError` names the first problem.
    """
    top = Fields(data, where, name='manifest')
    version = _schema_version(top)
    classes, names = _classes(top, version)
    inputs = top.object('inputs', optional=True) if version >= 5 else None
    channels = top.strings('channels', 1, 64)
    if channels != FEATURE_CHANNELS:
        top.fail('channels', f'{list(channels)}; this desk_ros computes {list(FEATURE_CHANNELS)}')
    spec = _feature_spec(top.object('features'))
    task = top.object('task_model', optional=True)
    k = len(classes)
    gate = top.object('confidence_gate', optional=True) if version >= 4 else None
    if gate is not None:
        gate.only({'thresholds'})
    outcome = top.object('outcome_model', optional=True) if version >= 4 else None
    confirmed = top.object('confirmed', optional=True) if version >= 7 else None
    manifest = Manifest(
        row_kind=top.string('protocol', choices=ROW_KINDS),
        classifier=top.string('classifier'),
        classes=classes,
        channels=channels,
        reference_arm=top.string('reference_arm', choices=ARMS),
        spec=spec,
        task_model=None if task is None else _task_model(task, len(classes), version),
        envelope=_envelope(
            top.object('input_envelope'),
            channels,
            version=version,
            windows=1 + len(spec.extra_windows),
        ),
        graph=_graph(top.object('graph'), len(classes)),
        metrics=top.text_map('metrics'),
        provenance=top.text_map('provenance'),
        versions=top.text_map('versions'),
        gate_thresholds=None if gate is None else gate.numbers('thresholds', k, low=0.0, high=1.0),
        outcome_model=None if outcome is None else _outcome_model(outcome, k),
        class_names=names,
        inputs=None if inputs is None else _inputs(inputs),
        confirmed=None if confirmed is None else _confirmed(confirmed, len(classes)),
    )
    if manifest.row_kind == 'online' and spec.window_seconds is None:
        top.fail('features.window_seconds', 'an online model needs a window length')
    return manifest


# the manifest's keys, and those later schema versions added
_KEYS = frozenset(
    {
        'schema',
        'schema_version',
        'protocol',
        'classifier',
        'classes',
        'channels',
        'reference_arm',
        'features',
        'task_model',
        'input_envelope',
        'graph',
        'metrics',
        'provenance',
        'versions',
    }
)
_KEYS_SINCE = {
    4: {'confidence_gate', 'outcome_model'},
    5: {'class_names', 'inputs'},
    7: {'confirmed'},
}


def _schema_version(top: Fields) -> int:
    """Return the manifest's schema version, once its schema and its keys are checked."""
    if top.string('schema') != SCHEMA:
        top.fail('schema', f'is not {SCHEMA!r}: not a desk_ros model manifest')
    version = top.integer('schema_version', low=1, high=10**6)
    if version not in READABLE_VERSIONS:
        top.fail(
            'schema_version',
            f'{version}; this desk_ros reads versions {", ".join(map(str, READABLE_VERSIONS))}',
        )
    top.only(_KEYS.union(*(keys for since, keys in _KEYS_SINCE.items() if version >= since)))
    return version


def _classes(top: Fields, version: int) -> tuple[tuple[str, ...], dict[str, str]]:
    """Return the class labels (distinct, each a valid label) and their display names."""
    classes = top.strings('classes', 2, 64)
    if len(set(classes)) != len(classes):
        top.fail('classes', 'names a class twice')
    for label in classes:
        if label_problem(label):
            top.fail('classes', label_problem(label))
    names = top.text_map('class_names') if version >= 5 else {}
    if set(names) - set(classes):
        top.fail(
            'class_names',
            f'names labels that are not classes: {sorted(set(names) - set(classes))}',
        )
    return classes, names


def _feature_spec(f: Fields) -> FeatureSpec:
    f.only(
        {
            'variant',
            'frames',
            'coefficients',
            'window_seconds',
            'include_duration',
            'angle_centres',
            'extra_windows',
            'position_centres',
            'position_scales',
        }
    )
    frames = f.integer('frames', low=1, high=10_000)
    extra = f.list('extra_windows', 0, 8)
    windows = []
    for i, item in enumerate(extra):
        pair = Fields(item, f.where, name=f'{f.name}.extra_windows[{i}]', kind=list)
        if len(item) != 2:
            pair.fail('', f'expected [seconds, coefficients], got {len(item)} values')
        windows.append(
            (
                finite(item[0], pair, key='[0]', low=1e-3, high=600.0),
                whole(item[1], pair, key='[1]', low=1, high=frames),
            )
        )
    try:
        return FeatureSpec(
            variant=f.string('variant', choices=VARIANTS),
            frames=frames,
            coefficients=f.integer('coefficients', low=1, high=frames, optional=True),
            window_seconds=f.number('window_seconds', low=1e-3, high=600.0, optional=True),
            include_duration=f.boolean('include_duration'),
            angle_centres=f.numbers('angle_centres', 6, low=-2 * math.pi, high=2 * math.pi),
            extra_windows=tuple(windows),
            position_centres=f.numbers('position_centres', 6, low=-1e3, high=1e3),
            position_scales=f.numbers('position_scales', 6, low=1e-9, high=1e3),
        )
    except ValueError as exc:
        raise ModelError(f'{f.where}: {f.name}: {exc}') from exc


def _task_model(t: Fields, k: int, version: int) -> TaskModel:
    keys = {'transitions', 'mean_duration', 'stages', 'occupancy', 'weight', 'segments'}
    t.only(keys | {'blend', 'duration_scale'} if version >= 3 else keys)
    transitions = t.matrix('transitions', rows=k, cols=k, low=0.0, high=1.0)
    if not np.allclose(transitions.sum(axis=1), 1.0, atol=1e-6):
        t.fail('transitions', 'rows must each sum to 1')
    occupancy = np.array(t.numbers('occupancy', k, low=0.0, high=1.0))
    if not math.isclose(occupancy.sum(), 1.0, abs_tol=1e-6):
        t.fail('occupancy', 'must sum to 1')
    stages = t.list('stages', k, k)
    return TaskModel(
        transitions,
        np.array(t.numbers('mean_duration', k, low=1e-3, high=1e4)),
        np.array(
            [whole(s, t, key=f'stages[{i}]', low=1, high=MAX_STAGES) for i, s in enumerate(stages)]
        ),
        occupancy,
        t.number('weight', low=1e-3, high=100.0),
        t.integer('segments', low=0, high=10**9),
        t.number('blend', low=0.0, high=1.0)
        if version >= 3
        else 1.0,  # version 2: the decoder alone
        t.number('duration_scale', low=0.05, high=20.0) if version >= 3 else 1.0,
    )


def _inputs(i: Fields) -> InputMapping:
    i.only({'robot', 'topics', 'gripper_closed', 'gripper_open'})
    topics = i.object('topics')
    topics.only(set(INPUTS))
    try:
        return InputMapping(
            {name: topics.string(name, longest=1000) for name in INPUTS},
            i.number('gripper_closed', low=-1e6, high=1e6),
            i.number('gripper_open', low=-1e6, high=1e6),
            i.string('robot', longest=100),
        )
    except ValueError as exc:
        raise ModelError(f'{i.where}: {i.name}: {exc}') from exc


def _outcome_model(o: Fields, k: int) -> OutcomeModel:
    o.only(
        {
            'features',
            'mean',
            'scale',
            'coefficients',
            'surgeme_terms',
            'threshold',
            'failures',
            'segments',
        }
    )
    n = len(OUTCOME_FEATURES)
    if o.strings('features', n, n) != OUTCOME_FEATURES:
        o.fail(
            'features',
            f'{o.get("features", False)}; this desk_ros computes {list(OUTCOME_FEATURES)}',
        )
    return OutcomeModel(
        o.matrix('mean', rows=k, cols=n, low=-1e6, high=1e6),
        o.matrix('scale', rows=k, cols=n, low=1e-9, high=1e6),
        np.array(o.numbers('coefficients', n, low=-1e3, high=1e3)),
        np.array(o.numbers('surgeme_terms', k, low=-1e3, high=1e3)),
        o.number('threshold', low=0.0, high=1.0),
        o.integer('failures', low=0, high=10**9),
        o.integer('segments', low=0, high=10**9),
    )


def _envelope(
    e: Fields, channels: tuple[str, ...], *, version: int, windows: int
) -> InputEnvelope:
    keys = {
        'channels',
        'minimum',
        'maximum',
        'low',
        'high',
        'mean',
        'std',
        'samples',
        'gripper_both_closed_max',
        'gripper_both_open_min',
        'gripper_hold_max_s',
    }
    e.only(keys | ({'spacing'} if version >= 6 else set()))
    spacing = e.object('spacing', optional=True) if version >= 6 else None
    if spacing is not None:
        spacing.only({'recent_step_s', 'longest_step_s'})
        spacing = SpacingLimits(
            spacing.number('recent_step_s', low=1e-6, high=1e4),
            spacing.numbers('longest_step_s', windows, low=1e-6, high=1e4),
        )
    if e.strings('channels', len(channels), len(channels)) != channels:
        e.fail('channels', "are not the manifest's channels")
    n = len(channels)
    values = {
        key: e.numbers(key, n, low=-1e6, high=1e6)
        for key in ('minimum', 'maximum', 'low', 'high', 'mean')
    }
    std = e.numbers('std', n, low=0.0, high=1e6)
    if not all(
        a <= b <= c <= d
        for a, b, c, d in zip(
            values['minimum'], values['low'], values['high'], values['maximum'], strict=True
        )
    ):
        e.fail('', 'needs minimum <= low <= high <= maximum on every channel')
    gripper = {
        key: e.number(key, low=0.0, high=1.0)
        for key in ('gripper_both_closed_max', 'gripper_both_open_min')
    }
    return InputEnvelope(
        channels,
        std=std,
        samples=e.integer('samples', low=1, high=10**12),
        gripper_hold_max_s=e.number('gripper_hold_max_s', low=0.0, high=1e6),
        spacing=spacing,
        **values,
        **gripper,
    )


def _confirmed(c: Fields, k: int) -> ConfirmedModel:
    c.only({'lag_s', 'source', 'blend', 'graph'})
    source = c.string('source', choices=SOURCES)
    graph = c.object('graph', optional=True)
    if (graph is None) != (source == 'causal'):
        c.fail('graph', f'is needed by the lagged source and only by it (source {source!r})')
    return ConfirmedModel(
        ConfirmedSetting(
            c.number('lag_s', low=1e-3, high=60.0), source, c.number('blend', low=0.0, high=1.0)
        ),
        None if graph is None else _graph(graph, k),
    )


def _graph(g: Fields, k: int) -> GraphFile:
    g.only(
        {
            'file',
            'sha256',
            'stored_bytes',
            'onnx_sha256',
            'onnx_bytes',
            'class_indices',
            'input_name',
            'output_name',
        }
    )
    name = g.string('file')
    if Path(name).name != name or name in ('.', '..') or '\\' in name:
        g.fail('file', f'{name!r} must be a plain file name beside the manifest')
    indices = g.list('class_indices', 1, k)
    indices = tuple(
        whole(v, g, key=f'class_indices[{i}]', low=0, high=k - 1) for i, v in enumerate(indices)
    )
    if len(set(indices)) != len(indices):
        g.fail('class_indices', 'names a class twice')
    return GraphFile(
        name,
        g.digest('sha256'),
        g.integer('stored_bytes', low=1, high=MAX_GRAPH_FILE_BYTES),
        g.digest('onnx_sha256'),
        g.integer('onnx_bytes', low=1, high=MAX_GRAPH_BYTES),
        indices,
        g.string('input_name'),
        g.string('output_name'),
    )
