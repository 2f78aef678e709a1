# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The classifiers the study compares, with the settings this project uses, and their fit."""

from __future__ import annotations

from contextlib import nullcontext

from joblib import parallel_config
import numpy as np
from sklearn.base import ClassifierMixin
from sklearn.calibration import CalibratedClassifierCV
from sklearn.ensemble import ExtraTreesClassifier, RandomForestClassifier
from sklearn.neural_network import MLPClassifier
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC

from desk_ros.core.frames import FEATURE_CHANNELS
from desk_ros.core.graph_session import class_probabilities
from desk_ros.study.dataset import Dataset
from desk_ros.study.errors import StudyError
from desk_ros.study.names import CLASSIFIERS

__all__ = [
    'EXTRA_TREES',
    'LAGGED_EXTRA_TREES',
    'MAX_TRAIN_ROWS',
    'SklearnPredictor',
    'capped_fits',
    'fit',
    'make_classifier',
    'make_estimator',
    'single_threaded',
]

# Fits whose cost grows with the square of the rows train on at most this many random rows
# (said in the report): SVM's kernel, and MiniRocket's leave-one-out ridge over 10,000 features
# (with fewer rows than features it solves on the rows' Gram matrix). What the cap bought and
# cost, side by side: docs/results/history/benchmark_2026-12-25.md.
MAX_TRAIN_ROWS = {'svm': 4000, 'minirocket': 4000}
EXTRA_TREES = 60
# A confirmed label's lagged classifier (extra trees) is a second graph in the node: 30 trees
# with leaves of 8 or more rows hold a fifth of the 60-tree forest's nodes. Fixed before the
# nested run from a plain leave-one-subject-out look on the YuMi trials at lag 1 s, lagged +
# smoothed (60 trees / leaf 2: 84.8 %, 30 / 8: 84.8 %, 20 / 16: 84.4 %, 10 / 32: 84.0 %; the
# same subjects, so the nested table is not independent of this size):
# docs/results/history/results_confirmed.md
LAGGED_EXTRA_TREES = {'n_estimators': 30, 'min_samples_leaf': 8}


def capped_fits() -> str:
    """Return the report's words for :data:`MAX_TRAIN_ROWS` ('svm trains on at most ...')."""
    return '; '.join(
        f'{name} trains on at most {cap} random rows' for name, cap in MAX_TRAIN_ROWS.items()
    )


def make_classifier(
    name: str, seed: int = 0, n_jobs: int = 2, *, lagged: bool = False
) -> ClassifierMixin:
    """Return a fresh, unfitted classifier; trees use ``n_jobs`` to train.

    ``lagged``: the size a confirmed label's lagged classifier is trained at (extra trees:
    :data:`LAGGED_EXTRA_TREES`; the other families as they are).
    """
    if name == 'rf':
        return RandomForestClassifier(
            n_estimators=100, min_samples_leaf=2, n_jobs=n_jobs, random_state=seed
        )
    if name == 'extra_trees':
        # 60 trees, not 100: the shipped model's node then stays under 150 MB resident (README,
        # Benchmark); leave-one-subject-out decoded frame accuracy 82.57 % against 82.69 % (mean of
        # three seeds)
        size = (
            LAGGED_EXTRA_TREES if lagged else {'n_estimators': EXTRA_TREES, 'min_samples_leaf': 2}
        )
        return ExtraTreesClassifier(**size, n_jobs=n_jobs, random_state=seed)
    if name == 'svm':
        # probabilities through calibration (SVC(probability=True) is deprecated in scikit-learn
        # 1.9)
        return make_pipeline(
            StandardScaler(),
            CalibratedClassifierCV(SVC(C=10.0, random_state=seed), cv=3, ensemble=False),
        )
    if name == 'mlp':
        return make_pipeline(
            StandardScaler(),
            MLPClassifier(
                hidden_layer_sizes=(256,), max_iter=500, early_stopping=True, random_state=seed
            ),
        )
    if name == 'lightgbm':
        from lightgbm import LGBMClassifier  # the training side only

        # gradient-boosted trees, sized to train in seconds on the online rows; deterministic and
        # row-wise so that a fit gives the same trees on any number of threads
        return LGBMClassifier(
            n_estimators=150,
            learning_rate=0.1,
            num_leaves=15,
            min_child_samples=20,
            subsample=0.8,
            subsample_freq=1,
            colsample_bytree=0.3,
            reg_lambda=1.0,
            n_jobs=n_jobs,
            random_state=seed,
            deterministic=True,
            force_row_wise=True,
            verbose=-1,
        )
    if name == 'minirocket':
        from desk_ros.study.minirocket import MiniRocketClassifier

        return MiniRocketClassifier(len(FEATURE_CHANNELS), seed)
    raise StudyError(f'unknown classifier {name!r}; known: {", ".join(CLASSIFIERS)}')


def make_estimator(
    families: tuple[str, ...], seed: int = 0, n_jobs: int = 2, *, lagged: bool = False
) -> ClassifierMixin:
    """Return one family's classifier, or the mean of several families' probabilities."""
    if len(families) == 1:
        return make_classifier(families[0], seed, n_jobs, lagged=lagged)
    from sklearn.ensemble import VotingClassifier

    members = [(name, make_classifier(name, seed, n_jobs, lagged=lagged)) for name in families]
    return VotingClassifier(members, voting='soft', flatten_transform=False)


def single_threaded(model: ClassifierMixin) -> ClassifierMixin:
    """Set the model to predict on one thread (per-row calls are slower with more)."""
    for estimator in [model, *getattr(model, 'estimators_', [])]:
        if hasattr(estimator, 'n_jobs'):
            estimator.set_params(n_jobs=1)
    return model


def fit(
    classifier: str, train: Dataset, *, seed: int, n_jobs: int = 2, lagged: bool = False
) -> tuple[ClassifierMixin, int]:
    """Fit ``classifier`` on ``train``, subsampled where :data:`MAX_TRAIN_ROWS` says.

    ``lagged``: at a lagged classifier's size (:func:`make_classifier`). The model trains on
    ``n_jobs`` and comes back predicting on one thread: a forest's threads add its trees'
    probabilities in the order they finish, which moved a tie's label between two runs of
    the same fit (one frame in 1,109 of the synthetic study's rf fold of S4).
    """
    rows = np.arange(len(train))
    cap = MAX_TRAIN_ROWS.get(classifier)
    if cap is not None and len(rows) > cap:
        rows = np.random.default_rng(seed).choice(rows, cap, replace=False)
    model = make_classifier(classifier, seed, n_jobs, lagged=lagged)
    # n_jobs 1: the trees grow here, also where joblib would hand them on (a Dask worker's
    # nested calls go back to the cluster)
    with parallel_config(backend='sequential') if n_jobs == 1 else nullcontext():
        model.fit(train.features[rows], train.labels[rows])
    return single_threaded(model), len(rows)


class SklearnPredictor:
    """A fitted scikit-learn classifier as a :class:`desk_ros.core.model.Predictor`.

    For comparisons with the ONNX graph (benchmark, tests) only: the
    recognizer loads models from their files, which never hold an estimator.
    """

    def __init__(self, estimator: ClassifierMixin, n_classes: int):
        self.estimator, self.n_classes = estimator, n_classes

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        return class_probabilities(
            self.estimator.predict_proba(features), self.estimator.classes_, self.n_classes
        )
