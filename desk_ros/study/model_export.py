# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Writing a runtime model (:mod:`desk_ros.core.model`) from a fitted scikit-learn classifier.

Training side only (needs scikit-learn and skl2onnx): the classifier is
converted to ONNX with float32 inputs (what scikit-learn's trees compare
against, so splits are taken identically), stored gzip-compressed beside
its JSON manifest, and the model card is generated from the manifest.
The written model is loaded back through :func:`desk_ros.core.model.load_model`
and must answer as the estimator does on the rows given, or nothing is
left behind.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
import gzip
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
from typing import TYPE_CHECKING, Optional

import numpy as np
from sklearn.base import ClassifierMixin

import desk_ros
from desk_ros.core.confirmed import ConfirmedSetting
from desk_ros.core.decoder import TaskModel
from desk_ros.core.digest import sha256_hex
from desk_ros.core.features import FeatureSpec
from desk_ros.core.frames import FEATURE_CHANNELS
from desk_ros.core.graph_session import Predictor
from desk_ros.core.inputs import InputMapping
from desk_ros.core.manifest import (
    MANIFEST_SUFFIX,
    ConfirmedModel,
    GraphFile,
    InputEnvelope,
    Manifest,
    RowKind,
)
from desk_ros.core.model import (
    ModelError,
    RecognitionModel,
    graph_path,
    lagged_graph_path,
    load_model,
)
from desk_ros.core.segments import OutcomeModel
from desk_ros.core.trial import REFERENCE_ARM
from desk_ros.study.model_card import model_card

__all__ = [
    'AGREEMENT_REQUIRED',
    'CHECK_BATCH',
    'ModelParts',
    'OPSETS',
    'card_path',
    'drop_zero_leaf_weights',
    'export_onnx',
    'resident_memory_mb',
    'training_versions',
    'write_graph',
    'write_model',
]

if TYPE_CHECKING:
    import onnx

OPSETS = {'': 17, 'ai.onnx.ml': 3}
INPUT_NAME, OUTPUT_NAME = 'features', 'probabilities'
AGREEMENT_REQUIRED = 0.999  # share of rows on which the ONNX graph must pick the estimator's class
CHECK_BATCH = 256  # rows per call of the written graph when it is checked


def training_versions() -> dict[str, str]:
    """Versions of the libraries that trained and exported a model (for its manifest)."""
    import onnx
    import skl2onnx
    import sklearn

    return {
        'python': platform.python_version(),
        'numpy': np.__version__,
        'scikit-learn': sklearn.__version__,
        'skl2onnx': skl2onnx.__version__,
        'onnx': onnx.__version__,
        'opsets': ', '.join(f'{domain or "ai.onnx"} {v}' for domain, v in OPSETS.items()),
    }


def export_onnx(estimator: ClassifierMixin, n_features: int, compact: bool = True) -> bytes:
    """Export a fitted classifier as ONNX bytes: input ``features`` (float32, n x d).

    The output is ``probabilities``.

    ``compact`` drops the zero leaf weights of tree ensembles (see :func:`drop_zero_leaf_weights`).
    MiniRocket, which skl2onnx does not know, is written as its own graph
    (:func:`desk_ros.study.minirocket.onnx_graph`).
    """
    from skl2onnx import to_onnx

    from desk_ros.study.minirocket import MiniRocketClassifier, onnx_graph

    if isinstance(estimator, MiniRocketClassifier):
        return onnx_graph(
            estimator, n_features, input_name=INPUT_NAME, output_name=OUTPUT_NAME, opset=OPSETS['']
        ).SerializeToString()
    from skl2onnx.common.data_types import FloatTensorType

    _register_lightgbm()
    model = to_onnx(
        estimator,
        initial_types=[(INPUT_NAME, FloatTensorType([None, n_features]))],
        options={id(estimator): {'zipmap': False}},
        target_opset=OPSETS,
    )
    if compact:
        drop_zero_leaf_weights(model)
    return model.SerializeToString()


def _register_lightgbm() -> None:
    """Teach skl2onnx LightGBM's classifier (onnxmltools' converter), when lightgbm is there."""
    try:
        from lightgbm import LGBMClassifier
    except ImportError:
        return
    from onnxmltools.convert.lightgbm.operator_converters.LightGbm import convert_lightgbm
    from skl2onnx import update_registered_converter
    from skl2onnx.common.shape_calculator import calculate_linear_classifier_output_shapes

    update_registered_converter(
        LGBMClassifier,
        'LightGbmLGBMClassifier',
        calculate_linear_classifier_output_shapes,
        convert_lightgbm,
        options={'nocl': [True, False], 'zipmap': [True, False, 'columns']},
    )


def drop_zero_leaf_weights(model: onnx.ModelProto) -> int:
    """Leave out of every tree-ensemble classifier the leaf weights that are 0; returns how many.

    skl2onnx writes one weight per leaf and class, most of them 0 for a
    forest grown to small leaves (4 of every 5 in the shipped model). A
    leaf adds only the weights it lists, so the probabilities stay the
    same, and onnxruntime holds about half the memory for the graph.
    """
    dropped = 0
    for node in model.graph.node:
        if node.op_type != 'TreeEnsembleClassifier':
            continue
        attributes = {a.name: a for a in node.attribute}
        weights = np.array(attributes['class_weights'].floats)
        keep = weights != 0
        dropped += int((~keep).sum())
        for name in ('class_ids', 'class_nodeids', 'class_treeids'):
            values = np.array(attributes[name].ints)[keep].tolist()
            del attributes[name].ints[:]
            attributes[name].ints.extend(values)
        del attributes['class_weights'].floats[:]
        attributes['class_weights'].floats.extend(weights[keep].tolist())
    return dropped


@dataclass(frozen=True)
class ModelParts:
    """What a model file is made of: the fitted classifier and what its manifest says of it.

    ``classes`` are the labels the estimator's class indices index (the training data's
    vocabulary), ``class_names`` their human names, ``inputs`` the topics and gripper range of
    the recordings it was trained on (None: the node's own topics, gripper 0..1).
    ``confirmed``: how the model confirms labels; with the ``lagged`` source, ``lagged`` is
    the fitted lagged classifier (same features).
    """

    estimator: ClassifierMixin
    classifier: str
    spec: FeatureSpec
    envelope: InputEnvelope
    classes: tuple[str, ...]
    row_kind: RowKind = 'online'
    reference_arm: str = REFERENCE_ARM
    task_model: Optional[TaskModel] = None
    metrics: dict[str, str] = field(default_factory=dict)
    provenance: dict[str, str] = field(default_factory=dict)
    class_names: dict[str, str] = field(default_factory=dict)
    inputs: Optional[InputMapping] = None
    gate_thresholds: Optional[tuple[float, ...]] = None
    outcome_model: Optional[OutcomeModel] = None
    confirmed: Optional[ConfirmedSetting] = None
    lagged: Optional[ClassifierMixin] = None


def write_model(
    path: Path,
    parts: ModelParts,
    *,
    check_rows: np.ndarray,
    compact: bool = True,
    measure_memory: bool = False,
) -> RecognitionModel:
    """Write ``<name>.json``, ``.onnx.gz`` and ``.md`` of ``parts``; return the model loaded.

    ``check_rows`` (feature rows, e.g. the training rows) are run through both the estimator
    and the written graph (and the lagged classifier and its graph, written as
    ``<name>.lagged.onnx.gz``). ``compact=False`` keeps the graph as skl2onnx writes it (the
    benchmark's baseline). ``measure_memory`` adds to the metrics what the loaded model adds to
    a process's resident memory (a fresh process, a few seconds).

    Raises:
        ModelError: the path is not a manifest's, the lagged classifier and the confirmed
            source disagree, the classifier cannot be exported, or a graph disagrees with its
            classifier on more than 0.1 % of ``check_rows`` (nothing is left written).
    """
    path = Path(path)
    if not path.name.endswith(MANIFEST_SUFFIX):
        raise ModelError(f'{path}: a model is written as its manifest, a {MANIFEST_SUFFIX} file')
    if (parts.confirmed is not None and parts.confirmed.source == 'lagged') != (
        parts.lagged is not None
    ):
        raise ModelError(f'{path}: a lagged classifier is written with a lagged source only')
    path.parent.mkdir(parents=True, exist_ok=True)
    manifest = _manifest_of(path, parts, compact=compact)
    _write_manifest(path, manifest)
    model = load_model(path, row_kind=parts.row_kind)
    checks = [(parts.estimator, model.predictor, manifest.graph, 'graph')]
    if parts.lagged is not None:
        checks.append(
            (parts.lagged, model.lagged, manifest.confirmed.graph, 'lagged classifier graph')
        )
    for fitted, predictor, written_graph, what in checks:
        agreement = _agreement(fitted, predictor, graph=written_graph, rows=check_rows)
        if agreement < AGREEMENT_REQUIRED:
            for written in (path, graph_path(path), lagged_graph_path(path), card_path(path)):
                written.unlink(missing_ok=True)
            raise ModelError(
                f"{path}: the ONNX {what} picks the classifier's class on only "
                f'{100 * agreement:.2f} % of {len(check_rows)} rows; nothing written'
            )
    if measure_memory:
        manifest.metrics['resident memory of the loaded model'] = (
            f'{resident_memory_mb(path):.0f} MB (measured at export in a fresh process, after '
            "start-up's freed heap is returned as the node does; Python "
            f'{platform.python_version()})'
        )
        _write_manifest(path, manifest)
        model = load_model(path, row_kind=parts.row_kind)
    return model


def _manifest_of(path: Path, parts: ModelParts, *, compact: bool) -> Manifest:
    """Write the graphs of ``parts`` beside ``path``; return the manifest that names them."""
    write = partial(write_graph, path, spec=parts.spec, compact=compact)
    graph = write(graph_path(path), parts.estimator, classifier=parts.classifier)
    confirmed_model = None
    if parts.confirmed is not None:
        lagged_graph = None
        if parts.lagged is not None:
            lagged_graph = write(
                lagged_graph_path(path), parts.lagged, classifier=f'lagged {parts.classifier}'
            )
        confirmed_model = ConfirmedModel(parts.confirmed, lagged_graph)
    return Manifest(
        parts.row_kind,
        parts.classifier,
        tuple(parts.classes),
        FEATURE_CHANNELS,
        parts.reference_arm,
        parts.spec,
        parts.task_model,
        parts.envelope,
        graph,
        dict(parts.metrics),
        dict(parts.provenance),
        training_versions(),
        parts.gate_thresholds,
        parts.outcome_model,
        dict(parts.class_names),
        parts.inputs,
        confirmed_model,
    )


def write_graph(
    manifest_path: Path,
    graph_file: Path,
    estimator: ClassifierMixin,
    *,
    classifier: str,
    spec: FeatureSpec,
    compact: bool,
) -> GraphFile:
    """Export ``estimator`` to ``graph_file`` (gzip); return the manifest's record of it."""
    try:
        onnx = export_onnx(estimator, spec.size, compact)
    except Exception as exc:  # skl2onnx raises many types for what it cannot convert
        raise ModelError(
            f'{manifest_path}: cannot export the {classifier} classifier to ONNX: '
            f'{type(exc).__name__}: {exc}'
        ) from exc
    stored = gzip.compress(onnx, compresslevel=9, mtime=0)
    graph_file.write_bytes(stored)
    return GraphFile(
        graph_file.name,
        sha256_hex(stored),
        len(stored),
        sha256_hex(onnx),
        len(onnx),
        tuple(int(c) for c in estimator.classes_),
        INPUT_NAME,
        OUTPUT_NAME,
    )


def _agreement(
    estimator: ClassifierMixin, predictor: Predictor, *, graph: GraphFile, rows: np.ndarray
) -> float:
    """Return the share of ``rows`` on which the written graph picks the estimator's class."""
    expected = estimator.predict_proba(rows)
    # in parts: a graph's intermediate tensors grow with the rows (MiniRocket's, 10 000 x frames)
    got = np.concatenate(
        [
            predictor.predict_proba(rows[i : i + CHECK_BATCH])
            for i in range(0, len(rows), CHECK_BATCH)
        ]
    )[:, list(graph.class_indices)]
    return float(np.mean(expected.argmax(axis=1) == got.argmax(axis=1)))


def _write_manifest(path: Path, manifest: Manifest) -> None:
    """Write the model card of ``manifest`` and the manifest itself at ``path``."""
    card_path(path).write_text(model_card(manifest, path.name), encoding='utf-8')
    path.write_text(json.dumps(manifest.to_json(), indent=1) + '\n', encoding='utf-8')


def resident_memory_mb(path: Path) -> float:
    """MB that loading the model at ``path`` adds to a fresh process's resident memory (/proc)."""
    code = (
        'import sys\n'
        'from desk_ros.core.graph_session import return_freed_heap\n'
        'from desk_ros.core.model import load_model\n'
        'def rss():\n'
        '    return int(open("/proc/self/statm").read().split()[1]) * '
        '__import__("os").sysconf("SC_PAGE_SIZE")\n'
        'before = rss()\n'
        'model = load_model(sys.argv[1])\n'
        'return_freed_heap()\n'
        'print((rss() - before) / 1e6)\n'
    )
    # this process's desk_ros, not whatever the working directory holds (-P: no '' on the path)
    here = str(Path(desk_ros.__file__).resolve().parents[1])
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join(filter(None, [here, os.getenv('PYTHONPATH')]))
    )
    done = subprocess.run(
        [sys.executable, '-P', '-c', code, str(path)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    if done.returncode != 0:
        raise ModelError(
            f'{path}: could not measure its memory in a fresh process: '
            f'{done.stderr.strip()[-500:]}'
        )
    return float(done.stdout.split()[-1])


def card_path(manifest_path: Path) -> Path:
    """Return the model card beside a manifest: ``<name>.md``."""
    return Path(manifest_path).with_suffix('.md')
