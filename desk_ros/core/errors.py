# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The core's errors: a model file or a request the core cannot use."""

from __future__ import annotations

from desk_ros.errors import DeskError

__all__ = ['CoreError', 'ModelError', 'SegmentEventError']


class CoreError(DeskError):
    """Something the core cannot use; the message names it and says why."""


class ModelError(CoreError):
    """A model that cannot be used; the message names the file and says why."""


class SegmentEventError(CoreError):
    """A segment event's JSON that cannot be read; the message names the field and why."""
