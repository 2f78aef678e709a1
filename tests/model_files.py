# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Real model files for tests: small forests written through the training side's writer."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np

from desk_ros.core.decoder import TaskModel
from desk_ros.core.features import FeatureSpec
from desk_ros.core.model import RecognitionModel
from desk_ros.core.trial import classes_of
from desk_ros.study.classifiers import make_classifier, single_threaded
from desk_ros.study.model_export import input_envelope, write_model


def forest_model(
    spec: FeatureSpec,
    path: Path,
    trials: list,
    task_model: Optional[TaskModel] = None,
    protocol: str = 'online',
) -> RecognitionModel:
    """Fit a real forest over ``spec`` to random rows (labels mean nothing), at ``path``."""
    rng = np.random.default_rng(0)
    rows = rng.normal(size=(70, spec.size))
    estimator = single_threaded(make_classifier('extra_trees').fit(rows, np.arange(70) % 7))
    return write_model(
        path,
        estimator,
        'extra_trees',
        protocol,
        spec,
        'left',
        task_model,
        input_envelope(trials, spec),
        {'note': 'unit test, random rows'},
        {'data_source': 'unit test'},
        rows,
        classes=classes_of(trials),
    )
