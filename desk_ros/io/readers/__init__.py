# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Readers of every DESK robot's native files, and discovery of trials in a folder."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
import re
from typing import Callable, Optional

from desk_ros.core.stamps import as_stamped
from desk_ros.core.trial import ARMS, LoadReport, Trial, disjoint_segments, recorded_span
from desk_ros.core.vocabulary import DESK
from desk_ros.io.errors import DeskFormatError, InputError
from desk_ros.io.readers import dvrk, taurus, taurus_sim, yumi
from desk_ros.io.readers.annotations import read_frame_times, read_segments
from desk_ros.io.readers.format import RobotFormat
from desk_ros.io.readers.message_table import (
    MESSAGE_TABLE,
    TableRow,
    read_message_table,
    table_segments,
)

FORMATS = {fmt.robot: fmt for fmt in (yumi.FORMAT, taurus.FORMAT, taurus_sim.FORMAT, dvrk.FORMAT)}
ANNOTATION_FILE = '{subject}_{trial}_color_annot.txt'
FRAME_TIMES_FILE = '{subject}_{trial}_color_ts.txt'
_TRIAL_ID = re.compile(r'^(S\d+)_(T\d+)_')
DERIVED_LABELS = (
    "derived from the DESK authors' message table ({table}): first surgeme of each trial "
    'unlabelled, retries merged, no outcome'
)


@dataclass(frozen=True)
class MessageTable:
    """The authors' message table of a folder: its path and each trial's rows."""

    path: Path
    rows: dict[str, tuple[TableRow, ...]]

    @classmethod
    def read(cls, path: Path) -> 'MessageTable':
        """Read the table at ``path`` (refused naming its line, see ``read_message_table``)."""
        return cls(Path(path), read_message_table(path))


@dataclass
class FolderLoad:
    """The trials found under a folder and what was repaired, skipped or missing."""

    robot: str
    trials: list[Trial] = field(default_factory=list)
    report: LoadReport = field(default_factory=LoadReport)
    skipped: list[str] = field(default_factory=list)  # each trial left out, and why


def read_trial(
    fmt: RobotFormat,
    folder: Path,
    *,
    subject: str,
    trial: str,
    table: Optional[MessageTable] = None,
) -> Trial:
    """Read one trial's arm files and its annotations: its own file, else ``table``'s rows."""
    report = LoadReport()
    arms, sources = {}, []
    for arm in ARMS:
        path = fmt.arm_path(folder, subject=subject, trial=trial, arm=arm)
        series = fmt.read_arm(path, report)
        # the floats a bag of this recording gives (header stamps hold nanoseconds)
        arms[arm] = replace(series, time=as_stamped(series.time))
        sources.append(str(path))
    key = f'{subject}_{trial}'
    annotation = Path(folder) / ANNOTATION_FILE.format(subject=subject, trial=trial)
    annotated = annotation.exists()
    rows = table.rows.get(key) if table is not None and not annotated else None
    segments, derived = [], ''
    if annotated or rows:
        frame_times_path = Path(folder) / FRAME_TIMES_FILE.format(subject=subject, trial=trial)
        labels = annotation if annotated else table.path
        if not frame_times_path.exists():
            raise DeskFormatError(labels, None, f'{key}: labels need {frame_times_path.name}')
        frame_times = read_frame_times(frame_times_path, report)
        if rows:
            found = table_segments(rows, frame_times, trial=key, path=table.path, report=report)
            derived = DERIVED_LABELS.format(table=table.path.name)
        else:
            found = read_segments(annotation, frame_times, report)
        segments, trimmed = disjoint_segments(found, *recorded_span(a.time for a in arms.values()))
        report.count(
            'segments_trimmed',
            trimmed,
            note=f'{labels}: {key}: segments trimmed to the next start or the recording: '
            f'{trimmed}',
        )
        sources += [str(labels), str(frame_times_path)]
    else:
        report.count('trials_without_annotations')
    loaded = Trial(
        fmt.robot,
        subject,
        trial,
        arms,
        segments,
        DESK.classes,
        tuple(sources),
        report,
        outcomes_given=not derived,
        derived_labels=derived,
    )
    outside = sum(1 for s in segments if s.end < loaded.start or s.start > loaded.end)
    report.count('segments_outside_kinematics', outside)
    return loaded


def detect_robot(folder: Path) -> str:
    """Return the robot whose arm files appear under ``folder``; raise if none or several."""
    found = set()
    for robot, fmt in FORMATS.items():
        suffix = fmt.arm_files['left'].split('}', 2)[-1]
        if any(Path(folder).rglob('*' + suffix)):
            found.add(robot)
    if len(found) != 1:
        what = (
            'no DESK arm files'
            if not found
            else f'files of several robots ({", ".join(sorted(found))})'
        )
        raise DeskFormatError(folder, None, f'{what}; name the robot')
    return found.pop()


def load_folder(
    folder: Path,
    robot: Optional[str] = None,
    progress: Optional[Callable[[int, int, str], None]] = None,
    *,
    table: Optional[Path] = None,
) -> FolderLoad:
    """Every trial under ``folder`` (subject sub-folders or flat).

    A trial with annotations but no kinematics is reported missing and
    skipped, one whose files cannot be read (a truncated line, ...) is reported unreadable,
    naming the file and line, and skipped; one with kinematics but no annotations is loaded
    unlabelled, unless the authors' message table (``table``, else :data:`MESSAGE_TABLE` in
    ``folder``) has rows for it; the table's trials without kinematics here are reported.
    ``progress`` is called with (done, total, name) after each trial.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise DeskFormatError(folder, None, 'not a folder')
    robot = robot or detect_robot(folder)
    if robot not in FORMATS:
        raise InputError(f'unknown robot {robot!r}; known: {", ".join(FORMATS)}')
    fmt = FORMATS[robot]
    left_suffix = fmt.arm_files['left'].split('}', 2)[-1]
    candidates = {}
    for path in sorted(folder.rglob('S*_T*_*')):
        match = _TRIAL_ID.match(path.name)
        if match and (path.name.endswith(left_suffix) or path.name.endswith('_color_annot.txt')):
            candidates[(path.parent, *match.groups())] = True
    result = FolderLoad(robot)
    labels = _message_table(folder, table)
    keys = sorted(candidates, key=lambda k: (str(k[0]), _natural(k[1]), _natural(k[2])))
    for done, (parent, subject, trial) in enumerate(keys, start=1):
        missing = [
            str(fmt.arm_path(parent, subject=subject, trial=trial, arm=arm))
            for arm in ARMS
            if not fmt.arm_path(parent, subject=subject, trial=trial, arm=arm).exists()
        ]
        if missing:
            why = f'{subject}_{trial}: no kinematics ({", ".join(missing)})'
            result.report.count('trials_missing_kinematics', note=why)
            result.skipped.append(why)
        else:
            try:
                loaded = read_trial(fmt, parent, subject=subject, trial=trial, table=labels)
            except DeskFormatError as exc:
                result.report.count('trials_unreadable', note=f'{subject}_{trial}: {exc}')
                result.skipped.append(f'{subject}_{trial}: {exc}')
            else:
                result.report.merge(loaded.report)
                result.trials.append(loaded)
        if progress is not None:
            progress(done, len(keys), f'{subject}_{trial}')
    if labels is not None:
        _report_table_trials_without_kinematics(labels, keys, result.report)
    return result


def _message_table(folder: Path, table: Optional[Path]) -> Optional[MessageTable]:
    """Return the message table named, else the one in ``folder``, else None."""
    if table is None and (folder / MESSAGE_TABLE).is_file():
        table = folder / MESSAGE_TABLE
    if table is None:
        return None
    if not Path(table).is_file():
        raise DeskFormatError(table, None, 'no such message table')
    return MessageTable.read(table)


def _report_table_trials_without_kinematics(
    table: MessageTable, keys: list[tuple[Path, str, str]], report: LoadReport
) -> None:
    """Count and name the trials the table labels that have no kinematics in the folder."""
    here = {f'{subject}_{trial}' for _, subject, trial in keys}
    for name, rows in table.rows.items():
        if name not in here:
            report.count(
                'table_trials_without_kinematics',
                note=f'{table.path}:{rows[0].line}-{rows[-1].line}: {name} has no kinematics '
                f'here; its {len(rows)} rows are not used',
            )


def _natural(token: str) -> int:
    return int(token[1:])
