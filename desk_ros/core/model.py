# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The runtime model: an ONNX graph and the JSON manifest that says how to feed it.

A model is data, never code. ``<name>.json`` (the manifest, schema
:data:`SCHEMA` version :data:`SCHEMA_VERSION`) holds everything the
recognizer needs: the feature spec with its calibration, channels, classes,
reference arm, task model, the training data's input envelope, metrics,
provenance and library versions at training. It names the graph file
beside it (``<name>.onnx.gz``) with the SHA-256 of its stored and its
decompressed bytes. :func:`load_model` reads the JSON with a size limit,
validates every field (types, lengths, ranges, finiteness), checks both
hashes before onnxruntime parses a byte, bounds the decompression, checks
the graph's inputs and outputs against the manifest and refuses anything
else with a :class:`ModelError` that names the file and what is wrong.

This module needs numpy and onnxruntime only; nothing here unpickles.
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass, field
import hashlib
import json
import math
from pathlib import Path
from typing import Any, Literal, NoReturn, Optional, Protocol
import zlib

import numpy as np

from desk_ros.core.confirmed import SOURCES, ConfirmedSetting
from desk_ros.core.decoder import MAX_STAGES, TaskModel
from desk_ros.core.errors import ModelError
from desk_ros.core.features import VARIANTS, FeatureSpec
from desk_ros.core.frames import FEATURE_CHANNELS
from desk_ros.core.inputs import INPUTS, InputMapping
from desk_ros.core.segments import OUTCOME_FEATURES, OutcomeModel
from desk_ros.core.spacing import RECENT_STEPS, TRAINING_QUANTILE, SpacingLimits
from desk_ros.core.trial import ARMS
from desk_ros.core.vocabulary import label_problem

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
ModelProtocol = Literal['online', 'sequence', 'frame']
PROTOCOLS: tuple[ModelProtocol, ...] = ('online', 'sequence', 'frame')
DEFAULT_MODEL = 'yumi_online' + MANIFEST_SUFFIX


class Predictor(Protocol):
    """Anything that maps feature rows (n, d) to class probabilities (n, classes)."""

    def predict_proba(self, features: np.ndarray) -> np.ndarray: ...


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

    protocol: ModelProtocol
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

    def class_name(self, label: str) -> str:
        """Return a class's human name (the label itself when it has none)."""
        return self.class_names.get(label, label)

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
            'protocol': self.protocol,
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


def class_probabilities(
    proba: np.ndarray, fitted_classes: np.ndarray, n_classes: int
) -> np.ndarray:
    """Probabilities (n, n_classes) from a model whose outputs are only ``fitted_classes``."""
    if proba.shape[1] == n_classes and np.array_equal(
        np.asarray(fitted_classes), np.arange(n_classes)
    ):
        return proba
    full = np.zeros((len(proba), n_classes))
    full[:, np.asarray(fitted_classes, dtype=int)] = proba
    return full


class OnnxPredictor:
    """Class probabilities from an ONNX graph, on one thread (per-row calls are slower on more)."""

    def __init__(self, onnx: bytes, graph: GraphFile, n_features: int, n_classes: int, where: str):
        try:
            import onnxruntime
        except ImportError as exc:
            raise ModelError(
                f'{where}: onnxruntime is not installed ({exc}); the recognizer runs its models '
                'through it (pip install onnxruntime, rosdep key python3-onnxruntime-pip)'
            ) from exc
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
        options.log_severity_level = 3
        try:
            self.session = onnxruntime.InferenceSession(
                onnx, options, providers=['CPUExecutionProvider']
            )
        except Exception as exc:  # onnxruntime raises its own types (InvalidProtobuf, Fail, ...)
            raise ModelError(
                f'{where}: onnxruntime cannot load the graph: {type(exc).__name__}: '
                f'{_shorten(str(exc))}'
            ) from exc
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if [i.name for i in inputs] != [graph.input_name]:
            raise ModelError(
                f'{where}: the graph takes inputs {[i.name for i in inputs]}, '
                f'the manifest says [{graph.input_name!r}]'
            )
        shape = inputs[0].shape
        if inputs[0].type != 'tensor(float)' or len(shape) != 2 or shape[1] != n_features:
            raise ModelError(
                f'{where}: the graph input is {inputs[0].type} of shape {shape}, the features are '
                f'float rows of {n_features} values'
            )
        if graph.output_name not in [o.name for o in outputs]:
            raise ModelError(
                f'{where}: the graph has no output {graph.output_name!r} '
                f'(it has {[o.name for o in outputs]})'
            )
        self.input_name, self.output = graph.input_name, graph.output_name
        self.class_indices = np.asarray(graph.class_indices, dtype=int)
        self.n_classes = n_classes
        self.all_classes_in_order = np.array_equal(self.class_indices, np.arange(n_classes))
        try:
            probe = self.session.run(
                [self.output], {graph.input_name: np.zeros((2, n_features), np.float32)}
            )[0]
        except Exception as exc:  # a graph that parses but cannot run
            raise ModelError(
                f'{where}: the graph fails on a probe row: {type(exc).__name__}: '
                f'{_shorten(str(exc))}'
            ) from exc
        if probe.shape != (2, len(self.class_indices)):
            raise ModelError(
                f'{where}: the graph answers {probe.shape[1:]} probabilities per row, the '
                f'manifest names {len(self.class_indices)} classes'
            )

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Probabilities (n, classes of the manifest) of feature rows (n, d)."""
        x = np.ascontiguousarray(features, dtype=np.float32)
        proba = self.session.run([self.output], {self.input_name: x})[0]
        return (
            proba
            if self.all_classes_in_order
            else class_probabilities(proba, self.class_indices, self.n_classes)
        )


@dataclass
class RecognitionModel:
    """A manifest with the predictor that runs it."""

    manifest: Manifest
    predictor: Predictor
    backend: str = 'onnxruntime'
    # the confirmed labels' lagged classifier (None: the model confirms from the causal one)
    lagged: Optional[Predictor] = None

    @property
    def spec(self) -> FeatureSpec:
        return self.manifest.spec

    @property
    def classes(self) -> tuple[str, ...]:
        return self.manifest.classes

    @property
    def reference_arm(self) -> str:
        return self.manifest.reference_arm

    @property
    def task_model(self) -> Optional[TaskModel]:
        return self.manifest.task_model

    @property
    def classifier(self) -> str:
        return self.manifest.classifier

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Class probabilities (n, len(classes)) in :attr:`classes` order."""
        return self.predictor.predict_proba(features)


def default_model_path() -> Path:
    """Return the shipped YuMi model: share/desk_ros/models of the install, else the source."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            path = Path(get_package_share_directory('desk_ros')) / 'models' / DEFAULT_MODEL
            if path.is_file():
                return path
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH is not set
            pass
    except ImportError:  # no ament index: running from a source checkout
        pass
    return Path(__file__).resolve().parents[2] / 'models' / DEFAULT_MODEL


def return_freed_heap() -> None:
    """Give the C heap that start-up freed back to the system (glibc's malloc_trim; else nothing).

    Building the onnxruntime session for a forest allocates and frees more
    than the session keeps; without this the freed part stays in the
    process's resident memory.
    """
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):  # no C library to ask, or not glibc
        pass


def graph_path(manifest_path: Path) -> Path:
    """Return where a manifest's graph goes by default: ``<name>.onnx.gz`` by ``<name>.json``."""
    manifest_path = Path(manifest_path)
    return manifest_path.with_name(
        manifest_path.name[: -len(MANIFEST_SUFFIX)] + GRAPH_SUFFIX
        if manifest_path.name.endswith(MANIFEST_SUFFIX)
        else manifest_path.name + GRAPH_SUFFIX
    )


def lagged_graph_path(manifest_path: Path) -> Path:
    """Return where a manifest's lagged classifier goes: ``<name>.lagged.onnx.gz``."""
    main = graph_path(manifest_path)
    return main.with_name(main.name[: -len(GRAPH_SUFFIX)] + '.lagged' + GRAPH_SUFFIX)


def load_model(
    path: Path,
    protocol: Optional[str] = None,
    variant: Optional[str] = None,
    channels: Optional[tuple[str, ...]] = None,
) -> RecognitionModel:
    """Load and check a model; refuse it, saying why, if it is broken or does not fit the caller.

    ``protocol``, ``variant`` and ``channels``, when given, must equal the
    manifest's.
    """
    path = Path(path)
    manifest = read_manifest(path)
    problems = []
    if protocol is not None and manifest.protocol != protocol:
        problems.append(f'protocol {manifest.protocol!r}, caller needs {protocol!r}')
    if variant is not None and manifest.spec.variant != variant:
        problems.append(f'feature variant {manifest.spec.variant!r}, caller computes {variant!r}')
    if channels is not None and tuple(manifest.channels) != tuple(channels):
        problems.append(f'channels {list(manifest.channels)}, caller provides {list(channels)}')
    if problems:
        raise ModelError(f'{path}: cannot use this model: ' + '; '.join(problems))
    graphs = [manifest.graph]
    if manifest.confirmed is not None and manifest.confirmed.graph is not None:
        graphs.append(manifest.confirmed.graph)
    predictor, *lagged = [
        OnnxPredictor(
            read_graph(path, graph),
            graph,
            manifest.spec.size,
            len(manifest.classes),
            str(path.parent / graph.file),
        )
        for graph in graphs
    ]
    return RecognitionModel(manifest, predictor, lagged=lagged[0] if lagged else None)


def read_manifest(path: Path) -> Manifest:
    """Return the validated manifest of the model at ``path`` (reads JSON, nothing else)."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(
            f'{path}: no such model file' + (' (a directory)' if path.is_dir() else '')
        )
    with open(path, 'rb') as stream:
        raw = stream.read(MAX_MANIFEST_BYTES + 1)
    if len(raw) > MAX_MANIFEST_BYTES:
        raise ModelError(
            f'{path}: larger than {MAX_MANIFEST_BYTES} bytes: not a desk_ros model manifest'
        )
    if raw[:1] == b'\x80' or path.suffix in ('.joblib', '.pkl', '.pickle'):
        raise ModelError(
            f'{path}: looks like a pickle (e.g. a .joblib file): desk_ros never unpickles a '
            "model, since unpickling runs code from the file; pass the model's .json manifest"
        )
    try:
        data = json.loads(raw.decode('utf-8'), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ModelError(
            f'{path}: not a desk_ros model manifest (JSON): {_shorten(str(exc))}'
        ) from exc
    return parse_manifest(data, str(path))


def read_graph(path: Path, graph: GraphFile) -> bytes:
    """Return the graph's ONNX bytes, size and both hashes checked; decompression is bounded."""
    file = Path(path).parent / graph.file
    where = str(file)
    if not file.is_file():
        raise ModelError(f'{where}: missing (named by {path})')
    size = file.stat().st_size
    if size != graph.stored_bytes:
        raise ModelError(
            f'{where}: {size} bytes, the manifest {Path(path).name} says {graph.stored_bytes} '
            '(truncated or replaced)'
        )
    stored = file.read_bytes()
    if hashlib.sha256(stored).hexdigest() != graph.sha256:
        raise ModelError(
            f'{where}: its SHA-256 is not the one in {Path(path).name} (the files do not belong '
            'together, or the graph was altered)'
        )
    inflater = zlib.decompressobj(16 + zlib.MAX_WBITS)
    try:
        onnx = inflater.decompress(stored, graph.onnx_bytes + 1)
    except zlib.error as exc:
        raise ModelError(f'{where}: not gzip data: {exc}') from exc
    if len(onnx) > graph.onnx_bytes or inflater.unconsumed_tail:
        raise ModelError(
            f'{where}: decompresses to more than the {graph.onnx_bytes} bytes the manifest states'
        )
    if not inflater.eof or len(onnx) != graph.onnx_bytes:
        raise ModelError(
            f'{where}: decompresses to {len(onnx)} bytes, the manifest states {graph.onnx_bytes}'
        )
    if hashlib.sha256(onnx).hexdigest() != graph.onnx_sha256:
        raise ModelError(
            f'{where}: the SHA-256 of its ONNX bytes is not the one in {Path(path).name}'
        )
    return onnx


def parse_manifest(data: Any, where: str) -> Manifest:
    """Build a :class:`Manifest` from JSON values, every field checked.

    :class:`ModelError` names the first problem.
    """
    top = _Fields(data, where, 'manifest')
    if top.string('schema') != SCHEMA:
        top.fail('schema', f'is not {SCHEMA!r}: not a desk_ros model manifest')
    version = top.integer('schema_version', 1, 10**6)
    if version not in READABLE_VERSIONS:
        top.fail(
            'schema_version',
            f'{version}; this desk_ros reads versions {", ".join(map(str, READABLE_VERSIONS))}',
        )
    top.only(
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
        | ({'confidence_gate', 'outcome_model'} if version >= 4 else set())
        | ({'class_names', 'inputs'} if version >= 5 else set())
        | ({'confirmed'} if version >= 7 else set())
    )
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
        protocol=top.string('protocol', choices=PROTOCOLS),
        classifier=top.string('classifier'),
        classes=classes,
        channels=channels,
        reference_arm=top.string('reference_arm', choices=ARMS),
        spec=spec,
        task_model=None if task is None else _task_model(task, len(classes), version),
        envelope=_envelope(
            top.object('input_envelope'), channels, version, 1 + len(spec.extra_windows)
        ),
        graph=_graph(top.object('graph'), len(classes)),
        metrics=top.text_map('metrics'),
        provenance=top.text_map('provenance'),
        versions=top.text_map('versions'),
        gate_thresholds=None if gate is None else gate.numbers('thresholds', k, 0.0, 1.0),
        outcome_model=None if outcome is None else _outcome_model(outcome, k),
        class_names=names,
        inputs=None if inputs is None else _inputs(inputs),
        confirmed=None if confirmed is None else _confirmed(confirmed, len(classes)),
    )
    if manifest.protocol == 'online' and spec.window_seconds is None:
        top.fail('features.window_seconds', 'an online model needs a window length')
    return manifest


def _feature_spec(f: '_Fields') -> FeatureSpec:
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
    frames = f.integer('frames', 1, 10_000)
    extra = f.list('extra_windows', 0, 8)
    windows = []
    for i, item in enumerate(extra):
        pair = _Fields(item, f.where, f'{f.name}.extra_windows[{i}]', kind=list)
        if len(item) != 2:
            pair.fail('', f'expected [seconds, coefficients], got {len(item)} values')
        windows.append(
            (_finite(item[0], pair, '[0]', 1e-3, 600.0), _whole(item[1], pair, '[1]', 1, frames))
        )
    try:
        return FeatureSpec(
            variant=f.string('variant', choices=VARIANTS),
            frames=frames,
            coefficients=f.integer('coefficients', 1, frames, optional=True),
            window_seconds=f.number('window_seconds', 1e-3, 600.0, optional=True),
            include_duration=f.boolean('include_duration'),
            angle_centres=f.numbers('angle_centres', 6, -2 * math.pi, 2 * math.pi),
            extra_windows=tuple(windows),
            position_centres=f.numbers('position_centres', 6, -1e3, 1e3),
            position_scales=f.numbers('position_scales', 6, 1e-9, 1e3),
        )
    except ValueError as exc:
        raise ModelError(f'{f.where}: {f.name}: {exc}') from exc


def _task_model(t: '_Fields', k: int, version: int) -> TaskModel:
    keys = {'transitions', 'mean_duration', 'stages', 'occupancy', 'weight', 'segments'}
    t.only(keys | {'blend', 'duration_scale'} if version >= 3 else keys)
    transitions = t.matrix('transitions', k, k, 0.0, 1.0)
    if not np.allclose(transitions.sum(axis=1), 1.0, atol=1e-6):
        t.fail('transitions', 'rows must each sum to 1')
    occupancy = np.array(t.numbers('occupancy', k, 0.0, 1.0))
    if not math.isclose(occupancy.sum(), 1.0, abs_tol=1e-6):
        t.fail('occupancy', 'must sum to 1')
    stages = t.list('stages', k, k)
    return TaskModel(
        transitions,
        np.array(t.numbers('mean_duration', k, 1e-3, 1e4)),
        np.array([_whole(s, t, f'stages[{i}]', 1, MAX_STAGES) for i, s in enumerate(stages)]),
        occupancy,
        t.number('weight', 1e-3, 100.0),
        t.integer('segments', 0, 10**9),
        t.number('blend', 0.0, 1.0) if version >= 3 else 1.0,  # version 2: the decoder alone
        t.number('duration_scale', 0.05, 20.0) if version >= 3 else 1.0,
    )


def _inputs(i: '_Fields') -> InputMapping:
    i.only({'robot', 'topics', 'gripper_closed', 'gripper_open'})
    topics = i.object('topics')
    topics.only(set(INPUTS))
    try:
        return InputMapping(
            {name: topics.string(name, longest=1000) for name in INPUTS},
            i.number('gripper_closed', -1e6, 1e6),
            i.number('gripper_open', -1e6, 1e6),
            i.string('robot', longest=100),
        )
    except ValueError as exc:
        raise ModelError(f'{i.where}: {i.name}: {exc}') from exc


def _outcome_model(o: '_Fields', k: int) -> OutcomeModel:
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
        o.matrix('mean', k, n, -1e6, 1e6),
        o.matrix('scale', k, n, 1e-9, 1e6),
        np.array(o.numbers('coefficients', n, -1e3, 1e3)),
        np.array(o.numbers('surgeme_terms', k, -1e3, 1e3)),
        o.number('threshold', 0.0, 1.0),
        o.integer('failures', 0, 10**9),
        o.integer('segments', 0, 10**9),
    )


def _envelope(
    e: '_Fields', channels: tuple[str, ...], version: int, windows: int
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
            spacing.number('recent_step_s', 1e-6, 1e4),
            spacing.numbers('longest_step_s', windows, 1e-6, 1e4),
        )
    if e.strings('channels', len(channels), len(channels)) != channels:
        e.fail('channels', "are not the manifest's channels")
    n = len(channels)
    values = {
        key: e.numbers(key, n, -1e6, 1e6) for key in ('minimum', 'maximum', 'low', 'high', 'mean')
    }
    std = e.numbers('std', n, 0.0, 1e6)
    if not all(
        a <= b <= c <= d
        for a, b, c, d in zip(values['minimum'], values['low'], values['high'], values['maximum'])
    ):
        e.fail('', 'needs minimum <= low <= high <= maximum on every channel')
    gripper = {
        key: e.number(key, 0.0, 1.0)
        for key in ('gripper_both_closed_max', 'gripper_both_open_min')
    }
    return InputEnvelope(
        channels,
        std=std,
        samples=e.integer('samples', 1, 10**12),
        gripper_hold_max_s=e.number('gripper_hold_max_s', 0.0, 1e6),
        spacing=spacing,
        **values,
        **gripper,
    )


def _confirmed(c: '_Fields', k: int) -> ConfirmedModel:
    c.only({'lag_s', 'source', 'blend', 'graph'})
    source = c.string('source', choices=SOURCES)
    graph = c.object('graph', optional=True)
    if (graph is None) != (source == 'causal'):
        c.fail('graph', f'is needed by the lagged source and only by it (source {source!r})')
    return ConfirmedModel(
        ConfirmedSetting(c.number('lag_s', 1e-3, 60.0), source, c.number('blend', 0.0, 1.0)),
        None if graph is None else _graph(graph, k),
    )


def _graph(g: '_Fields', k: int) -> GraphFile:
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
    indices = tuple(_whole(v, g, f'class_indices[{i}]', 0, k - 1) for i, v in enumerate(indices))
    if len(set(indices)) != len(indices):
        g.fail('class_indices', 'names a class twice')
    return GraphFile(
        name,
        g.digest('sha256'),
        g.integer('stored_bytes', 1, MAX_GRAPH_FILE_BYTES),
        g.digest('onnx_sha256'),
        g.integer('onnx_bytes', 1, MAX_GRAPH_BYTES),
        indices,
        g.string('input_name'),
        g.string('output_name'),
    )


class _Fields:
    """Typed access to one JSON object of a manifest; each failure names the file and the field."""

    def __init__(self, data: Any, where: str, name: str, kind: type = dict):
        self.data, self.where, self.name = data, where, name
        if not isinstance(data, kind):
            self.fail(
                '', f'expected a JSON {"object" if kind is dict else "array"}, got {_kind(data)}'
            )

    def fail(self, key: str, problem: str) -> NoReturn:
        field_name = f'{self.name}.{key}' if key and not key.startswith('[') else self.name + key
        raise ModelError(f'{self.where}: field {field_name!r} {problem}')

    def only(self, keys: set) -> None:
        unknown = sorted(set(self.data) - keys)
        missing = sorted(keys - set(self.data))
        if unknown:
            self.fail('', f'has unknown fields {unknown}')
        if missing:
            self.fail('', f'lacks fields {missing}')

    def get(self, key: str, optional: bool) -> Any:
        value = self.data.get(key)
        if value is None and not optional:
            self.fail(key, 'is missing or null')
        return value

    def object(self, key: str, optional: bool = False) -> Optional['_Fields']:
        value = self.get(key, optional)
        return None if value is None else _Fields(value, self.where, f'{self.name}.{key}')

    def list(self, key: str, shortest: int, longest: int) -> list[object]:
        value = self.get(key, False)
        if not isinstance(value, list):
            self.fail(key, f'expected an array, got {_kind(value)}')
        if not shortest <= len(value) <= longest:
            self.fail(
                key,
                f'has {len(value)} items, expected {shortest}'
                + (f' to {longest}' if longest != shortest else ''),
            )
        return value

    def string(
        self, key: str, choices: Optional[tuple[str, ...]] = None, longest: int = 100_000
    ) -> str:
        value = self.get(key, False)
        if not isinstance(value, str) or len(value) > longest:
            self.fail(key, f'expected a string, got {_kind(value)}')
        if choices is not None and value not in choices:
            self.fail(key, f'is {value!r}, expected one of {list(choices)}')
        return value

    def strings(self, key: str, shortest: int, longest: int) -> tuple[str, ...]:
        values = self.list(key, shortest, longest)
        if not all(isinstance(v, str) and 0 < len(v) <= 200 for v in values):
            self.fail(key, 'expected non-empty strings')
        return tuple(values)

    def digest(self, key: str) -> str:
        value = self.string(key)
        if len(value) != 64 or any(c not in '0123456789abcdef' for c in value):
            self.fail(key, 'expected a SHA-256 as 64 lower-case hex digits')
        return value

    def boolean(self, key: str) -> bool:
        value = self.get(key, False)
        if not isinstance(value, bool):
            self.fail(key, f'expected true or false, got {_kind(value)}')
        return value

    def integer(self, key: str, low: int, high: int, optional: bool = False) -> Optional[int]:
        value = self.get(key, optional)
        return None if value is None else _whole(value, self, key, low, high)

    def number(self, key: str, low: float, high: float, optional: bool = False) -> Optional[float]:
        value = self.get(key, optional)
        return None if value is None else _finite(value, self, key, low, high)

    def numbers(self, key: str, length: int, low: float, high: float) -> tuple[float, ...]:
        return tuple(
            _finite(v, self, f'{key}[{i}]', low, high)
            for i, v in enumerate(self.list(key, length, length))
        )

    def matrix(self, key: str, rows: int, cols: int, low: float, high: float) -> np.ndarray:
        out = []
        for i, row in enumerate(self.list(key, rows, rows)):
            if not isinstance(row, list) or len(row) != cols:
                self.fail(f'{key}[{i}]', f'expected an array of {cols} numbers')
            out.append(
                [_finite(v, self, f'{key}[{i}][{j}]', low, high) for j, v in enumerate(row)]
            )
        return np.array(out)

    def text_map(self, key: str) -> dict[str, str]:
        value = self.get(key, False)
        if (
            not isinstance(value, dict)
            or len(value) > 200
            or not all(
                isinstance(k, str) and isinstance(v, str) and len(v) <= 10_000
                for k, v in value.items()
            )
        ):
            self.fail(key, 'expected an object of at most 200 string values')
        return dict(value)


def _whole(value: Any, fields: _Fields, key: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        fields.fail(key, f'expected an integer, got {_kind(value)}')
    if not low <= value <= high:
        fields.fail(key, f'is {value}, expected {low} to {high}')
    return value


def _finite(value: Any, fields: _Fields, key: str, low: float, high: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fields.fail(key, f'expected a number, got {_kind(value)}')
    value = float(value)
    if not math.isfinite(value) or not low <= value <= high:
        fields.fail(key, f'is {value!r}, expected a finite number from {low:g} to {high:g}')
    return value


def _kind(value: Any) -> str:
    return {
        dict: 'an object',
        list: 'an array',
        str: 'a string',
        bool: 'a boolean',
        type(None): 'null',
    }.get(
        type(value),
        f'the number {value!r}' if isinstance(value, (int, float)) else type(value).__name__,
    )


def _refuse_constant(name: str):
    raise ValueError(f'{name} is not a JSON number')


def _shorten(text: str, limit: int = 300) -> str:
    text = ' '.join(text.split())
    return text if len(text) <= limit else text[:limit] + ' ...'


def model_card(manifest: Manifest, name: str) -> str:
    """Return the human-readable description of a model, generated from its manifest.

    The manifest is the one source of truth; the card is derived from it.
    """
    m, g = manifest, manifest.graph
    p = m.provenance
    lines = [
        f'# Model card: {name}',
        '',
        f'Generated from `{name}` (schema `{SCHEMA}` {SCHEMA_VERSION}); edit nothing here.',
        '',
        f'- classifier: `{m.classifier}`',
        f'- protocol: `{m.protocol}`',
        *(f'- {key.replace("_", " ")}: {value}' for key, value in p.items() if key != 'command'),
        f'- reproduce with: `{p["command"]}`'
        if p.get('command')
        else '- reproduce with: (not recorded)',
        f'- reference arm (classification trigger): {m.reference_arm}',
        f'- graph: `{g.file}` ({g.stored_bytes / 1e6:.1f} MB stored, {g.onnx_bytes / 1e6:.1f} MB '
        f'ONNX, sha256 `{g.sha256[:16]}`), run by onnxruntime on one thread',
        '',
        '## Features',
        '',
    ]
    lines += [f'- {key}: `{value}`' for key, value in m.spec.to_dict().items()]
    lines += [f'- channels: {", ".join(m.channels)}', '', '## Classes', '']
    lines += [
        f'{i}. {c}' + (f' ({m.class_names[c]})' if c in m.class_names else '')
        for i, c in enumerate(m.classes)
    ]
    lines += ['', '## Inputs', '']
    if m.inputs is None:
        lines += ["- the node's own topics (desk/<arm>/pose, desk/<arm>/gripper), gripper 0..1"]
    else:
        lines += [f'- robot table: {m.inputs.robot or "(mapped by hand)"}']
        lines += [f'- {name}: `{topic}`' for name, topic in m.inputs.topics.items()]
        lines += [
            f'- gripper: closed {m.inputs.gripper_closed:g}, open {m.inputs.gripper_open:g} '
            '(position[0])'
        ]
    lines += ['', '## Task model (causal decoding)', '']
    lines += m.task_model.describe(m.classes) if m.task_model is not None else ['- none']
    lines += ['', '## Confirmed labels (`~/surgeme_confirmed`)', '']
    if m.confirmed is None:
        lines += ['- the fixed-lag smoother over the causal classifier, blended as the task model']
    else:
        c = m.confirmed
        lines += [
            f'- {c.setting.describe()}'
            + ('' if c.graph is None else f'; lagged classifier graph `{c.graph.file}`'),
            '- at another `lag`: the smoother over the causal classifier, blended as the '
            'task model',
        ]
    lines += ['', '## Segment events', '']
    lines += [
        '- confidence gate (optional, parameter `confidence_gate`): '
        + (
            'none'
            if m.gate_thresholds is None
            else ', '.join(f'{c} {t:.2f}' for c, t in zip(m.classes, m.gate_thresholds))
        )
    ]
    lines += (
        m.outcome_model.describe(m.classes)
        if m.outcome_model is not None
        else ['- outcome model: none (end events carry no failure probability)']
    )
    lines += [
        '',
        '## Input envelope (training data, per channel: 0.1 / 99.9 percentile; mean ± std)',
        '',
        f'{m.envelope.samples} samples.',
        '',
        '| channel | low | high | mean | std |',
        '|---|---|---|---|---|',
    ]
    e = m.envelope
    lines += [
        f'| {c} | {lo:.4g} | {hi:.4g} | {mu:.4g} | {sd:.3g} |'
        for c, lo, hi, mu, sd in zip(e.channels, e.low, e.high, e.mean, e.std)
    ]
    lines += [
        '',
        f'Grippers: both closed on at most {100 * e.gripper_both_closed_max:.1f} % of a trial, '
        f'both open on at least {100 * e.gripper_both_open_min:.1f} %; a reading held unchanged '
        f'for at most {e.gripper_hold_max_s:.1f} s.',
    ]
    if e.spacing is not None:
        windows = m.spec.window_lengths
        lines += [
            '',
            'Spacing of the training data (live input beyond it is not labelled): '
            f"an arm's recent step (median of its last {RECENT_STEPS}) "
            f'{e.spacing.recent_step_s:.3f} s '
            f'({TRAINING_QUANTILE:g} percentile over frames); longest step '
            + ', '.join(
                f'{step:.2f} s in the {seconds:g} s window'
                for seconds, step in zip(windows, e.spacing.longest_step_s)
            )
            + '.',
        ]
    lines += ['', '## Metrics (held-out data, see the report for protocol)', '']
    lines += [f'- {key}: {value}' for key, value in m.metrics.items()] or ['- none recorded']
    lines += ['', '## Library versions at training', '']
    lines += [f'- {key}: {value}' for key, value in m.versions.items()]
    return '\n'.join(lines) + '\n'
