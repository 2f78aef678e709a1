"""ONNX export of a fitted classifier and single-threaded onnxruntime inference.

The export is stored gzip-compressed beside the joblib bundle
(``<name>.onnx.gz``): a 100-tree forest is about 30 MB as ONNX and 3 MB
compressed. Inputs are float32, which is also what scikit-learn's trees
compare against, so splits are taken identically.
"""
from __future__ import annotations

import gzip
import hashlib
from pathlib import Path

import numpy as np

INPUT_NAME = 'features'
OPSETS = {'': 17, 'ai.onnx.ml': 3}


def onnx_path(bundle_path: Path) -> Path:
    """Where the ONNX export of the bundle at ``bundle_path`` lives."""
    return Path(bundle_path).with_suffix('.onnx.gz')


def export(classifier, n_features: int, path: Path) -> str:
    """Convert ``classifier`` with skl2onnx, write it compressed to ``path``; returns its SHA-256."""
    from skl2onnx import to_onnx
    from skl2onnx.common.data_types import FloatTensorType

    options = {id(classifier): {'zipmap': False}}
    model = to_onnx(classifier, initial_types=[(INPUT_NAME, FloatTensorType([None, n_features]))],
                    options=options, target_opset=OPSETS)
    raw = model.SerializeToString()
    Path(path).write_bytes(gzip.compress(raw, compresslevel=6, mtime=0))
    return hashlib.sha256(raw).hexdigest()


class OnnxClassifier:
    """Class probabilities from an exported model, on one thread."""

    def __init__(self, path: Path, expected_sha256: str):
        import onnxruntime

        raw = gzip.decompress(Path(path).read_bytes())
        digest = hashlib.sha256(raw).hexdigest()
        if digest != expected_sha256:
            raise ValueError(f'{path}: its SHA-256 {digest[:12]}… is not the {expected_sha256[:12]}… '
                             'the bundle was saved with (the files do not belong together)')
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
        self.session = onnxruntime.InferenceSession(raw, options, providers=['CPUExecutionProvider'])
        self.output = next(o.name for o in self.session.get_outputs() if o.name == 'probabilities')

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Probabilities (n, classes of the fitted model) of float features (n, d)."""
        x = np.ascontiguousarray(features, dtype=np.float32)
        return self.session.run([self.output], {INPUT_NAME: x})[0]
