# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Training data from either front door: a DESK folder of native files, or a folder of bags."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping, Optional

from desk_ros.core.alignment import check_offsets, markers_of, mis_sync_note
from desk_ros.core.inputs import DEFAULT_ROBOT, ROBOTS, InputMapping
from desk_ros.core.trial import LoadReport, Trial
from desk_ros.core.vocabulary import DESK, Vocabulary
from desk_ros.io.engine import Backend
from desk_ros.io.errors import DeskFormatError, InputError, read_text
from desk_ros.io.progress import progress_callback
from desk_ros.io.readers import FORMATS, load_folder
from desk_ros.io.recordings import find_bags, load_recordings

__all__ = [
    'Recordings',
    'input_mapping',
    'is_bag_folder',
    'load_data',
    'read_training_data',
    'read_vocabulary',
]


@dataclass
class Recordings:
    """Trials of one robot, their vocabulary, and the input mapping of bags (None: DESK files)."""

    robot: str
    trials: list[Trial]
    report: LoadReport
    vocabulary: Vocabulary
    inputs: Optional[InputMapping]
    skipped: list[str] = field(default_factory=list)  # trials left out, and why
    warnings: list[str] = field(default_factory=list)  # what looks wrong in the trials read


def input_mapping(
    robot: Optional[str] = None,
    *,
    topics: Optional[Mapping[str, str]] = None,
    gripper_range: Optional[tuple[float, float]] = None,
    base: Optional[InputMapping] = None,
) -> InputMapping:
    """Return ``robot``'s row of the robot table (else ``base``, else desk's), changed as given."""
    if robot is not None and robot not in ROBOTS:
        raise InputError(
            f'unknown robot {robot!r} for bags; the robot table has {", ".join(ROBOTS)}'
        )
    start = ROBOTS[robot] if robot else base or ROBOTS[DEFAULT_ROBOT]
    try:
        return start.with_changes(topics, tuple(gripper_range) if gripper_range else None)
    except ValueError as exc:
        raise InputError(str(exc)) from None


def read_vocabulary(path: Path) -> Vocabulary:
    """Read a vocabulary file: one ``label[,human name[,grasp|release]]`` per line, in model order.

    The third field says that the label's segments end with that gripper event.
    """
    path = Path(path)
    text = read_text(path)
    labels, names, ends = [], {}, {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith('#'):
            continue
        label, _, rest = (part.strip() for part in line.partition(','))
        name, _, event = (part.strip() for part in rest.partition(','))
        if label in labels:
            raise DeskFormatError(path, number, f'label {label!r} given twice')
        if event not in ('', 'grasp', 'release'):
            raise DeskFormatError(
                path, number, f'the third field is a gripper event (grasp, release), not {event!r}'
            )
        labels.append(label)
        if name:
            names[label] = name
        if event:
            ends[label] = event
    try:
        return Vocabulary(tuple(labels), names, ends)
    except ValueError as exc:
        raise DeskFormatError(path, None, str(exc)) from None


def is_bag_folder(folder: Path) -> bool:
    """Whether ``folder`` is a bag or holds bags (rather than DESK native files)."""
    return bool(find_bags(folder)) if Path(folder).is_dir() else False


def load_data(
    folder: Path,
    robot: Optional[str] = None,
    *,
    mapping: Optional[InputMapping] = None,
    vocabulary: Optional[Vocabulary] = None,
    progress: Optional[Callable[[int, int, str], None]] = None,
    jobs: int = 1,
    backend: Backend = 'loky',
) -> Recordings:
    """Read a DESK folder (``robot`` one of its formats) or bags (``mapping``'s topics).

    Bags are read ``jobs`` at a time on the engine's ``backend``; DESK files one after another.
    """
    folder = Path(folder)
    if not folder.exists():
        raise InputError(f'{folder}: no such folder')
    bags = is_bag_folder(folder)
    if mapping is not None and not mapping.robot and not bags:
        raise InputError(
            f'{folder}: no rosbag2 bags (folders with a metadata.yaml) at or under it, though '
            'their topics were named'
        )
    if bags:
        mapping = mapping or input_mapping(robot)
        loaded = load_recordings(
            folder,
            mapping=mapping,
            vocabulary=vocabulary,
            progress=progress,
            jobs=jobs,
            backend=backend,
        )
        return Recordings(loaded.robot, loaded.trials, loaded.report, loaded.vocabulary, mapping)
    if robot is not None and robot not in FORMATS:
        raise InputError(
            f'{folder}: --robot {robot}: DESK files are of {", ".join(FORMATS)} '
            f'(the robot table for bags: {", ".join(ROBOTS)})'
        )
    loaded = load_folder(folder, robot, progress=progress)
    if vocabulary is not None and vocabulary.classes != DESK.classes:
        raise InputError(f'{folder}: DESK files are annotated with {", ".join(DESK.classes)}')
    return Recordings(loaded.robot, loaded.trials, loaded.report, DESK, None, loaded.skipped)


def read_training_data(
    folder: Path,
    robot: Optional[str] = None,
    *,
    topics: Mapping[str, str],
    gripper_range: Optional[tuple[float, float]],
    vocabulary: Optional[Path],
    detect: bool = False,
    jobs: int = 1,
    backend: Backend = 'loky',
) -> Recordings:
    """Read the DESK files or bags at ``folder`` as ``train``'s options map them, saying progress.

    ``topics``, ``gripper_range`` or a ``vocabulary`` file map bags (none given: ``robot``'s row
    of the robot table). ``detect``: DESK files say their robot by their names (``robot`` is then
    another folder's, for its bags). The recordings' warnings name each annotated trial whose
    annotations sit more than a second off its operator's against the gripper
    (:mod:`desk_ros.core.alignment`).
    """
    bags_options = topics or gripper_range or vocabulary
    if detect and not is_bag_folder(folder):
        robot = None
    loaded = load_data(
        folder,
        robot,
        mapping=(
            input_mapping(robot, topics=dict(topics), gripper_range=gripper_range)
            if bags_options
            else None
        ),
        vocabulary=read_vocabulary(vocabulary) if vocabulary else None,
        progress=progress_callback(f'reading {folder}'),
        jobs=jobs,
        backend=backend,
    )
    annotated = [t for t in loaded.trials if t.segments]
    if not annotated:
        return loaded
    given = markers_of(dict(loaded.vocabulary.gripper_ends)) or None
    notes = [
        f'{mis_sync_note(trial, operator)} (annotate check {folder})'
        for trial, operator in check_offsets(annotated, markers=given).mis_synced
    ]
    return replace(loaded, warnings=notes)
