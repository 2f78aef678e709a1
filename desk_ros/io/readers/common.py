# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Line-level parsing shared by every DESK reader."""

from __future__ import annotations

from pathlib import Path
import re
from typing import Callable, Iterator, Optional

import numpy as np

from desk_ros.core.gaps import count_gaps
from desk_ros.core.trial import ArmSeries, LoadReport
from desk_ros.io.errors import DeskFormatError, read_text

__all__ = [
    'ROTATION_TOLERANCE',
    'arm_series',
    'check_rotations',
    'monotonic_rows',
    'numbered_lines',
    'read_table',
    'split_fields',
    'to_floats',
]

_WHITESPACE = re.compile(r'\s+')


def numbered_lines(path: Path, report: LoadReport) -> Iterator[tuple[int, str]]:
    """Yield (1-based line number, stripped text) of each non-blank line.

    Blank lines are skipped and counted; so are lines with trailing spaces.
    """
    text = read_text(path)  # a byte-order mark is no field
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            report.count('blank_lines')
            continue
        if raw != raw.rstrip():
            report.count('trailing_whitespace')
        yield number, line


def split_fields(line: str, separator: Optional[str]) -> list[str]:
    """Split on ``separator`` (None: any run of white space), trimming each field."""
    if separator is None:
        return _WHITESPACE.split(line)
    return [field.strip() for field in line.split(separator)]


def to_floats(fields: list[str], path: Path, number: int) -> list[float]:
    """Convert fields to floats or raise naming the file, line and field."""
    values = []
    for index, field in enumerate(fields, start=1):
        try:
            values.append(float(field))
        except ValueError:
            raise DeskFormatError(
                path, number, f'field {index} is not a number: {field!r}'
            ) from None
    return values


def read_table(
    path: Path,
    separator: Optional[str],
    *,
    width: int,
    report: LoadReport,
    fix: Optional[Callable[[list[str], Path, int], list[str]]] = None,
    text_last: bool = False,
) -> tuple[np.ndarray, list[str], np.ndarray]:
    """Read a table of ``width`` columns, all numeric unless ``text_last``.

    ``fix`` may repair a row's fields before the width is checked. Returns
    the numeric columns, the last column as text (empty unless
    ``text_last``) and the line numbers.
    """
    rows, last, numbers = [], [], []
    numeric = width - 1 if text_last else width
    for number, line in numbered_lines(path, report):
        fields = split_fields(line, separator)
        if fix is not None:
            fields = fix(fields, path, number)
        if len(fields) != width:
            raise DeskFormatError(path, number, f'expected {width} fields, found {len(fields)}')
        rows.append(to_floats(fields[:numeric], path, number))
        if text_last:
            last.append(fields[-1])
        numbers.append(number)
    if not rows:
        raise DeskFormatError(path, None, 'no samples')
    values = np.asarray(rows, dtype=float)
    bad = ~np.all(np.isfinite(values), axis=1)
    if bad.any():
        raise DeskFormatError(path, int(numbers[np.argmax(bad)]), 'non-finite value')
    return values, last, np.asarray(numbers)


def monotonic_rows(time: np.ndarray, path: Path, report: LoadReport) -> np.ndarray:
    """Return the indices of the rows to keep so that time strictly increases.

    A row whose stamp equals the last kept one (the idle repeats at the
    start of a YuMi log) or lies before it is dropped and counted.
    """
    keep = np.empty(len(time), dtype=bool)
    latest = -np.inf
    for i, stamp in enumerate(time):
        keep[i] = stamp > latest
        if keep[i]:
            latest = stamp
    repeated = np.count_nonzero(~keep & np.isin(time, time[keep]))
    report.count('repeated_timestamp_rows_dropped', int(repeated))
    report.count(
        'backward_timestamp_rows_dropped',
        int(np.count_nonzero(~keep) - repeated),
        note=f'{path}: time stamps went back' if np.count_nonzero(~keep) > repeated else None,
    )
    return np.flatnonzero(keep)


def arm_series(
    time: np.ndarray,
    frame: np.ndarray,
    *,
    joints: Optional[np.ndarray],
    path: Path,
    report: LoadReport,
) -> ArmSeries:
    """Build an :class:`ArmSeries` from raw rows, dropping rows whose time does not increase.

    Gaps in the kept stamps (samples the recording lacks) and silences (steps longer than the
    node's default staleness limit: the recording paused) are counted, by the rule the
    recognizer applies to its live input.
    """
    report.count('rows_read', len(time))
    keep = monotonic_rows(time, path, report)
    gaps = count_gaps(time[keep])
    report.count('sampling_gaps', gaps.gaps)
    report.count('samples_missing_in_gaps', gaps.missing)
    report.count('recording_silences', gaps.silences)
    return ArmSeries(
        time=time[keep], frame=frame[keep], joints=None if joints is None else joints[keep]
    )


# largest |R R^T - I| entry and |det R - 1| of a matrix taken for a rotation
ROTATION_TOLERANCE = 0.1


def check_rotations(rot: np.ndarray, path: Path, numbers: np.ndarray) -> None:
    """Refuse a file with a row whose 3x3 matrix is no rotation (zero, scaled, reflected)."""
    error = np.abs(rot @ np.swapaxes(rot, 1, 2) - np.eye(3)).max(axis=(1, 2))
    det = np.linalg.det(rot)
    bad = (error > ROTATION_TOLERANCE) | (np.abs(det - 1.0) > ROTATION_TOLERANCE)
    if bad.any():
        first = int(np.argmax(bad))
        raise DeskFormatError(
            path,
            int(numbers[first]),
            f'not a rotation matrix (determinant {det[first]:.3g}, '
            f'{int(bad.sum())} such rows in the file)',
        )
