# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The io layer's errors: files and bags that cannot be read or written."""

from __future__ import annotations

from typing import Optional

from desk_ros.errors import DeskError


class InputError(DeskError):
    """A file, folder or bag that cannot be used; the message names it."""


class DeskFormatError(InputError):
    """Input that cannot be read; the message names the file and line."""

    def __init__(self, path: str, line: Optional[int], problem: str):
        where = f'{path}:{line}' if line is not None else str(path)
        super().__init__(f'{where}: {problem}')
        self.path = str(path)
        self.line = line
        self.problem = problem
