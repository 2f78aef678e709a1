# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The study's choices by name, as plain data: what a run's settings may say.

A training run's settings (:class:`~desk_ros.study.config.TrainConfig`) and the ``train``
command line take their choices and defaults from here, so that parsing them imports no
scikit-learn, joblib or onnx; the modules that act on a choice import its name from here too.
"""

from __future__ import annotations

__all__ = [
    'CLASSIFIERS',
    'CONFIRMED_LAGS',
    'DEFAULT_ONLINE',
    'DEPLOYABLE_FAMILIES',
    'NESTED_FAMILIES',
    'SERIES_CLASSIFIERS',
    'STUDY_CLASSIFIERS',
    'takes_series',
]

STUDY_CLASSIFIERS = ('rf', 'extra_trees', 'svm', 'mlp')  # the four the DESK study compares
# classifiers of resampled series: their rows are raw windows frame by frame (the 'raw' feature
# variant: whole segments, or the causal windows of nested selection), not FFT coefficients
SERIES_CLASSIFIERS = ('minirocket',)
CLASSIFIERS = (*STUDY_CLASSIFIERS, 'lightgbm', *SERIES_CLASSIFIERS)
# the families nested selection compares by default, and those a written model may use (the
# others are over the node's per-frame or footprint budget: study/grids.NESTED_GRID)
NESTED_FAMILIES = ('extra_trees', 'lightgbm')
DEPLOYABLE_FAMILIES = ('extra_trees',)

# Measured on unseen YuMi operators (the training report's decoding study and `make extras`): a 3 s
# window best of 1, 1.5 and 3 s; beside it an 8 s context of 4 coefficients, best of the contexts
# tried, and a 0.5 s window of 4 coefficients, best of the short windows tried
DEFAULT_ONLINE = {
    'variant': 'rfft_phase',
    'coefficients': 8,
    'window_seconds': 3.0,
    'extra_windows': ((8.0, 4), (0.5, 4)),
}

# the accuracy-latency table's lags (lag 0, the causal stream, is always beside them)
CONFIRMED_LAGS = (0.25, 0.5, 1.0, 2.0)


def takes_series(family: str) -> bool:
    """Return whether ``family`` classifies raw series (see SERIES_CLASSIFIERS)."""
    return family in SERIES_CLASSIFIERS
