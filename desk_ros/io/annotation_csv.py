# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Annotations a person writes: one CSV per bag, ``start,end,label[,outcome]`` per segment.

Times are seconds on the bag's header-stamp clock (the stamps the robot put on its messages,
e.g. unix time), end inclusive. With ``relative_to`` they are seconds from the first input
message's header stamp instead (what a video or plot of the recording shows as its start).
An optional header row names the columns; ``#`` starts a comment line. The outcome is
``pass`` or ``fail`` (``true``/``false``, ``1``/``0`` are read too); without one a segment
counts as passed. Written times use Python's shortest round-trip form, so that a CSV written
here, carried into a bag and exported again is the same text; relative times are written to
the microsecond (a double holds a unix-time stamp to about 0.2 us).
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
import math
from pathlib import Path
from typing import Optional

from desk_ros.core.trial import Segment
from desk_ros.core.vocabulary import Vocabulary, label_problem
from desk_ros.io.errors import DeskFormatError, read_text

__all__ = [
    'AnnotatedSegment',
    'HEADER',
    'OUTCOMES',
    'STAMP_TOLERANCE_S',
    'annotations_text',
    'read_annotations',
]

HEADER = ('start', 'end', 'label', 'outcome')
# a header stamp holds whole nanoseconds: a time this close to the recording's ends is inside it
STAMP_TOLERANCE_S = 1e-6
OUTCOMES = {'pass': True, 'fail': False, 'true': True, 'false': False, '1': True, '0': False}


@dataclass(frozen=True)
class AnnotatedSegment:
    """One CSV row: a segment and whether its outcome was written."""

    segment: Segment
    outcome_given: bool


def read_annotations(
    path: Path,
    *,
    vocabulary: Optional[Vocabulary] = None,
    recording: Optional[tuple[float, float]] = None,
    relative_to: Optional[float] = None,
) -> list[AnnotatedSegment]:
    """Return the segments of a CSV file, by start time, or refuse the file naming its line.

    ``vocabulary``: labels outside it are refused. ``recording`` (first, last header stamp
    of the bag's inputs): a segment that starts before it or ends after it is refused.
    Overlapping segments and an end before its start are refused. Labels index the order
    they first appear in; index them into a model's or data set's classes with
    :meth:`~desk_ros.core.trial.Segment.indexed`.
    """
    path = Path(path)
    text = read_text(path)
    rows, labels = [], []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith('#'):
            continue
        fields = [f.strip() for f in line.split(',')]
        if tuple(f.lower() for f in fields) in (HEADER, HEADER[:3]) and not rows:
            continue
        row = _row(
            fields,
            at=(path, number),
            vocabulary=vocabulary,
            recording=recording,
            relative_to=relative_to,
        )
        if row.segment.surgeme not in labels:
            labels.append(row.segment.surgeme)
        rows.append(row)
    rows.sort(key=lambda r: (r.segment.start, r.segment.end))
    for before, after in pairwise(rows):
        if after.segment.start < before.segment.end:
            raise DeskFormatError(
                path,
                after.segment.line,
                f'overlaps the segment of line {before.segment.line} '
                f'({before.segment.surgeme} until {before.segment.end!r} s)',
            )
    return [AnnotatedSegment(r.segment.indexed(tuple(labels)), r.outcome_given) for r in rows]


def _row(
    fields: list[str],
    *,
    at: tuple[Path, int],
    vocabulary: Optional[Vocabulary],
    recording: Optional[tuple[float, float]],
    relative_to: Optional[float],
) -> AnnotatedSegment:
    """Return one line's segment (class index -1 until all labels are known), or refuse it."""
    path, number = at
    if len(fields) not in (3, 4):
        raise DeskFormatError(
            path, number, f'expected "start,end,label[,outcome]", found {len(fields)} fields'
        )
    start, end = (
        _seconds(v, path=path, number=number, what=what)
        for v, what in zip(fields[:2], HEADER[:2], strict=True)
    )
    label = fields[2]
    problem = label_problem(label)
    if problem:
        raise DeskFormatError(path, number, problem)
    if vocabulary is not None and label not in vocabulary.classes:
        raise DeskFormatError(
            path,
            number,
            f'unknown label {label!r} (the vocabulary is {", ".join(vocabulary.classes)})',
        )
    outcome = fields[3].lower() if len(fields) == 4 else ''
    if outcome and outcome not in OUTCOMES:
        raise DeskFormatError(path, number, f'outcome must be pass or fail, found {fields[3]!r}')
    offset = relative_to or 0.0
    start, end = start + offset, end + offset
    if end < start:
        raise DeskFormatError(path, number, f'ends ({end!r}) before it starts ({start!r})')
    if recording is not None and (
        start < recording[0] - STAMP_TOLERANCE_S or end > recording[1] + STAMP_TOLERANCE_S
    ):
        first, last = recording
        raise DeskFormatError(
            path,
            number,
            f'segment {start!r}..{end!r} s lies outside the recording ({first!r}..{last!r} '
            's of header stamps'
            + (f', {last - first:.3f} s long' if relative_to is not None else '')
            + '): seconds on the header-stamp clock expected'
            + ('' if relative_to is not None else ' (or --relative, from the first message)'),
        )
    segment = Segment(label, start, end, OUTCOMES.get(outcome, True), number, -1)
    return AnnotatedSegment(segment, bool(outcome))


def annotations_text(rows: list[AnnotatedSegment], relative_to: Optional[float] = None) -> str:
    """Return the CSV text of ``rows`` (with a header; an outcome column if any has one)."""
    with_outcome = any(r.outcome_given for r in rows)
    lines = [','.join(HEADER if with_outcome else HEADER[:3])]

    def seconds(value: float) -> str:
        return repr(value if relative_to is None else round(value - relative_to, 6))

    for r in rows:
        s = r.segment
        fields = [seconds(s.start), seconds(s.end), s.surgeme]
        if with_outcome:
            fields.append(('pass' if s.passed else 'fail') if r.outcome_given else '')
        lines.append(','.join(fields))
    return '\n'.join(lines) + '\n'


def _seconds(text: str, *, path: Path, number: int, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise DeskFormatError(path, number, f'{what} is not a number: {text!r}') from None
    if not math.isfinite(value):
        raise DeskFormatError(path, number, f'{what} is not finite: {text!r}')
    return value
