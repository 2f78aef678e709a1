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

FORMATS = {fmt.robot: fmt for fmt in (yumi.FORMAT, taurus.FORMAT, taurus_sim.FORMAT, dvrk.FORMAT)}
ANNOTATION_FILE = '{subject}_{trial}_color_annot.txt'
FRAME_TIMES_FILE = '{subject}_{trial}_color_ts.txt'
_TRIAL_ID = re.compile(r'^(S\d+)_(T\d+)_')


@dataclass
class FolderLoad:
    """The trials found under a folder and what was repaired, skipped or missing."""

    robot: str
    trials: list[Trial] = field(default_factory=list)
    report: LoadReport = field(default_factory=LoadReport)
    skipped: list[str] = field(default_factory=list)  # each trial left out, and why


def read_trial(fmt: RobotFormat, folder: Path, *, subject: str, trial: str) -> Trial:
    """Read one trial's arm files and, where present, its annotations."""
    report = LoadReport()
    arms, sources = {}, []
    for arm in ARMS:
        path = fmt.arm_path(folder, subject=subject, trial=trial, arm=arm)
        series = fmt.read_arm(path, report)
        # the floats a bag of this recording gives (header stamps hold nanoseconds)
        arms[arm] = replace(series, time=as_stamped(series.time))
        sources.append(str(path))
    segments = []
    annotation = Path(folder) / ANNOTATION_FILE.format(subject=subject, trial=trial)
    if annotation.exists():
        frame_times_path = Path(folder) / FRAME_TIMES_FILE.format(subject=subject, trial=trial)
        if not frame_times_path.exists():
            raise DeskFormatError(
                annotation, None, f'annotations need {frame_times_path.name} beside them'
            )
        segments, trimmed = disjoint_segments(
            read_segments(annotation, read_frame_times(frame_times_path, report), report),
            *recorded_span(a.time for a in arms.values()),
        )
        report.count(
            'segments_trimmed',
            trimmed,
            note=f'{annotation}: segments trimmed to the next start or the recording: {trimmed}',
        )
        sources += [str(annotation), str(frame_times_path)]
    else:
        report.count('trials_without_annotations')
    loaded = Trial(fmt.robot, subject, trial, arms, segments, DESK.classes, tuple(sources), report)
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
) -> FolderLoad:
    """Every trial under ``folder`` (subject sub-folders or flat).

    A trial with annotations but no kinematics is reported missing and
    skipped, one whose files cannot be read (a truncated line, ...) is reported unreadable,
    naming the file and line, and skipped; one with kinematics but no annotations is loaded
    unlabelled.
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
                loaded = read_trial(fmt, parent, subject=subject, trial=trial)
            except DeskFormatError as exc:
                result.report.count('trials_unreadable', note=f'{subject}_{trial}: {exc}')
                result.skipped.append(f'{subject}_{trial}: {exc}')
            else:
                result.report.merge(loaded.report)
                result.trials.append(loaded)
        if progress is not None:
            progress(done, len(keys), f'{subject}_{trial}')
    return result


def _natural(token: str) -> int:
    return int(token[1:])
