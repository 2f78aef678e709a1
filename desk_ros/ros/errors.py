# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ros layer's errors: a node or a replay asked to run with settings it cannot use."""

from __future__ import annotations

from desk_ros.errors import DeskError

__all__ = ['NodeError']


class NodeError(DeskError):
    """A parameter or request the node or a live replay cannot run with, named in the message."""
