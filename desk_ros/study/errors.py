# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The study's errors: experiments or models the given data cannot support."""

from __future__ import annotations

from desk_ros.errors import DeskError

__all__ = ['StudyError']


class StudyError(DeskError):
    """An experiment the data cannot support (too few subjects, no annotations, ...)."""
