# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The io layer's errors: files and bags that cannot be read or written."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from desk_ros.errors import DeskError

__all__ = ['DeskFormatError', 'InputError', 'output_folder', 'read_text']


class InputError(DeskError):
    """A file, folder or bag that cannot be used; the message names it."""


def output_folder(path: Path) -> Path:
    """Return ``path`` as a folder to write into, made if missing; refuse a file in its way."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f'{path}: is a file, not a folder to write into')
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f'{path}: cannot make the folder: {exc.strerror or exc}') from exc
    return path


class DeskFormatError(InputError):
    """Input that cannot be read; the message names the file and line."""

    def __init__(self, path: str, line: Optional[int], problem: str):
        where = f'{path}:{line}' if line is not None else str(path)
        super().__init__(f'{where}: {problem}')
        self.path = str(path)
        self.line = line
        self.problem = problem

    def __reduce__(self):
        """Pickle as its parts: an error raised in a worker of the engine comes back whole."""
        return type(self), (self.path, self.line, self.problem)


def read_text(path: Path) -> str:
    """Return a text file's contents (a byte-order mark is dropped); refuse it naming it."""
    try:
        return Path(path).read_text(encoding='utf-8-sig')
    except UnicodeDecodeError as exc:
        raise DeskFormatError(path, None, f'not UTF-8 text ({exc})') from exc
    except OSError as exc:
        raise DeskFormatError(path, None, f'cannot read: {exc.strerror or exc}') from exc
