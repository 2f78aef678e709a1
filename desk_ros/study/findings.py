# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What a training run's stages found, each stage filling its part (read by report and model)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

from desk_ros.study.alignment_study import AlignmentStudy
from desk_ros.study.choice import Setting
from desk_ros.study.confirmed_selection import ConfirmedStudy
from desk_ros.study.experiments import FoldResult
from desk_ros.study.online_study import StudyResult
from desk_ros.study.segment_study import SegmentStudy
from desk_ros.study.selection import NestedResult
from desk_ros.study.sequence_selection import SequenceNested

__all__ = ['Findings']


@dataclass
class Findings:
    """What the stages of a run found, each stage filling its part."""

    folds: list[FoldResult] = field(default_factory=list)
    decoding: list[StudyResult] = field(default_factory=list)
    nested: Optional[NestedResult] = None
    model_base: Optional[Setting] = None  # a written model's nested setting, on its subjects
    confirmed: Optional[ConfirmedStudy] = None
    segments: Optional[SegmentStudy] = None
    sequence_nested: Optional[SequenceNested] = None
    alignment: Optional[AlignmentStudy] = None  # its results are in folds
