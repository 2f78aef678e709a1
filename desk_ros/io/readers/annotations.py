# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Surgeme annotations: ``start_frame end_frame Sk outcome`` over a colour video."""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np

from desk_ros.core.trial import LoadReport, Segment
from desk_ros.core.vocabulary import DESK
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.readers.common import numbered_lines, split_fields, to_floats

__all__ = ['read_frame_times', 'read_segments']


def read_frame_times(path: Path, report: LoadReport) -> np.ndarray:
    """Unix time of each video frame, one per line."""
    numbers, stamps = [], []
    for number, line in numbered_lines(path, report):
        stamps.extend(to_floats(split_fields(line, None)[:1], path, number))
        numbers.append(number)
    times = np.asarray(stamps)
    if len(times) == 0:
        raise DeskFormatError(path, None, 'no frame times')
    backwards = np.flatnonzero(np.diff(times) < 0)
    if len(backwards):
        raise DeskFormatError(path, numbers[backwards[0] + 1], 'frame time goes back')
    return times


def _outcome(text: str, *, path: Path, number: int, report: LoadReport) -> bool:
    if text in ('True', 'False'):
        return text == 'True'
    lowered = text.lower()
    if lowered in ('ture', 'treu', 'true', 'tru', 't'):
        report.count(
            'outcome_typos_repaired', note=f'{path}:{number}: outcome {text!r} read as True'
        )
        return True
    if lowered in ('flase', 'fasle', 'false', 'fals', 'f'):
        report.count(
            'outcome_typos_repaired', note=f'{path}:{number}: outcome {text!r} read as False'
        )
        return False
    raise DeskFormatError(path, number, f'outcome must be True or False, found {text!r}')


def read_segments(path: Path, frame_times: np.ndarray, report: LoadReport) -> list[Segment]:
    """Segments of an annotation file, in file order, timed through ``frame_times``.

    Counts retries (a failed attempt followed by the same surgeme),
    overlaps with the previous segment and gaps between segments.
    """
    segments = []
    for number, line in numbered_lines(path, report):
        fields = split_fields(line, None)
        if len(fields) != 4:
            raise DeskFormatError(
                path, number, f'expected "start end Sk outcome", found {len(fields)} fields'
            )
        start, end = (int(v) for v in to_floats(fields[:2], path, number))
        surgeme = fields[2]
        if surgeme not in DESK.classes:
            raise DeskFormatError(path, number, f'unknown surgeme {surgeme!r} (S1..S7)')
        if not 1 <= start <= end <= len(frame_times):
            raise DeskFormatError(
                path,
                number,
                f'frames {start}..{end} outside 1..{len(frame_times)} of the colour time stamps',
            )
        segments.append(
            Segment(
                surgeme,
                float(frame_times[start - 1]),
                float(frame_times[end - 1]),
                _outcome(fields[3], path=path, number=number, report=report),
                number,
                DESK.index(surgeme),
            )
        )
    for before, after in pairwise(segments):
        if after.start < before.end:
            report.count('overlapping_segments')
        elif after.start > before.end:
            report.count('gaps_between_segments')
    for i, seg in enumerate(segments):
        if not seg.passed and any(s.surgeme == seg.surgeme for s in segments[i + 1 : i + 4]):
            report.count('failed_attempts_retried')
    report.count('segments', len(segments))
    return segments
