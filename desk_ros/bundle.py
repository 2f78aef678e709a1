"""Model bundles: a fitted classifier with everything needed to feed it right.

A bundle is a joblib file beside a human-readable model card (``.md``).
Loading checks that the bundle's feature variant, channels and library
versions match what the caller runs, and says what differs when not.
"""
from __future__ import annotations

import datetime
import platform
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import joblib
import numpy as np
import scipy
import sklearn

from desk_ros.classifiers import class_probabilities
from desk_ros.decoder import TaskModel
from desk_ros.features import FeatureSpec
from desk_ros.onnx_model import OnnxClassifier, export, onnx_path
from desk_ros.trial import SURGEME_NAMES, SURGEMES

FORMAT_VERSION = 3   # 2: FeatureSpec gained the context window; 3: it became extra_windows


class BundleMismatch(ValueError):
    """A bundle that cannot be used by this caller; the message says why."""


def library_versions() -> dict:
    """Versions of the libraries a pickled model depends on."""
    return {'python': platform.python_version(), 'numpy': np.__version__,
            'scipy': scipy.__version__, 'scikit-learn': sklearn.__version__,
            'joblib': joblib.__version__}


@dataclass
class ModelBundle:
    """A classifier, its feature spec, class names and provenance."""

    classifier: object
    classifier_name: str
    protocol: str
    spec: FeatureSpec
    classes: tuple = SURGEMES
    channels: tuple = ()
    reference_arm: str = 'left'
    data_source: str = ''
    data_fingerprint: str = ''
    metrics: dict = field(default_factory=dict)
    versions: dict = field(default_factory=library_versions)
    created: str = field(default_factory=lambda: datetime.datetime.now(datetime.timezone.utc)
                         .isoformat(timespec='seconds'))
    command: str = ''
    format_version: int = FORMAT_VERSION
    task_model: Optional[TaskModel] = None   # surgeme order and durations, for causal decoding
    onnx_sha256: str = ''          # of the ONNX export beside the joblib file; '' when there is none
    onnx_note: str = ''            # why there is no export, when there is none

    def __post_init__(self):
        if not self.channels:
            self.channels = self.spec.channels
        self._onnx = None
        self.warnings = []

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop('_onnx', None)
        state.pop('warnings', None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        self._onnx = None
        self.warnings = []

    @property
    def backend(self) -> str:
        """'onnxruntime' when the ONNX export runs the model, else 'scikit-learn'."""
        return 'onnxruntime' if self._onnx is not None else 'scikit-learn'

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Class probabilities (n, len(classes)) in :attr:`classes` order."""
        model = self._onnx if self._onnx is not None else self.classifier
        return class_probabilities(model.predict_proba(features), self.classifier.classes_, len(self.classes))

    def save(self, path: Path, with_onnx: bool = True) -> Path:
        """Write the joblib file, its ONNX export and model card beside it; returns the card's path.

        When the classifier cannot be exported the reason goes into the card
        and the bundle runs through scikit-learn.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.onnx_sha256, self.onnx_note = '', '' if with_onnx else 'export not requested'
        stale = onnx_path(path)
        if stale.exists():
            stale.unlink()
        if with_onnx:
            try:
                self.onnx_sha256 = export(self.classifier, self.spec.size, stale)
            except Exception as exc:  # skl2onnx raises many types for unsupported models
                self.onnx_note = f'ONNX export failed: {type(exc).__name__}: {exc}'
        joblib.dump(self, path, compress=3)
        card = path.with_suffix('.md')
        card.write_text(model_card(self, path.name), encoding='utf-8')
        return card


def model_card(bundle: ModelBundle, file_name: str) -> str:
    """The human-readable description of a bundle."""
    spec = bundle.spec.to_dict()
    lines = [f'# Model card: {file_name}', '',
             f'- classifier: `{bundle.classifier_name}` ({type(bundle.classifier).__name__})',
             f'- protocol: `{bundle.protocol}`',
             f'- data source: {bundle.data_source}',
             f'- data fingerprint: `{bundle.data_fingerprint}`',
             f'- created: {bundle.created}',
             f'- reproduce with: `{bundle.command}`' if bundle.command else '- reproduce with: (not recorded)',
             f'- reference arm (classification trigger): {bundle.reference_arm}',
             (f'- fast path: `{onnx_path(Path(file_name)).name}` (ONNX, sha256 `{bundle.onnx_sha256[:16]}`), '
              'run by onnxruntime on one thread' if bundle.onnx_sha256
              else f'- fast path: none ({bundle.onnx_note}); predictions run through scikit-learn'),
             '', '## Features', '']
    lines += [f'- {key}: `{value}`' for key, value in spec.items()]
    lines += [f'- channels: {", ".join(bundle.channels)}', '', '## Classes', '']
    lines += [f'{i}. {c} ({SURGEME_NAMES.get(c, c)})' for i, c in enumerate(bundle.classes)]
    lines += ['', '## Task model (causal decoding)', '']
    lines += bundle.task_model.describe(bundle.classes) if bundle.task_model is not None else ['- none']
    lines += ['', '## Metrics (held-out data, see the report for protocol)', '']
    lines += [f'- {key}: {value}' for key, value in bundle.metrics.items()] or ['- none recorded']
    lines += ['', '## Library versions', '']
    lines += [f'- {key}: {value}' for key, value in bundle.versions.items()]
    return '\n'.join(lines) + '\n'


def _minor(version: str) -> str:
    return '.'.join(version.split('.')[:2])


def load_bundle(path: Path, variant: Optional[str] = None, channels: Optional[tuple] = None,
                protocol: Optional[str] = None, backend: str = 'auto') -> ModelBundle:
    """Load a bundle and refuse it, saying why, if it does not fit the caller.

    ``variant``, ``channels`` and ``protocol``, when given, must equal the
    bundle's; scikit-learn, numpy and Python must match to the minor version
    the bundle was saved with (pickled models are not portable across them).
    ``backend``: 'auto' runs the ONNX export when there is one and falls back
    to scikit-learn with a message in ``bundle.warnings``; 'onnx' requires
    it; 'sklearn' ignores it.
    """
    if backend not in ('auto', 'onnx', 'sklearn'):
        raise ValueError(f"backend must be 'auto', 'onnx' or 'sklearn', not {backend!r}")
    path = Path(path)
    if not path.is_file():
        raise BundleMismatch(f'{path}: no such model bundle')
    try:
        bundle = joblib.load(path)
    except Exception as exc:  # unpickling errors have many types
        raise BundleMismatch(f'{path}: not a readable model bundle ({type(exc).__name__}: {exc})') from exc
    if not isinstance(bundle, ModelBundle):
        raise BundleMismatch(f'{path}: holds a {type(bundle).__name__}, not a desk_ros ModelBundle')
    problems = []
    if bundle.format_version != FORMAT_VERSION:
        problems.append(f'bundle format {bundle.format_version}, this desk_ros reads {FORMAT_VERSION}')
    current = library_versions()
    for lib in ('python', 'numpy', 'scikit-learn'):
        saved = bundle.versions.get(lib, '?')
        if _minor(saved) != _minor(current[lib]):
            problems.append(f'{lib} {saved} at training, {current[lib]} here')
    if variant is not None and bundle.spec.variant != variant:
        problems.append(f'feature variant {bundle.spec.variant!r}, caller computes {variant!r}')
    if channels is not None and tuple(bundle.channels) != tuple(channels):
        problems.append(f'channels {list(bundle.channels)}, caller provides {list(channels)}')
    if protocol is not None and bundle.protocol != protocol:
        problems.append(f'protocol {bundle.protocol!r}, caller needs {protocol!r}')
    if problems:
        raise BundleMismatch(f'{path}: cannot use this bundle: ' + '; '.join(problems))
    if backend != 'sklearn':
        _attach_onnx(bundle, path, required=backend == 'onnx')
    return bundle


def _attach_onnx(bundle: ModelBundle, path: Path, required: bool) -> None:
    exported = onnx_path(path)
    if not bundle.onnx_sha256:
        reason = f'{path.name} has no ONNX export ({bundle.onnx_note or "saved before exports existed"})'
    elif not exported.is_file():
        reason = f'{exported} is missing'
    else:
        try:
            bundle._onnx = OnnxClassifier(exported, bundle.onnx_sha256)
            return
        except ImportError as exc:
            reason = f'onnxruntime is not installed ({exc})'
        except ValueError as exc:
            if required:
                raise BundleMismatch(str(exc)) from exc
            reason = str(exc)
    if required:
        raise BundleMismatch(f'{path}: no ONNX fast path: {reason}')
    bundle.warnings.append(f'running through scikit-learn (slow per frame): {reason}')
