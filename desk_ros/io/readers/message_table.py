# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The DESK authors' message table: derived surgeme labels for trials without annotation files.

The table (``Communication Message for Executiion - Taurus.csv``, as published) holds one row
per recognised surgeme, in order: ``end_surgeme_frame_id`` (``S7_T1_color_frame1043.jpg``:
colour frame 1043 of trial S7_T1, 1-based into its ``color_ts``), ``ground_truth`` (0..6 =
S1..S7) and ``start_new_video`` (1 on a trial's first row). A row's frame is where the *next*
surgeme starts, so surgeme k spans [frame of row k-1, frame of row k). What the table cannot
say is reported, never guessed: the first surgeme of a trial has no start (left unlabelled);
a trial's last row may name a frame of the next video (the segment then ends with its own
video); retries are merged into one segment and no outcome is given (``outcome_given`` false).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
import re

import numpy as np

from desk_ros.core.trial import LoadReport, Segment
from desk_ros.core.vocabulary import DESK
from desk_ros.io.errors import DeskFormatError, read_text

__all__ = [
    'COLUMNS',
    'MESSAGE_TABLE',
    'TableRow',
    'read_message_table',
    'table_segments',
]

MESSAGE_TABLE = 'Communication Message for Executiion - Taurus.csv'  # the name as published
COLUMNS = ('end_surgeme_frame_id', 'start_new_video', 'ground_truth')
_FRAME_ID = re.compile(r'^(S\d+_T\d+)_color_frame(\d+)\.jpg$')


@dataclass(frozen=True)
class TableRow:
    """One row of the table: the video and frame a surgeme ends at, on ``line`` of the file."""

    line: int
    video: str  # the trial whose colour video the frame belongs to, 'S7_T1'
    frame: int  # 1-based into that trial's color_ts
    surgeme: str
    new_video: bool


def read_message_table(path: Path) -> dict[str, tuple[TableRow, ...]]:
    """Return each trial's rows in table order, keyed ``S7_T1``; refuse a file naming its line.

    A trial's rows run from its ``start_new_video`` row to the next one; its last row may
    name the next trial's video (its S7 ended with the recording).
    """
    path = Path(path)
    text = read_text(path)
    reader = csv.reader(text.splitlines())
    header = [h.strip() for h in next(reader, [])]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DeskFormatError(
            path,
            1,
            f"not the DESK authors' message table: no column {', '.join(missing)} "
            f'(found: {", ".join(header) or "nothing"})',
        )
    where = {c: header.index(c) for c in COLUMNS}
    trials: dict[str, list[TableRow]] = {}
    current = None
    for number, fields in enumerate(reader, start=2):
        if not any(f.strip() for f in fields):
            continue
        row = _row(fields, where, path=path, number=number)
        if row.new_video:
            if row.video in trials:
                raise DeskFormatError(path, number, f'{row.video} starts a second time')
            current = row.video
            trials[current] = []
        if current is None:
            raise DeskFormatError(path, number, 'a row before the first start_new_video row')
        trials[current].append(row)
    if not trials:
        raise DeskFormatError(path, None, 'no rows')
    return {trial: tuple(rows) for trial, rows in trials.items()}


def _row(fields: list[str], where: dict[str, int], *, path: Path, number: int) -> TableRow:
    if len(fields) <= max(where.values()):
        raise DeskFormatError(path, number, f'{len(fields)} fields, too few for the header')
    frame_id = fields[where['end_surgeme_frame_id']].strip()
    match = _FRAME_ID.match(frame_id)
    if not match:
        raise DeskFormatError(
            path, number, f'end_surgeme_frame_id {frame_id!r} is not <trial>_color_frame<N>.jpg'
        )
    truth, new = fields[where['ground_truth']].strip(), fields[where['start_new_video']].strip()
    if truth not in {str(k) for k in range(len(DESK))}:
        raise DeskFormatError(path, number, f'ground_truth {truth!r} is not 0..{len(DESK) - 1}')
    if new not in ('0', '1'):
        raise DeskFormatError(path, number, f'start_new_video {new!r} is not 0 or 1')
    return TableRow(number, match[1], int(match[2]), DESK.classes[int(truth)], new == '1')


def table_segments(
    rows: tuple[TableRow, ...],
    frame_times: np.ndarray,
    *,
    trial: str,
    path: Path,
    report: LoadReport,
) -> list[Segment]:
    """Return the segments ``rows`` give trial ``trial``, timed through its ``frame_times``.

    The first row ends a surgeme whose start the table lacks: counted, noted, unlabelled. A
    last row naming another video ends its segment with this trial's video. A frame outside
    the video, a frame before the previous row's, or another video named before the last row
    is refused, naming the table's line.
    """
    first = rows[0]
    report.count(
        'first_surgemes_unlabelled',
        note=f'{path}:{first.line}: {trial}: {first.surgeme} ends at colour frame {first.frame}; '
        'the table has no start for it, so it is left unlabelled',
    )
    segments, previous = [], _time(first, frame_times, trial=trial, path=path)
    for i, row in enumerate(rows[1:], start=1):
        if row.video != trial:
            if i != len(rows) - 1:
                raise DeskFormatError(
                    path, row.line, f"{trial}'s row names {row.video}'s frame before its last row"
                )
            end = float(frame_times[-1])
            report.count(
                'segments_ending_with_recording',
                note=f"{path}:{row.line}: {trial}: its last {row.surgeme} names {row.video}'s "
                f"colour frame {row.frame}; taken to end with {trial}'s video",
            )
        else:
            end = _time(row, frame_times, trial=trial, path=path)
        if end < previous:
            raise DeskFormatError(
                path, row.line, f"{trial}: frame {row.frame} lies before the previous row's"
            )
        segments.append(
            Segment(row.surgeme, previous, end, True, row.line, DESK.index(row.surgeme))
        )
        previous = end
    report.count('segments', len(segments))
    report.count('segments_without_outcome', len(segments))
    return segments


def _time(row: TableRow, frame_times: np.ndarray, *, trial: str, path: Path) -> float:
    if not 1 <= row.frame <= len(frame_times):
        raise DeskFormatError(
            path,
            row.line,
            f'{trial}: colour frame {row.frame} is beyond its video (frames 1..{len(frame_times)} '
            'in its color_ts)',
        )
    return float(frame_times[row.frame - 1])
