# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A lab's own bags as trials: any robot's topics, its gripper units, annotations as CSV.

:func:`read_recording` turns one rosbag2 (MCAP or sqlite3, as ``ros2 bag record`` writes it)
into a :class:`~desk_ros.core.trial.Trial`: poses and gripper readings on the topics an
:class:`~desk_ros.core.inputs.InputMapping` names, in the common frame, timed by their header
stamps alone (the bag's receive times are never used). Each pose takes the newest gripper
reading of its arm stamped at or before it, as the node holds it. The arms may run at
different rates. :func:`load_recordings` reads every bag under a folder: one sub-folder per
operator (``<folder>/<subject>/<bag>``) names the subjects; a bag's ``/desk/trial`` metadata,
where ``convert`` wrote it, names them instead. Annotations are the bag's ``/desk/annotations``
(see ``annotate``) or a CSV beside it, ``<bag>.csv``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial
import os
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from desk_ros.core.frames import common_frame, matrix_from_quaternion, opening_from_reading
from desk_ros.core.inputs import InputMapping
from desk_ros.core.recognizer import GRIPPER_TOLERANCE, POSITION_LIMIT_M, QUATERNION_TOLERANCE
from desk_ros.core.trial import ARMS, ArmSeries, LoadReport, Trial
from desk_ros.core.vocabulary import Vocabulary
from desk_ros.io.annotation_csv import AnnotatedSegment, read_annotations
from desk_ros.io.bag import BagContents, read_bag
from desk_ros.io.engine import Backend, in_order
from desk_ros.io.errors import InputError
from desk_ros.io.readers.common import arm_series

__all__ = [
    'RecordingsLoad',
    'WRONG_RANGE_SHARE',
    'annotation_file',
    'find_bags',
    'input_span',
    'is_bag',
    'load_recordings',
    'read_recording',
    'recording_annotations',
]

# a gripper range that most readings of a bag fall outside of is the wrong range
WRONG_RANGE_SHARE = 0.5


def is_bag(path: Path) -> bool:
    """Whether ``path`` is a rosbag2 folder (it holds a metadata.yaml)."""
    return (Path(path) / 'metadata.yaml').is_file()


def find_bags(folder: Path) -> list[Path]:
    """Return every bag at or under ``folder``, sorted by path.

    Symbolic links to folders are followed (a lab's way to pick trials without copying them),
    each real folder once.
    """
    folder = Path(folder)
    if is_bag(folder):
        return [folder]
    bags, seen = [], set()
    for parent, children, files in os.walk(folder, followlinks=True):
        real = os.path.realpath(parent)
        if real in seen:  # a link back up, or two links to one folder
            children.clear()
            continue
        seen.add(real)
        if 'metadata.yaml' in files:
            bags.append(Path(parent))
    return sorted(bags)


def annotation_file(bag: Path) -> Path:
    """Return where a bag's CSV annotations lie: ``<bag>.csv`` beside the bag folder."""
    bag = Path(bag)
    return bag.with_name(bag.name + '.csv')


def input_span(contents: BagContents, where: object) -> tuple[float, float]:
    """Return the first and last header stamp of the inputs of the bag at ``where``."""
    stamps = [m.stamp for m in contents.messages if np.isfinite(m.stamp)]
    if not stamps:
        raise InputError(
            f'{where}: no input messages on {", ".join(contents.mapping.topics.values())}'
        )
    return min(stamps), max(stamps)


def recording_annotations(
    bag: Path,
    contents: BagContents,
    vocabulary: Optional[Vocabulary] = None,
) -> list[AnnotatedSegment]:
    """Return a bag's annotations: the CSV beside it, else its own /desk/annotations.

    Where both exist they must agree.
    """
    csv = annotation_file(bag)
    if not csv.exists():
        inside = contents.annotations
        if vocabulary is not None:
            for row in inside:
                if row.segment.surgeme not in vocabulary.classes:
                    raise InputError(
                        f'{bag}: /desk/annotations (line {row.segment.line}): unknown label '
                        f'{row.segment.surgeme!r} (the vocabulary is '
                        f'{", ".join(vocabulary.classes)})'
                    )
        return inside
    rows = read_annotations(csv, vocabulary=vocabulary, recording=input_span(contents, bag))
    if contents.annotations and _spans(contents.annotations) != _spans(rows):
        raise InputError(
            f'{bag}: its /desk/annotations differ from {csv}: remove one, or write the CSV '
            'into the bag again with annotate'
        )
    return rows


def _spans(rows: list[AnnotatedSegment]) -> list[tuple]:
    return [(r.segment.surgeme, r.segment.start, r.segment.end, r.segment.passed) for r in rows]


def read_recording(
    bag: Path,
    mapping: InputMapping,
    *,
    subject: str,
    trial: str,
    robot: str = '',
    vocabulary: Optional[Vocabulary] = None,
) -> Trial:
    """Read one bag as a trial (``subject`` and ``trial`` unless its metadata names them).

    Its segments index their own labels' order; index them into a data set's classes with
    :meth:`Trial.with_classes`.
    """
    contents = read_bag(bag, mapping)
    subject = str(contents.metadata.get('subject', subject))
    trial = str(contents.metadata.get('trial', trial))
    report = LoadReport()
    try:
        arms = {arm: _arm(contents, arm, mapping=mapping, report=report) for arm in ARMS}
    except InputError as exc:
        raise InputError(f'{bag}: {exc}') from None
    rows = recording_annotations(bag, contents, vocabulary)
    csv = annotation_file(bag)
    beside = csv.exists()  # a person's CSV: the bag's derived labels are then not used
    labels = tuple(dict.fromkeys(r.segment.surgeme for r in rows))
    segments = [r.segment.indexed(labels) for r in rows]
    report.count('segments', len(segments))
    if not segments:
        report.count('trials_without_annotations')
    loaded = Trial(
        robot or mapping.robot or 'robot',
        subject,
        trial,
        arms,
        segments,
        labels,
        (str(bag),) + ((str(csv),) if beside else ()),
        report,
        outcomes_given=all(r.outcome_given for r in rows),
        derived_labels='' if beside else str(contents.metadata.get('derived_labels', '')),
    )
    outside = sum(1 for s in segments if s.end < loaded.start or s.start > loaded.end)
    report.count('segments_outside_kinematics', outside)
    return loaded


def _arm(
    contents: BagContents, arm: str, *, mapping: InputMapping, report: LoadReport
) -> ArmSeries:
    """Return one arm's poses in the common frame, each with the gripper reading it held."""
    poses = [m for m in contents.messages if m.arm == arm and m.kind == 'pose']
    grippers = [m for m in contents.messages if m.arm == arm and m.kind == 'gripper']
    pose_topic, gripper_topic = mapping.bag_topic(arm, 'pose'), mapping.bag_topic(arm, 'gripper')
    g_stamp = np.array([m.stamp for m in grippers], dtype=float)
    reading = np.array([m.values[0] for m in grippers], dtype=float)
    usable = np.isfinite(g_stamp) & np.isfinite(reading)
    report.count(f'unreadable_{arm}_gripper_dropped', int((~usable).sum()))
    opening = opening_from_reading(reading, mapping.gripper_closed, mapping.gripper_open)
    inside = usable & (opening >= -GRIPPER_TOLERANCE) & (opening <= 1 + GRIPPER_TOLERANCE)
    if usable.any() and (usable & ~inside).sum() > WRONG_RANGE_SHARE * usable.sum():
        raise InputError(
            f'{gripper_topic}: {int((usable & ~inside).sum())} of {int(usable.sum())} readings '
            f'(position[0], {np.nanmin(reading[usable]):g} to {np.nanmax(reading[usable]):g}) '
            f'lie outside the gripper range closed {mapping.gripper_closed:g} .. open '
            f'{mapping.gripper_open:g}: probably the wrong range (--gripper-range CLOSED OPEN)'
        )
    report.count(f'out_of_range_{arm}_gripper_dropped', int((usable & ~inside).sum()))
    clipped = inside & ((opening < 0) | (opening > 1))
    report.count(f'clipped_{arm}_gripper', int(clipped.sum()))
    order = np.argsort(g_stamp[inside], kind='stable')
    g_stamp, opening = g_stamp[inside][order], np.clip(opening[inside][order], 0.0, 1.0)
    if not len(g_stamp):
        raise InputError(f'{gripper_topic}: no usable gripper reading')
    values = np.array([m.values for m in poses], dtype=float).reshape(-1, 7)
    stamps = np.array([m.stamp for m in poses], dtype=float)
    good = np.all(np.isfinite(values), axis=1) & np.isfinite(stamps)
    report.count(f'unreadable_{arm}_pose_dropped', int((~good).sum()))
    implausible = good & (np.max(np.abs(values[:, :3]), axis=1) > POSITION_LIMIT_M)
    report.count(f'implausible_{arm}_pose_dropped', int(implausible.sum()))
    norm = np.linalg.norm(values[:, 3:], axis=1)
    skewed = good & ~implausible & (np.abs(norm - 1.0) > QUATERNION_TOLERANCE)
    report.count(f'non_unit_quaternion_{arm}_pose_dropped', int(skewed.sum()))
    keep = good & ~implausible & ~skewed
    values, stamps = values[keep], stamps[keep]
    report.count(
        f'reordered_{arm}_pose',
        int(np.count_nonzero(np.diff(stamps) < 0)) if len(stamps) > 1 else 0,
    )
    order = np.argsort(stamps, kind='stable')
    values, stamps = values[order], stamps[order]
    held = np.searchsorted(g_stamp, stamps, side='right') - 1
    early = held < 0
    report.count(f'{arm}_poses_before_first_gripper_dropped', int(early.sum()))
    values, stamps, held = values[~early], stamps[~early], held[~early]
    if not len(stamps):
        raise InputError(f'{pose_topic}: no usable pose (with a gripper reading before it)')
    frame = common_frame(values[:, :3], matrix_from_quaternion(values[:, 3:]), opening[held])
    return arm_series(stamps, frame, joints=None, path=Path(pose_topic), report=report)


@dataclass
class RecordingsLoad:
    """The trials read from a folder of bags, their vocabulary, and what was repaired."""

    robot: str
    vocabulary: Vocabulary
    trials: list[Trial] = field(default_factory=list)
    report: LoadReport = field(default_factory=LoadReport)


def load_recordings(
    folder: Path,
    *,
    mapping: InputMapping,
    vocabulary: Optional[Vocabulary] = None,
    progress: Optional[Callable[[int, int, str], None]] = None,
    jobs: int = 1,
    backend: Backend = 'loky',
) -> RecordingsLoad:
    """Read every bag under ``folder``; classes are ``vocabulary``'s, else the labels used.

    Each bag is read and turned into a trial on its own (its messages are let go before the
    next), ``jobs`` at a time on the engine's ``backend`` (:mod:`desk_ros.io.engine`), in order.
    """
    bags = find_bags(folder)
    if not bags:
        raise InputError(f'{folder}: no rosbag2 bags (folders with a metadata.yaml) under it')
    trials, report = [], LoadReport()
    work = partial(_read_in_folder, folder=Path(folder), mapping=mapping, vocabulary=vocabulary)
    for done, (bag, loaded) in enumerate(
        zip(bags, in_order(work, bags, jobs=jobs, backend=backend), strict=True), start=1
    ):
        report.merge(loaded.report)
        trials.append(loaded)
        if progress is not None:
            progress(done, len(bags), bag.name)
    names = [t.name for t in trials]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f'{folder}: two bags are the same trial ({", ".join(twice)})')
    if vocabulary is None:
        labels = [s.surgeme for t in trials for s in t.segments]
        try:
            vocabulary = Vocabulary.from_labels(labels)
        except ValueError as exc:
            raise InputError(
                f'{folder}: the annotations cannot make a vocabulary: {exc}'
            ) from None
    return RecordingsLoad(
        mapping.robot or 'robot',
        vocabulary,
        [t.with_classes(vocabulary.classes) for t in trials],
        report,
    )


def _read_in_folder(
    bag: Path, *, folder: Path, mapping: InputMapping, vocabulary: Optional[Vocabulary]
) -> Trial:
    """Read one bag of ``folder`` as a trial, named by its place unless its metadata names it."""
    subject, trial = _identity(folder, bag)
    return read_recording(bag, mapping, subject=subject, trial=trial, vocabulary=vocabulary)


def _identity(folder: Path, bag: Path) -> tuple[str, str]:
    """Return (subject, trial) of a bag by its place: its operator folder and its own name."""
    relative = bag.relative_to(folder) if bag != folder else Path(bag.name)
    subject = relative.parts[0] if len(relative.parts) > 1 else 'S0'
    return subject, bag.name
