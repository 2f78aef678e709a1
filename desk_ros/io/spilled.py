# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Named arrays kept on disk, not in memory, while a run needs them: a mapping read on demand.

Nested selection makes every fit's held-out probabilities, needs each until its decodings are
scored and publishes from a few afterwards; held in memory they grow with the fits times the
frames (645 MB for the default grid at 300 synthetic trials). :class:`SpilledArrays` writes each
value as it comes to a temporary folder (``TMPDIR``'s) and reads it back when asked, exactly
(``.npy``, lossless); the folder goes when the mapping does. A folder that cannot be made,
written or read back is an :class:`~desk_ros.io.errors.InputError` naming it.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterator, Mapping
import itertools
from pathlib import Path
import tempfile
from typing import Optional

import numpy as np

from desk_ros.io.errors import InputError

__all__ = ['SpilledArrays']


class SpilledArrays(Mapping):
    """A mapping of keys to ``{name: array}``, each value in a file of its own until read."""

    def __init__(self, prefix: str = 'desk_ros_', *, parent: Optional[Path] = None) -> None:
        """Make the folder under ``parent`` (default: the temporary folder, ``TMPDIR``'s)."""
        try:
            self._folder = tempfile.TemporaryDirectory(
                prefix=prefix, dir=parent, ignore_cleanup_errors=True
            )
        except OSError as exc:
            where = parent or tempfile.gettempdir()
            raise InputError(
                f'{where}: cannot make a temporary folder (TMPDIR): {exc.strerror or exc}'
            ) from exc
        self._files: dict[Hashable, tuple[Path, tuple[str, ...]]] = {}
        self._numbers = itertools.count()

    @property
    def folder(self) -> Path:
        """The temporary folder the values are in."""
        return Path(self._folder.name)

    def put(self, key: Hashable, arrays: dict[str, np.ndarray]) -> None:
        """Write ``arrays`` under ``key`` (a key written again is replaced)."""
        path = self.folder / f'{next(self._numbers)}.npz'
        try:
            np.savez(path, *arrays.values())
        except OSError as exc:
            path.unlink(missing_ok=True)
            raise InputError(f'{path}: cannot write: {exc.strerror or exc}') from exc
        if key in self._files:
            self._files[key][0].unlink()
        self._files[key] = (path, tuple(arrays))

    def __getitem__(self, key: Hashable) -> dict[str, np.ndarray]:
        path, names = self._files[key]
        try:
            with np.load(path) as stored:
                return {name: stored[f'arr_{i}'] for i, name in enumerate(names)}
        except OSError as exc:
            raise InputError(f'{path}: cannot read back: {exc.strerror or exc}') from exc

    def __iter__(self) -> Iterator[Hashable]:
        return iter(self._files)

    def __len__(self) -> int:
        return len(self._files)
