# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Real model files for tests: small forests written through the training side's writer."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from desk_ros.core.decoder import TaskModel
from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import FeatureSpec
from desk_ros.core.model import RecognitionModel
from desk_ros.core.trial import classes_of
from desk_ros.study.classifiers import make_classifier, single_threaded
from desk_ros.study.model_export import ModelParts, write_model


def forest_model(
    spec: FeatureSpec,
    path: Path,
    trials: list,
    task_model: Optional[TaskModel] = None,
    row_kind: str = 'online',
) -> RecognitionModel:
    """Fit a real forest over ``spec`` to random rows (labels mean nothing), at ``path``."""
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(70, spec.size))
    estimator = single_threaded(make_classifier('extra_trees').fit(rows, np.arange(70) % 7))
    return write_model(
        path,
        ModelParts(
            estimator=estimator,
            classifier='extra_trees',
            row_kind=row_kind,
            spec=spec,
            reference_arm='left',
            task_model=task_model,
            envelope=input_envelope(trials, spec),
            metrics={'note': 'unit test, random rows'},
            provenance={'data_source': 'unit test'},
            classes=classes_of(trials),
        ),
        check_rows=rows,
    )


def shipped_with_lagged_graph(folder: Path, blend: float = 0.5) -> Path:
    """Copy the shipped model into ``folder``, its graph named again as a lagged classifier.

    The confirmed setting says: lag 1 s, the lagged source, smoothed share ``blend``. The
    lagged graph is the causal one, so its probabilities are known: the causal classifier's.
    """
    import json
    import shutil

    from desk_ros.core.model import default_model_path

    shipped = default_model_path()
    path = folder / shipped.name
    shutil.copy(shipped, path)
    graph = shipped.with_name(shipped.name.replace('.json', '.onnx.gz'))
    shutil.copy(graph, folder / graph.name)
    lagged = graph.name.replace('.onnx.gz', '.lagged.onnx.gz')
    shutil.copy(graph, folder / lagged)
    data = json.loads(path.read_text())
    data.update(
        schema_version=7,
        confirmed={
            'lag_s': 1.0,
            'source': 'lagged',
            'blend': blend,
            'graph': {**data['graph'], 'file': lagged},
        },
    )
    path.write_text(json.dumps(data))
    return path
