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

from desk_ros.features import FeatureSpec
from desk_ros.trial import SURGEME_NAMES, SURGEMES

FORMAT_VERSION = 1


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

    def __post_init__(self):
        if not self.channels:
            self.channels = self.spec.channels

    def predict_proba(self, features: np.ndarray) -> np.ndarray:
        """Class probabilities (n, len(classes)) in :attr:`classes` order."""
        proba = self.classifier.predict_proba(features)
        if proba.shape[1] == len(self.classes):
            return proba
        full = np.zeros((len(features), len(self.classes)))
        full[:, np.asarray(self.classifier.classes_, dtype=int)] = proba
        return full

    def save(self, path: Path) -> Path:
        """Write the joblib file and its model card beside it; returns the card's path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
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
             '', '## Features', '']
    lines += [f'- {key}: `{value}`' for key, value in spec.items()]
    lines += [f'- channels: {", ".join(bundle.channels)}', '', '## Classes', '']
    lines += [f'{i}. {c} ({SURGEME_NAMES.get(c, c)})' for i, c in enumerate(bundle.classes)]
    lines += ['', '## Metrics (held-out data, see the report for protocol)', '']
    lines += [f'- {key}: {value}' for key, value in bundle.metrics.items()] or ['- none recorded']
    lines += ['', '## Library versions', '']
    lines += [f'- {key}: {value}' for key, value in bundle.versions.items()]
    return '\n'.join(lines) + '\n'


def _minor(version: str) -> str:
    return '.'.join(version.split('.')[:2])


def load_bundle(path: Path, variant: Optional[str] = None, channels: Optional[tuple] = None,
                protocol: Optional[str] = None) -> ModelBundle:
    """Load a bundle and refuse it, saying why, if it does not fit the caller.

    ``variant``, ``channels`` and ``protocol``, when given, must equal the
    bundle's; scikit-learn, numpy and Python must match to the minor version
    the bundle was saved with (pickled models are not portable across them).
    """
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
    return bundle
