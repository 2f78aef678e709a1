# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A model on disk: its manifest and graph files read, checked and loaded for the recognizer.

:func:`load_model` reads the manifest with a size limit and validates every field
(:mod:`desk_ros.core.manifest_parse`), checks both hashes of the graph before onnxruntime
parses a byte, bounds the decompression, checks the graph's inputs and outputs against the
manifest (:mod:`desk_ros.core.graph_session`) and refuses anything else with a
:class:`ModelError` that names the file and what is wrong. Nothing here unpickles.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
from pathlib import Path
from typing import Optional
import zlib

import numpy as np

from desk_ros.core.decoder import TaskModel
from desk_ros.core.digest import sha256_hex
from desk_ros.core.errors import ModelError
from desk_ros.core.features import FeatureSpec
from desk_ros.core.fields import refuse_constant, shorten
from desk_ros.core.graph_session import OnnxPredictor, Predictor
from desk_ros.core.inputs import ROBOT_MODELS
from desk_ros.core.manifest import (
    DEFAULT_MODEL,
    GRAPH_SUFFIX,
    MANIFEST_SUFFIX,
    MAX_MANIFEST_BYTES,
    GraphFile,
    Manifest,
    RowKind,
)
from desk_ros.core.manifest_parse import parse_manifest

__all__ = [
    'ModelError',
    'RecognitionModel',
    'default_model_path',
    'graph_path',
    'lagged_graph_path',
    'load_model',
    'read_graph',
    'read_manifest',
]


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


def default_model_path(robot: Optional[str] = None) -> Path:
    """Return a shipped model: ``robot``'s default (``ROBOT_MODELS``), else the YuMi one.

    From share/desk_ros/models of the install, else the source checkout's models/.
    """
    name = ROBOT_MODELS.get(robot or '', DEFAULT_MODEL)
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

        try:
            path = Path(get_package_share_directory('desk_ros')) / 'models' / name
            if path.is_file():
                return path
        except (PackageNotFoundError, OSError):  # OSError: AMENT_PREFIX_PATH is not set
            pass
    except ImportError:  # no ament index: running from a source checkout
        pass
    return Path(__file__).resolve().parents[2] / 'models' / name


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
    *,
    row_kind: Optional[RowKind] = None,
    variant: Optional[str] = None,
    channels: Optional[tuple[str, ...]] = None,
) -> RecognitionModel:
    """Load and check a model; refuse it, saying why, if it is broken or does not fit the caller.

    ``row_kind`` (the manifest's ``protocol``: sequence, frame or online rows), ``variant`` and
    ``channels``, when given, must equal the manifest's.
    """
    manifest = read_manifest(path)
    path = Path(path)
    problems = []
    if row_kind is not None and manifest.row_kind != row_kind:
        problems.append(f'protocol {manifest.row_kind!r}, caller needs {row_kind!r}')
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
            n_features=manifest.spec.size,
            n_classes=len(manifest.classes),
            where=str(path.parent / graph.file),
        )
        for graph in graphs
    ]
    return RecognitionModel(manifest, predictor, lagged=lagged[0] if lagged else None)


def read_manifest(path: Path) -> Manifest:
    """Return the validated manifest of the model at ``path`` (reads JSON, nothing else)."""
    if not str(path).strip():
        raise ModelError('the model path is empty: name a model manifest (.json)')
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
        data = json.loads(raw.decode('utf-8'), parse_constant=refuse_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise ModelError(
            f'{path}: not a desk_ros model manifest (JSON): {shorten(str(exc))}'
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
    if sha256_hex(stored) != graph.sha256:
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
    if sha256_hex(onnx) != graph.onnx_sha256:
        raise ModelError(
            f'{where}: the SHA-256 of its ONNX bytes is not the one in {Path(path).name}'
        )
    return onnx
