# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What one training run does, as data: the ``train`` command line's options, typed.

Plain data: building or reading a :class:`TrainConfig` imports no scikit-learn, joblib or onnx
(its choices are named in :mod:`desk_ros.study.names`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Optional, get_args

from desk_ros.io.engine import Backend
from desk_ros.study.folds import FoldUnit
from desk_ros.study.names import (
    CONFIRMED_LAGS,
    DEFAULT_ONLINE,
    NESTED_FAMILIES,
    STUDY_CLASSIFIERS,
)

__all__ = [
    'DEFAULT_PROTOCOLS',
    'FitSettings',
    'MIRRORED',
    'MIRROR_CHOICES',
    'Mirror',
    'PROTOCOL_CHOICES',
    'TrainConfig',
    'TrainProtocol',
]

TrainProtocol = Literal[
    'sequence',
    'sequence-nested',
    'frame',
    'online',
    'decoding',
    'nested',
    'confirmed',
    'segments',
    'transfer',
    'alignment',
]
PROTOCOL_CHOICES: tuple[TrainProtocol, ...] = get_args(TrainProtocol)
# the study a run does unless told: every protocol but the alignment experiment (opt-in)
DEFAULT_PROTOCOLS: tuple[TrainProtocol, ...] = tuple(
    p for p in PROTOCOL_CHOICES if p != 'alignment'
)
# mirrored copies of the training trials (the other transfer direction): never, always, or as
# nested selection's inner folds choose
Mirror = Literal['off', 'on', 'choose']
MIRROR_CHOICES: tuple[Mirror, ...] = get_args(Mirror)
# whether nested selection's fits have the mirrored copies: each setting of --mirror
MIRRORED = {'off': (False,), 'on': (True,), 'choose': (False, True)}


@dataclass(frozen=True)
class FitSettings:
    """How every fit of a run is made: which frames are rows, the seed, the parallel work."""

    stride: int = 4  # frame-level rows use every stride-th reference-arm sample
    seed: int = 0
    jobs: int = 1  # joblib's n_jobs for the run's parallel fits (-1: every core)
    backend: Backend = 'loky'


@dataclass(frozen=True)
class TrainConfig:
    """What one training run does: the ``train`` command line's options as data."""

    data: Optional[Path] = None  # None: write synthetic YuMi recordings under out
    robot: Optional[str] = None
    topics: tuple[tuple[str, str], ...] = ()  # (input, topic) of bags, beside --robot's
    gripper_range: Optional[tuple[float, float]] = None  # of bags: closed, open
    vocabulary: Optional[Path] = None  # a label[,name] file: the classes in model order
    sim: Optional[Path] = None
    out: Path = Path('reports/train')
    model: Optional[Path] = None
    model_classifier: str = 'extra_trees'
    model_holdout: tuple[str, ...] = ()
    folds: FoldUnit = 'auto'  # what a held-out fold is: see desk_ros.study.folds
    mirror: Mirror = 'off'  # nested selection's fits and the written model (see MIRROR_CHOICES)
    classifiers: tuple[str, ...] = STUDY_CLASSIFIERS
    protocols: tuple[TrainProtocol, ...] = DEFAULT_PROTOCOLS
    nested_families: tuple[str, ...] = NESTED_FAMILIES
    confirmed_lags: tuple[float, ...] = CONFIRMED_LAGS
    jobs: int = -1
    backend: Backend = 'loky'
    repeats: int = 5
    stride: int = 4
    window: float = DEFAULT_ONLINE['window_seconds']
    extra_windows: tuple[tuple[float, int], ...] = DEFAULT_ONLINE['extra_windows']
    seed: int = 0
    data_note: str = ''
    synthetic_subjects: int = 4
    synthetic_trials: int = 3
    command: str = ''  # the command line that asked for the run ('' when called from Python)

    @property
    def fit_settings(self) -> FitSettings:
        """Return the run's fit settings."""
        return FitSettings(self.stride, self.seed, self.jobs, self.backend)

    def provenance(self) -> str:
        """Return how the run was asked for, for the report and the model card."""
        return self.command or f'desk_ros.study.run.train({self!r})'
