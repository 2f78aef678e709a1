# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The model manifest's contents, as data: what a model file says about itself.

A model is data, never code. ``<name>.json`` (schema :data:`SCHEMA` version
:data:`SCHEMA_VERSION`) holds everything the recognizer needs: the feature spec with its
calibration, channels, classes, reference arm, task model, the training data's input
envelope, metrics, provenance and library versions at training, and names the graph file
beside it with the SHA-256 of its stored and its decompressed bytes. :meth:`Manifest.to_json`
writes it; :func:`desk_ros.core.manifest_parse.parse_manifest` reads it back, every field
checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Optional

import numpy as np

from desk_ros.core.confirmed import ConfirmedSetting
from desk_ros.core.decoder import TaskModel
from desk_ros.core.features import FeatureSpec
from desk_ros.core.inputs import InputMapping
from desk_ros.core.segments import OUTCOME_FEATURES, OutcomeModel
from desk_ros.core.spacing import SpacingLimits

__all__ = [
    'ConfirmedModel',
    'DEFAULT_MODEL',
    'GRAPH_SUFFIX',
    'GraphFile',
    'InputEnvelope',
    'MANIFEST_SUFFIX',
    'MAX_GRAPH_BYTES',
    'MAX_GRAPH_FILE_BYTES',
    'MAX_MANIFEST_BYTES',
    'Manifest',
    'READABLE_VERSIONS',
    'ROW_KINDS',
    'RowKind',
    'SCHEMA',
    'SCHEMA_VERSION',
]

SCHEMA = 'desk_ros.model'
# 2: the input envelope gained the gripper statistics; 3: the task model gained its blend and
# duration scale; 4: the confidence gate and the outcome model (segment events); 5: the classes'
# human names and the input mapping the training data was recorded with; 6: the input envelope's
# spacing (how densely the training windows were sampled); 7: the confirmed labels' setting and
# their lagged classifier's graph
SCHEMA_VERSION = 7
READABLE_VERSIONS = (2, 3, 4, 5, 6, 7)
MANIFEST_SUFFIX = '.json'
GRAPH_SUFFIX = '.onnx.gz'
MAX_MANIFEST_BYTES = 1 << 20  # a manifest is a few kB
MAX_GRAPH_FILE_BYTES = 64 << 20  # the stored (compressed) graph
MAX_GRAPH_BYTES = 256 << 20  # the graph once decompressed
# what one row of a model is (the manifest's and the training's "protocol"): an annotated segment
# (sequence-wise), a frame (frame-wise), or the causal window ending at a frame (online)
RowKind = Literal['sequence', 'frame', 'online']
ROW_KINDS: tuple[RowKind, ...] = ('sequence', 'frame', 'online')
DEFAULT_MODEL = 'yumi_online' + MANIFEST_SUFFIX


@dataclass(frozen=True)
class GraphFile:
    """The ONNX graph a manifest names, and how to check it."""

    file: str  # a file name in the manifest's folder
    sha256: str  # of the stored bytes (gzip), checked before decompressing
    stored_bytes: int
    onnx_sha256: str  # of the decompressed ONNX bytes, checked before parsing
    onnx_bytes: int
    class_indices: tuple[
        int, ...
    ]  # the graph's output columns, as indices into the manifest's classes
    input_name: str = 'features'
    output_name: str = 'probabilities'


@dataclass(frozen=True)
class ConfirmedModel:
    """How the model confirms labels, and the lagged classifier's graph (source ``lagged``)."""

    setting: ConfirmedSetting
    graph: Optional[GraphFile] = None  # the same features in, class probabilities out


@dataclass(frozen=True)
class InputEnvelope:
    """Per-channel statistics of the training data's common frames (what live input looks like).

    Angles are wrapped into centre +- pi around the feature spec's angle centres.
    """

    channels: tuple[str, ...]
    minimum: tuple[float, ...]
    maximum: tuple[float, ...]
    low: tuple[float, ...]  # 0.1 percentile
    high: tuple[float, ...]  # 99.9 percentile
    mean: tuple[float, ...]
    std: tuple[float, ...]
    samples: int
    gripper_both_closed_max: float  # largest share of a training trial with both grippers closed
    # smallest share of a training trial with both open (what inverted grippers show as closed)
    gripper_both_open_min: float
    # longest time a gripper reading stayed unchanged in a training trial
    gripper_hold_max_s: float
    spacing: Optional[SpacingLimits] = None  # what the training windows held (None: unknown)


@dataclass(frozen=True)
class Manifest:
    """Everything a model file says about itself."""

    row_kind: RowKind
    classifier: str
    classes: tuple[str, ...]
    channels: tuple[str, ...]
    reference_arm: str
    spec: FeatureSpec
    task_model: Optional[TaskModel]
    envelope: InputEnvelope
    graph: GraphFile
    metrics: dict[str, str] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    # per-class thresholds of the confidence gate, chosen on training folds (None: no gate)
    gate_thresholds: Optional[tuple[float, ...]] = None
    outcome_model: Optional[OutcomeModel] = None  # failure probability of a segment
    class_names: dict[str, str] = field(default_factory=dict)  # human names of some classes
    # topics and gripper range of the recordings it was trained on (None: DESK's own topics)
    inputs: Optional[InputMapping] = None
    confirmed: Optional[ConfirmedModel] = None  # None: confirmed labels smooth the causal ones

    def to_json(self) -> dict[str, object]:
        """Return the manifest as JSON values (what :func:`parse_manifest` reads back)."""
        spec = self.spec.to_dict()
        spec['extra_windows'] = [list(w) for w in spec['extra_windows']]
        task = None
        if self.task_model is not None:
            t = self.task_model
            task = {
                'transitions': np.asarray(t.transitions).tolist(),
                'mean_duration': np.asarray(t.mean_duration).tolist(),
                'stages': [int(s) for s in t.stages],
                'occupancy': np.asarray(t.occupancy).tolist(),
                'weight': float(t.weight),
                'segments': int(t.segments),
                'blend': float(t.blend),
                'duration_scale': float(t.duration_scale),
            }
        envelope = {
            k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(self.envelope).items()
        }
        spacing = self.envelope.spacing
        envelope['spacing'] = spacing and {
            'recent_step_s': spacing.recent_step_s,
            'longest_step_s': list(spacing.longest_step_s),
        }
        return {
            'schema': SCHEMA,
            'schema_version': SCHEMA_VERSION,
            'protocol': self.row_kind,
            'classifier': self.classifier,
            'classes': list(self.classes),
            'channels': list(self.channels),
            'reference_arm': self.reference_arm,
            'features': spec,
            'task_model': task,
            'input_envelope': envelope,
            'graph': _graph_json(self.graph),
            'metrics': dict(self.metrics),
            'provenance': dict(self.provenance),
            'versions': dict(self.versions),
            'confidence_gate': None
            if self.gate_thresholds is None
            else {'thresholds': [float(v) for v in self.gate_thresholds]},
            'outcome_model': None
            if self.outcome_model is None
            else _outcome_json(self.outcome_model),
            'class_names': dict(self.class_names),
            'inputs': None if self.inputs is None else _inputs_json(self.inputs),
            'confirmed': None if self.confirmed is None else _confirmed_json(self.confirmed),
        }


def _graph_json(graph: GraphFile) -> dict[str, object]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(graph).items()}


def _confirmed_json(c: ConfirmedModel) -> dict[str, object]:
    return {
        'lag_s': c.setting.lag_s,
        'source': c.setting.source,
        'blend': c.setting.blend,
        'graph': None if c.graph is None else _graph_json(c.graph),
    }


def _inputs_json(m: InputMapping) -> dict[str, object]:
    return {
        'robot': m.robot,
        'topics': dict(m.topics),
        'gripper_closed': float(m.gripper_closed),
        'gripper_open': float(m.gripper_open),
    }


def _outcome_json(o: OutcomeModel) -> dict[str, object]:
    return {
        'features': list(OUTCOME_FEATURES),
        'mean': np.asarray(o.mean).tolist(),
        'scale': np.asarray(o.scale).tolist(),
        'coefficients': np.asarray(o.coefficients).tolist(),
        'surgeme_terms': np.asarray(o.surgeme_terms).tolist(),
        'threshold': float(o.threshold),
        'failures': int(o.failures),
        'segments': int(o.segments),
    }
