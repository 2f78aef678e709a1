# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Trials written as a lab's recorder writes them: its topics, its units, its clock.

What ``ros2 bag record`` of a robot's own topics gives: poses and gripper readings on the
robot's topic names (an :class:`~desk_ros.core.inputs.InputMapping`), the gripper in the
robot's units, header stamps from the robot's clock, receive times a little after them, no
annotations and no desk_ros metadata. Used to test the bag route end to end on synthetic or
real DESK kinematics; the annotations go beside each bag as ``<bag>.csv``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Optional

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from desk_ros.core.frames import matrix_from_rpy, quaternion_from_matrix
from desk_ros.core.inputs import ROBOTS, InputMapping
from desk_ros.core.stamps import stamp_key
from desk_ros.core.trial import ARMS, Trial, disjoint_segments, recorded_span
from desk_ros.io.annotation_csv import AnnotatedSegment, annotations_text
from desk_ros.io.bag import JOINTS, POSE, SENSOR_QOS, TYPESTORE, header_at, joint_cdr, pose_cdr
from desk_ros.io.recordings import annotation_file

__all__ = [
    'FOREIGN_YUMI',
    'FOUR_GESTURES',
    'FOUR_GESTURE_NAMES',
    'STORAGES',
    'relabelled',
    'write_lab_bag',
    'write_lab_recordings',
]

# a robot of nobody's table, as another lab records a YuMi: its own topic names, the gripper in
# millimetres with 0 closed (the tests' and bench/bag_route.py's foreign lab)
FOREIGN_YUMI = InputMapping(
    {
        'left_pose': '/yumi/left/tool_pose',
        'left_gripper': '/yumi/left/gripper_state',
        'right_pose': '/yumi/right/tool_pose',
        'right_gripper': '/yumi/right/gripper_state',
    },
    gripper_closed=0.0,
    gripper_open=20.0,
)
STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}


def write_lab_bag(
    trial: Trial,
    path: Path,
    mapping: InputMapping,
    *,
    storage: str = 'mcap',
    jitter_arm: str = '',
    jitter_s: float = 0.0,
    seed: int = 0,
) -> tuple[Path, int]:
    """Write ``trial``'s kinematics as a recorder would, its annotations as ``<bag>.csv``.

    ``jitter_arm``'s stamps move by up to ``jitter_s`` (uniform, order kept), so that the
    two arms are never stamped alike; receive times trail the stamps by 0.2-2 ms. Returns
    the CSV and how many segments :func:`~desk_ros.core.trial.disjoint_segments` changed
    (none for DESK trials, whose reader trims them alike, unless the stamps are jittered).
    """
    rng = np.random.default_rng(seed)
    span = mapping.gripper_open - mapping.gripper_closed
    entries, stamped = [], {}
    for arm in ARMS:
        series = trial.arms[arm]
        times = series.time.copy()
        if arm == jitter_arm and jitter_s > 0 and len(times) > 1:
            room = np.minimum(jitter_s, 0.45 * np.min(np.diff(times)))
            times = times + rng.uniform(-room, room, len(times))
        stamped[arm] = times
        quats = quaternion_from_matrix(matrix_from_rpy(series.frame[:, 3:6]))
        for i, seconds in enumerate(times):
            header = header_at(float(seconds), f'{mapping.robot or "robot"}_{arm}_base')
            received = stamp_key(float(seconds)) + int(rng.uniform(2e5, 2e6))
            jaw = joint_cdr(header, 'jaw', mapping.gripper_closed + span * series.frame[i, 6])
            pose = pose_cdr(header, series.frame[i, :3], quats[i])
            entries.append((received, mapping.bag_topic(arm, 'gripper'), jaw))
            entries.append((received + 1, mapping.bag_topic(arm, 'pose'), pose))
    entries.sort(key=lambda e: e[0])
    with Writer(Path(path), version=9, storage_plugin=STORAGES[storage]) as writer:
        connections = {}
        for arm in ARMS:
            for kind, msgtype in (('gripper', JOINTS), ('pose', POSE)):
                topic = mapping.bag_topic(arm, kind)
                connections[topic] = writer.add_connection(
                    topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=[SENSOR_QOS]
                )
        for received, topic, raw in entries:
            writer.write(connections[topic], received, raw)
    segments, changed = disjoint_segments(trial.segments, *recorded_span(stamped.values()))
    csv = annotation_file(path)
    csv.write_text(
        annotations_text([AnnotatedSegment(s, True) for s in segments]), encoding='utf-8'
    )
    return csv, changed


# a task of its own for tests and the tutorial: four gestures, none named S<k>
FOUR_GESTURES = {
    'S1': 'reach',
    'S2': 'grasp',
    'S3': 'lift',
    'S4': 'handover',
    'S5': 'handover',
    'S6': 'reach',
    'S7': 'grasp',
}
FOUR_GESTURE_NAMES = {
    'reach': 'move the tool to the object',
    'grasp': 'close on the object',
    'lift': 'raise the object',
    'handover': 'pass the object to the other arm',
}


def relabelled(trial: Trial, labels: dict[str, str]) -> Trial:
    """Return ``trial`` with each segment's label renamed through ``labels``."""
    segments = [replace(s, surgeme=labels[s.surgeme]) for s in trial.segments]
    classes = tuple(dict.fromkeys(labels[c] for c in trial.classes))
    return replace(trial, segments=segments, classes=classes).with_classes(classes)


def write_lab_recordings(
    folder: Path,
    robot: str,
    *,
    subjects: int,
    trials: int,
    seed: int,
    gestures: Optional[dict[str, str]] = None,
    storage: str = 'mcap',
) -> list[Path]:
    """Simulate a lab's recordings of ``robot``: one folder per operator, bags and CSVs.

    The kinematics are :mod:`desk_ros.io.synthetic`'s (written first as DESK files under
    ``folder/native``, then read back); ``gestures`` renames the labels (a vocabulary of
    the lab's own). The right arm's stamps are jittered by up to 3 ms.
    """
    from desk_ros.io import synthetic
    from desk_ros.io.readers import load_folder

    folder = Path(folder)
    native = folder / 'native'
    synthetic.generate(native, robot, subjects=subjects, trials=trials, seed=seed)
    mapping = ROBOTS[robot] if robot in ROBOTS else ROBOTS['desk']
    written = []
    for k, trial in enumerate(load_folder(native, robot).trials):
        if gestures is not None:
            trial = relabelled(trial, gestures)
        bag = folder / 'bags' / trial.subject / f'{trial.subject}_{trial.trial}'
        bag.parent.mkdir(parents=True, exist_ok=True)
        write_lab_bag(
            trial, bag, mapping, storage=storage, jitter_arm='right', jitter_s=0.003, seed=seed + k
        )
        written.append(bag)
    (folder / synthetic.SYNTHETIC_MARK).write_text(
        f'Synthetic lab recordings written by desk_ros.io.lab_bags: robot {robot}, {subjects} '
        f'subjects x {trials} trials, seed {seed}. Not real data.\n',
        encoding='utf-8',
    )
    return written
