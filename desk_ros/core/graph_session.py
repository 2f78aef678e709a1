# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ONNX graph of a model, run by onnxruntime: class probabilities of feature rows.

Needs numpy and onnxruntime only; nothing here unpickles.
"""

from __future__ import annotations

import ctypes
import threading
from typing import Protocol

import numpy as np

from desk_ros.core.errors import ModelError
from desk_ros.core.fields import shorten
from desk_ros.core.manifest import GraphFile

__all__ = ['OnnxPredictor', 'Predictor', 'class_probabilities', 'return_freed_heap']


class Predictor(Protocol):
    """Anything that maps feature rows (n, d) to class probabilities (n, classes)."""

    def predict_proba(self, features: np.ndarray) -> np.ndarray: ...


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

    def __init__(
        self, onnx: bytes, graph: GraphFile, *, n_features: int, n_classes: int, where: str
    ):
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
                f'{shorten(str(exc))}'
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
                f'{shorten(str(exc))}'
            ) from exc
        if probe.shape != (2, len(self.class_indices)):
            raise ModelError(
                f'{where}: the graph answers {probe.shape[1:]} probabilities per row, the '
                f'manifest names {len(self.class_indices)} classes'
            )
        # one row at a time (the recognizer's every frame): the row and its probabilities bound
        # once to buffers of this predictor, which saves the run() wrapper's work per call
        self._row = np.zeros((1, n_features), np.float32)
        self._row_probabilities = np.zeros((1, len(self.class_indices)), np.float32)
        self._row_values = [
            onnxruntime.OrtValue.ortvalue_from_numpy(a)  # they share the arrays' memory
            for a in (self._row, self._row_probabilities)
        ]
        self._row_binding = self.session.io_binding()
        self._row_binding.bind_ortvalue_input(self.input_name, self._row_values[0])
        self._row_binding.bind_ortvalue_output(self.output, self._row_values[1])
        self._row_lock = threading.Lock()  # the buffers serve one call at a time

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Probabilities (n, classes of the manifest) of feature rows (n, d)."""
        if np.shape(features) == self._row.shape:
            with self._row_lock:
                self._row[...] = features
                self.session.run_with_iobinding(self._row_binding)
                proba = self._row_probabilities.copy()
        else:
            x = np.ascontiguousarray(features, dtype=np.float32)
            proba = self.session.run([self.output], {self.input_name: x})[0]
        return (
            proba
            if self.all_classes_in_order
            else class_probabilities(proba, self.class_indices, self.n_classes)
        )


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
