# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""MiniRocket (Dempster, Schmidt and Webb, KDD 2021): convolutional features of short series.

A transform for the sequence-wise rows (each annotated segment resampled to a fixed number of
frames): 84 fixed kernels of length 9 (six weights -1, three weights 2), each at a few
dilations and over a random subset of the channels; each convolution output, less a bias
taken at a quantile of the output on a training example, gives one feature, the proportion
of positive values (PPV). A ridge classifier on the features completes the classifier
(:func:`minirocket_classifier`). Written from the paper; the settings are the paper's defaults
(about 10 000 features, a ridge penalty chosen by leave-one-out on the training rows), none
tuned on this data.
"""

from __future__ import annotations

from itertools import combinations
from typing import TYPE_CHECKING, Optional

import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin, TransformerMixin
from sklearn.linear_model import RidgeClassifierCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from desk_ros.study.errors import StudyError

__all__ = [
    'GOLDEN',
    'KERNELS',
    'KERNEL_LENGTH',
    'MAX_DILATIONS_PER_KERNEL',
    'MiniRocket',
    'MiniRocketClassifier',
    'PREDICT_BATCH',
    'TIE_MARGIN',
    'onnx_graph',
]

if TYPE_CHECKING:
    import onnx

KERNEL_LENGTH = 9
# the three positions of weight 2 of each of the 84 kernels
KERNELS = np.array(list(combinations(range(KERNEL_LENGTH), 3)))
MAX_DILATIONS_PER_KERNEL = 32
GOLDEN = (np.sqrt(5.0) + 1.0) / 2.0
# each bias sits this far (relative) above its quantile: a stretch of constant input (a window's
# held first sample, a gripper at rest) repeats a training output exactly, and an output equal
# to its bias must compare the same in float64 (here) and float32 (the ONNX graph)
TIE_MARGIN = 1e-4
PREDICT_BATCH = 4096  # rows transformed at once when predicting (10 000 features each)


class MiniRocket(TransformerMixin, BaseEstimator):
    """Map series (rows of length x ``channels`` values, frame by frame) to PPV features."""

    def __init__(self, channels: int, features: int = 10_000, seed: int = 0):
        self.channels = channels
        self.features = features
        self.seed = seed

    def _series(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] % self.channels:
            raise StudyError(
                f'expected rows of length x {self.channels} channels, got shape {x.shape}'
            )
        return x.reshape(len(x), -1, self.channels).swapaxes(1, 2)  # (n, channels, length)

    def fit(self, x: np.ndarray, y: Optional[np.ndarray] = None) -> MiniRocket:
        """Choose dilations, channel subsets and biases from the training rows ``x``."""
        series = self._series(x)
        length = series.shape[2]
        rng = np.random.default_rng(self.seed)
        per_kernel = max(1, self.features // len(KERNELS))
        # dilations spaced exponentially from 1 to where the kernel spans the series
        top = np.log2(max((length - 1) / (KERNEL_LENGTH - 1), 1.0))
        grid = np.floor(
            2 ** np.linspace(0, top, min(per_kernel, MAX_DILATIONS_PER_KERNEL))
        ).astype(int)
        self.dilations_, counts = np.unique(grid, return_counts=True)
        # biases per (dilation, kernel): as many as that dilation's share of the features
        self.biases_per_ = counts * per_kernel // counts.sum()
        self.biases_per_[-1] += per_kernel - self.biases_per_.sum()
        combos = len(self.dilations_) * len(KERNELS)
        most = min(self.channels, KERNEL_LENGTH)
        sizes = np.floor(2 ** rng.uniform(0, np.log2(most + 1), combos)).astype(int)
        self.channel_sets_ = [
            np.sort(rng.choice(self.channels, size, replace=False)) for size in sizes
        ]
        examples = rng.integers(0, len(series), combos)
        self.biases_ = []
        quantile_index = 0
        for d_index, dilation in enumerate(self.dilations_):
            first = d_index * len(KERNELS)
            # each combination's example row, shifted: (9, kernels, channels, length)
            taps = _taps(series[examples[first : first + len(KERNELS)]], dilation)
            for k in range(len(KERNELS)):
                n = self.biases_per_[d_index]
                quantiles = ((np.arange(quantile_index, quantile_index + n) + 1) * GOLDEN) % 1
                quantile_index += n
                out = _convolve(taps[:, k : k + 1], KERNELS[k], self.channel_sets_[first + k])
                biases = np.quantile(out[0], quantiles)
                self.biases_.append(biases + TIE_MARGIN * (1.0 + np.abs(biases)))
        return self

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Return the PPV features of each row of ``x``."""
        series = self._series(x)
        columns = []
        for d_index, dilation in enumerate(self.dilations_):
            taps = _taps(series, dilation)
            padding = (KERNEL_LENGTH - 1) * dilation // 2
            for k in range(len(KERNELS)):
                combo = d_index * len(KERNELS) + k
                out = _convolve(taps, KERNELS[k], self.channel_sets_[combo])
                # every other combination is scored without the padded ends (as the paper does)
                if combo % 2 and out.shape[1] > 2 * padding:
                    out = out[:, padding : out.shape[1] - padding]
                biases = self.biases_[combo]
                columns.append((out[:, None, :] > biases[None, :, None]).mean(axis=2))
        return np.concatenate(columns, axis=1)


def _taps(series: np.ndarray, dilation: int) -> np.ndarray:
    """Return the series shifted by each kernel position at ``dilation``, zero-padded.

    The shape is (9, rows, channels, length).
    """
    n, c, length = series.shape
    half = (KERNEL_LENGTH - 1) // 2
    pad = half * dilation
    padded = np.zeros((n, c, length + 2 * pad))
    padded[:, :, pad : pad + length] = series
    return np.stack(
        [padded[:, :, i * dilation : i * dilation + length] for i in range(KERNEL_LENGTH)]
    )


def _convolve(taps: np.ndarray, kernel: np.ndarray, channels: np.ndarray) -> np.ndarray:
    """Return the convolution with weights -1, 2 at ``kernel``, summed over ``channels``."""
    summed = taps[:, :, channels].sum(axis=2)  # (9, n, l)
    return -summed.sum(axis=0) + 3.0 * summed[kernel].sum(axis=0)


class MiniRocketClassifier(ClassifierMixin, BaseEstimator):
    """MiniRocket features, standardised, and a ridge classifier (penalty by leave-one-out).

    ``predict_proba`` is the softmax of the ridge scores: it ranks the classes as ``predict``
    does, for the order decoding of the sequence-wise study, but it is not calibrated.
    """

    def __init__(self, channels: int, seed: int = 0):
        self.channels = channels
        self.seed = seed

    def fit(self, x: np.ndarray, y: np.ndarray) -> MiniRocketClassifier:
        self.pipeline_ = make_pipeline(
            MiniRocket(self.channels, seed=self.seed),
            StandardScaler(),
            RidgeClassifierCV(alphas=np.logspace(-3, 3, 10)),
        ).fit(x, y)
        self.classes_ = self.pipeline_.classes_
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        return self.classes_[self._scores(x).argmax(axis=1)]

    def predict_proba(self, x: np.ndarray) -> np.ndarray:
        scores = self._scores(x)
        scores = np.exp(scores - scores.max(axis=1, keepdims=True))
        return scores / scores.sum(axis=1, keepdims=True)

    def _scores(self, x: np.ndarray) -> np.ndarray:
        """Return the ridge scores, rows in parts (the features of each part are held at once)."""
        return np.concatenate(
            [
                np.atleast_2d(self.pipeline_.decision_function(x[i : i + PREDICT_BATCH]))
                for i in range(0, max(len(x), 1), PREDICT_BATCH)
            ]
        )


def onnx_graph(
    classifier: MiniRocketClassifier,
    n_features: int,
    *,
    input_name: str,
    output_name: str,
    opset: int,
) -> onnx.ModelProto:
    """Return the ONNX graph of a fitted classifier: float32 rows in, its probabilities out.

    Per dilation one convolution computes the 84 kernels over their channel subsets (weight 0
    for a channel left out); every output is compared with each of its kernel's biases, and a
    product with two rows of time weights averages the comparisons over time, over the whole
    window or without the padded ends (every other combination, as :meth:`MiniRocket.transform`
    does). The standardisation is folded into the ridge's weights; a softmax of the scores gives
    :meth:`MiniRocketClassifier.predict_proba`.
    """
    from onnx import TensorProto, checker, helper, numpy_helper

    rocket, scaler, ridge = (step for _, step in classifier.pipeline_.steps)
    channels = rocket.channels
    length = n_features // channels
    if length * channels != n_features:
        raise StudyError(f'{n_features} features are not whole frames of {channels} channels')
    if np.ndim(ridge.coef_) != 2:
        raise StudyError('the graph is written for three or more classes (one score per class)')
    nodes, initializers = [], []

    def constant(name: str, value: np.ndarray) -> str:
        initializers.append(numpy_helper.from_array(np.asarray(value), name))
        return name

    nodes += [
        helper.make_node(
            'Reshape',
            [input_name, constant('frames_shape', np.array([-1, length, channels], np.int64))],
            ['frames'],
        ),
        helper.make_node('Transpose', ['frames'], ['series'], perm=[0, 2, 1]),
    ]
    parts = []
    for d_index, dilation in enumerate(int(d) for d in rocket.dilations_):
        combos = d_index * len(KERNELS) + np.arange(len(KERNELS))
        weights = np.zeros((len(KERNELS), channels, KERNEL_LENGTH), np.float32)
        for k, combo in enumerate(combos):
            weights[k, rocket.channel_sets_[combo]] = -1.0
            weights[k, rocket.channel_sets_[combo][:, None], KERNELS[k]] = 2.0
        # one dilation's combinations have as many biases each
        biases = np.stack([rocket.biases_[c] for c in combos]).astype(np.float32)
        half = (KERNEL_LENGTH - 1) // 2 * dilation
        # row 0 averages over the whole window, row 1 without the padded ends
        over_time = np.full((2, length), 1.0 / length, np.float32)
        if length > 2 * half:
            over_time[1] = 0.0
            over_time[1, half : length - half] = 1.0 / (length - 2 * half)
        # the row each feature takes: its combination's parity
        rows = np.zeros((2, biases.size), np.float32)
        rows[combos.repeat(biases.shape[1]) % 2, np.arange(biases.size)] = 1.0
        d = f'd{dilation}'
        nodes += [
            helper.make_node(
                'Conv',
                ['series', constant(f'{d}_kernels', weights)],
                [f'{d}_conv'],
                dilations=[dilation],
                pads=[half, half],
                kernel_shape=[KERNEL_LENGTH],
            ),
            # (rows, time, kernel, 1) against (kernel, bias): each comparison runs over biases
            helper.make_node('Transpose', [f'{d}_conv'], [f'{d}_by_time'], perm=[0, 2, 1]),
            helper.make_node(
                'Unsqueeze',
                [f'{d}_by_time', constant(f'{d}_axis', np.array([3], np.int64))],
                [f'{d}_outputs'],
            ),
            helper.make_node(
                'Greater', [f'{d}_outputs', constant(f'{d}_biases', biases)], [f'{d}_positive']
            ),
            helper.make_node('Cast', [f'{d}_positive'], [f'{d}_ones'], to=TensorProto.FLOAT),
            helper.make_node(
                'Reshape',
                [
                    f'{d}_ones',
                    constant(f'{d}_flat', np.array([0, length, biases.size], np.int64)),
                ],
                [f'{d}_flat_ones'],
            ),
            helper.make_node(
                'MatMul', [constant(f'{d}_over_time', over_time), f'{d}_flat_ones'], [f'{d}_both']
            ),
            helper.make_node('Mul', [f'{d}_both', constant(f'{d}_rows', rows)], [f'{d}_picked']),
            helper.make_node(
                'ReduceSum',
                [f'{d}_picked', constant(f'{d}_row_axis', np.array([1], np.int64))],
                [f'{d}_ppv'],
                keepdims=0,
            ),
        ]
        parts.append(f'{d}_ppv')
    # standardise then score: (x - mean) / scale @ coef.T + intercept
    coef = ridge.coef_ / scaler.scale_
    intercept = ridge.intercept_ - coef @ scaler.mean_
    nodes += [
        helper.make_node('Concat', parts, ['ppv'], axis=1),
        helper.make_node(
            'Gemm',
            [
                'ppv',
                constant('ridge_weights', coef.T.astype(np.float32)),
                constant('ridge_intercept', intercept.astype(np.float32)),
            ],
            ['scores'],
        ),
        helper.make_node('Softmax', ['scores'], [output_name], axis=1),
    ]
    graph = helper.make_graph(
        nodes,
        'minirocket',
        [helper.make_tensor_value_info(input_name, TensorProto.FLOAT, [None, n_features])],
        [
            helper.make_tensor_value_info(
                output_name, TensorProto.FLOAT, [None, len(ridge.classes_)]
            )
        ],
        initializers,
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid('', opset)])
    checker.check_model(model, full_check=True)
    return model
