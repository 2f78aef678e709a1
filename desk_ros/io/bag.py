# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 files: DESK trials written (conversion), any robot's bags read (replay, training).

:func:`read_bag` decodes the four inputs on the topics an
:class:`~desk_ros.core.inputs.InputMapping` names (the node's own by default), the annotations
and the trial metadata; :func:`write_annotated_copy` carries a person's annotations into a copy
of a bag. Topics of the bags ``convert`` writes (DESIGN.md): ``/desk/{left,right}/pose``
(PoseStamped) and ``/desk/{left,right}/gripper`` (JointState, ``position[0]`` = opening in
[0, 1]) with sensor-data QoS; ``/desk/annotations`` (one std_msgs/String
of JSON per segment, at its start) and ``/desk/trial`` (JSON metadata,
transient local). Header stamps and bag times are the recording clock. At
one stamp, a replay must deliver what the recognizer's training assumed was
already there when the reference arm's pose triggers a label: gripper
readings are logged 2 ns and the other arm's pose 1 ns before the
reference pose of the same stamp.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path
import shutil
from typing import Mapping, Optional

import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosbags.rosbag2 import ReaderError, StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from desk_ros.core.frames import matrix_from_rpy, quaternion_from_matrix
from desk_ros.core.inputs import INPUT_TYPES, KINDS, ROBOTS, InputMapping, input_topic
from desk_ros.core.recognizer_status import InputKind
from desk_ros.core.stamps import sec_nanosec, stamp_key, stamp_seconds
from desk_ros.core.trial import ARMS, REFERENCE_ARM, Segment, Trial
from desk_ros.errors import DeskError
from desk_ros.io.annotation_csv import AnnotatedSegment
from desk_ros.io.errors import InputError

__all__ = [
    'ANNOTATION_TOPIC',
    'BagContents',
    'BagMessage',
    'CONVERTER_VERSION',
    'ConversionSummary',
    'EXPECTED_TYPES',
    'JOINTS',
    'LATCHED_QOS',
    'POSE',
    'RELIABLE_QOS',
    'SENSOR_QOS',
    'STRING',
    'TRIAL_TOPIC',
    'TYPESTORE',
    'gripper_topic',
    'header_at',
    'joint_cdr',
    'pose_cdr',
    'pose_topic',
    'read_bag',
    'trial_metadata',
    'write_annotated_copy',
    'write_bag',
]

CONVERTER_VERSION = '0.1.0'
ANNOTATION_TOPIC = '/desk/annotations'
TRIAL_TOPIC = '/desk/trial'
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
POSE = INPUT_TYPES['pose']
JOINTS = INPUT_TYPES['gripper']
STRING = 'std_msgs/msg/String'
_INFINITE = QosTime(sec=9223372036, nsec=854775807)


def _qos(reliability, durability, depth) -> Qos:
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=durability,
        deadline=_INFINITE,
        lifespan=_INFINITE,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_INFINITE,
        avoid_ros_namespace_conventions=False,
    )


SENSOR_QOS = _qos(QosReliability.BEST_EFFORT, QosDurability.VOLATILE, 5)
LATCHED_QOS = _qos(QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, 1)
RELIABLE_QOS = _qos(QosReliability.RELIABLE, QosDurability.VOLATILE, 100)


def pose_topic(arm: str) -> str:
    return '/' + input_topic(arm, 'pose')


def gripper_topic(arm: str) -> str:
    return '/' + input_topic(arm, 'gripper')


@dataclass
class ConversionSummary:
    """What one conversion read, wrote and dropped (with the reasons)."""

    bag: Path
    rows_read: int
    messages: dict[str, int]
    dropped: dict[str, int] = field(default_factory=dict)

    def text(self) -> str:
        written = sum(v for k, v in self.messages.items() if k.endswith('/pose'))
        dropped = ', '.join(f'{n} {why}' for why, n in sorted(self.dropped.items())) or 'none'
        return (
            f'{self.bag}: {self.rows_read} kinematic rows read, {written} written as poses '
            f'(each with its gripper reading), dropped: {dropped}'
        )


def _stamp(seconds: float):
    sec, nanosec = sec_nanosec(seconds)
    return TYPESTORE.types['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec), stamp_key(
        seconds
    )


def _string(text: str):
    return TYPESTORE.serialize_cdr(TYPESTORE.types[STRING](data=text), STRING)


def header_at(seconds: float, frame_id: str):
    """Return a std_msgs/Header stamped ``seconds``."""
    return TYPESTORE.types['std_msgs/msg/Header'](stamp=_stamp(seconds)[0], frame_id=frame_id)


def joint_cdr(header, name: str, reading: float) -> bytes:
    """Return a serialised JointState of one joint's ``reading`` (the gripper input)."""
    joint = TYPESTORE.types[JOINTS](
        header=header,
        name=[name],
        position=np.array([reading]),
        velocity=np.empty(0),
        effort=np.empty(0),
    )
    return TYPESTORE.serialize_cdr(joint, JOINTS)


def pose_cdr(header, position, quaternion_xyzw) -> bytes:
    """Return a serialised PoseStamped of a position (m) and an x y z w quaternion."""
    types = TYPESTORE.types
    x, y, z = position
    qx, qy, qz, qw = quaternion_xyzw
    pose = types[POSE](
        header=header,
        pose=types['geometry_msgs/msg/Pose'](
            position=types['geometry_msgs/msg/Point'](x=x, y=y, z=z),
            orientation=types['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw),
        ),
    )
    return TYPESTORE.serialize_cdr(pose, POSE)


def _annotation(row: AnnotatedSegment) -> bytes:
    """Return the /desk/annotations message of one segment (std_msgs/String of JSON)."""
    seg = row.segment
    return _string(
        json.dumps(
            {
                'surgeme': seg.surgeme,
                'start': seg.start,
                'end': seg.end,
                'passed': seg.passed,
                'line': seg.line,
                'outcome_given': row.outcome_given,
            }
        )
    )


def trial_metadata(trial: Trial) -> dict[str, object]:
    """Return what a replay needs to know about where a bag came from."""
    return {
        'robot': trial.robot,
        'subject': trial.subject,
        'trial': trial.trial,
        'source_files': list(trial.source_files),
        'converter': f'desk_ros {CONVERTER_VERSION}',
        'reference_arm': REFERENCE_ARM,
        'frame': 'x y z m; orientation quaternion; gripper opening 0..1',
        **({'derived_labels': trial.derived_labels} if trial.derived_labels else {}),
    }


def write_bag(trial: Trial, path: Path, storage: str = 'mcap') -> ConversionSummary:
    """Write one trial as a rosbag2 (metadata version 9, Jazzy)."""
    plugin = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}[storage]
    path = Path(path)
    counts = {}
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        info = writer.add_connection(
            TRIAL_TOPIC, STRING, typestore=TYPESTORE, offered_qos_profiles=[LATCHED_QOS]
        )
        notes = writer.add_connection(
            ANNOTATION_TOPIC, STRING, typestore=TYPESTORE, offered_qos_profiles=[RELIABLE_QOS]
        )
        start_ns = _stamp(min(trial.arms[a].time[0] for a in ARMS))[1]
        writer.write(info, start_ns, _string(json.dumps(trial_metadata(trial))))
        counts[TRIAL_TOPIC] = 1
        for seg in trial.segments:
            writer.write(
                notes,
                _stamp(seg.start)[1],
                _annotation(AnnotatedSegment(seg, trial.outcomes_given)),
            )
        counts[ANNOTATION_TOPIC] = len(trial.segments)
        for arm in ARMS:
            series = trial.arms[arm]
            poses = writer.add_connection(
                pose_topic(arm), POSE, typestore=TYPESTORE, offered_qos_profiles=[SENSOR_QOS]
            )
            grippers = writer.add_connection(
                gripper_topic(arm), JOINTS, typestore=TYPESTORE, offered_qos_profiles=[SENSOR_QOS]
            )
            quats = quaternion_from_matrix(matrix_from_rpy(series.frame[:, 3:6]))
            lead = 0 if arm == REFERENCE_ARM else 1
            for i, seconds in enumerate(series.time):
                ns = stamp_key(seconds)
                header = header_at(seconds, f'{trial.robot}_base')
                writer.write(
                    grippers, ns - 2, joint_cdr(header, f'{arm}_gripper', series.frame[i, 6])
                )
                writer.write(poses, ns - lead, pose_cdr(header, series.frame[i, :3], quats[i]))
            counts[pose_topic(arm)] = counts[gripper_topic(arm)] = len(series)
    dropped = {k: v for k, v in trial.report.counts.items() if k.endswith('_rows_dropped')}
    return ConversionSummary(path, int(trial.report.counts['rows_read']), counts, dropped)


@dataclass(frozen=True)
class BagMessage:
    """One input message of a bag, decoded to what the recognizer takes."""

    topic: str
    log_ns: int
    stamp: float
    arm: str
    kind: InputKind
    values: tuple[float, ...]  # (x, y, z, qx, qy, qz, qw) or (raw gripper reading,)
    raw: bytes
    msgtype: str


@dataclass
class BagContents:
    """A bag's inputs in log order, its annotations and metadata, and the mapping read with."""

    messages: list[BagMessage]
    annotations: list[AnnotatedSegment]
    metadata: dict[str, object]
    mapping: InputMapping = ROBOTS['desk']
    topics: dict[str, str] = field(default_factory=dict)  # every topic of the bag -> its type

    @property
    def segments(self) -> list[Segment]:
        """The annotated segments, labels indexed in the order the bag first names them."""
        return [a.segment for a in self.annotations]

    def labelled(self, classes: tuple[str, ...], where: object) -> list[Segment]:
        """Return the segments indexed into ``classes``; refuse a label they lack."""
        unknown = sorted({s.surgeme for s in self.segments} - set(classes))
        if unknown:
            raise InputError(
                f'{where}: annotated with {", ".join(unknown)}, which the model does not know '
                f'(its classes: {", ".join(classes)})'
            )
        return [s.indexed(classes) for s in self.segments]


EXPECTED_TYPES = {'pose': POSE, 'gripper': JOINTS}


def read_bag(path: Path, mapping: InputMapping = ROBOTS['desk']) -> BagContents:
    """Decode a bag: the inputs on ``mapping``'s topics, its annotations and metadata.

    A bag that cannot be read (missing or broken metadata, truncated storage, malformed
    annotation or trial messages), lacks a mapped topic or carries one with another message
    type raises :class:`DeskError` naming it.
    """
    try:
        return _read_bag(Path(path), mapping)
    except (
        AnyReaderError,
        ReaderError,
        OSError,
        EOFError,
        KeyError,
        TypeError,
        ValueError,
    ) as exc:
        if isinstance(exc, DeskError):
            raise
        raise InputError(f'{path}: cannot read the bag: {type(exc).__name__}: {exc}') from exc


def _read_bag(path: Path, mapping: InputMapping) -> BagContents:
    messages, annotations, metadata = [], [], {}
    inputs = {mapping.bag_topic(a, k): (a, k) for a in ARMS for k in KINDS}
    labels: list[str] = []
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        missing = [t for t in inputs if t not in topics]
        if missing:
            raise InputError(
                f'{path}: no messages on {", ".join(missing)} (mapped to the '
                f'{", ".join(f"{a} {k}" for a, k in (inputs[t] for t in missing))} input); '
                f'the bag has {", ".join(sorted(topics)) or "no topics"}: map its topics with '
                '--robot or --topic'
            )
        for topic, (_, kind) in inputs.items():
            if topics[topic] != EXPECTED_TYPES[kind]:
                raise InputError(
                    f'{path}: {topic} carries {topics[topic]}, the {kind} input takes '
                    f'{EXPECTED_TYPES[kind]}'
                )
        wanted = [
            c
            for c in reader.connections
            if c.topic in inputs or c.topic in (TRIAL_TOPIC, ANNOTATION_TOPIC)
        ]
        for conn, log_ns, raw in reader.messages(connections=wanted):
            if conn.topic == TRIAL_TOPIC:
                metadata = json.loads(reader.deserialize(raw, conn.msgtype).data)
            elif conn.topic == ANNOTATION_TOPIC:
                s = json.loads(reader.deserialize(raw, conn.msgtype).data)
                if s['surgeme'] not in labels:
                    labels.append(s['surgeme'])
                segment = Segment(s['surgeme'], s['start'], s['end'], s['passed'], s['line'], -1)
                annotations.append(AnnotatedSegment(segment, s.get('outcome_given', True)))
            else:
                arm, kind = inputs[conn.topic]
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = stamp_seconds(msg.header.stamp)
                if kind == 'pose':
                    p, q = msg.pose.position, msg.pose.orientation
                    values = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
                else:
                    values = (float(msg.position[0]) if len(msg.position) else float('nan'),)
                messages.append(
                    BagMessage(
                        conn.topic, log_ns, stamp, arm, kind, values, bytes(raw), conn.msgtype
                    )
                )
    indexed = [
        AnnotatedSegment(a.segment.indexed(tuple(labels)), a.outcome_given) for a in annotations
    ]
    return BagContents(messages, indexed, metadata, mapping, topics)


def write_annotated_copy(
    source: Path,
    target: Path,
    rows: list[AnnotatedSegment],
    *,
    provenance: Optional[Mapping[str, object]] = None,
) -> int:
    """Copy the bag ``source`` to ``target`` with ``rows`` as its /desk/annotations.

    Every other topic is copied message for message (raw bytes, log times, QoS); annotations
    the source had are replaced. ``provenance`` (where the annotations came from) joins the
    /desk/trial metadata, a message of its own where the source has none. The copy keeps the
    source's storage format. Returns the messages copied. Nothing is left at ``target`` if
    the copy fails.
    """
    source, target = Path(source), Path(target)
    if target.exists():
        raise InputError(f'{target}: already exists; remove it or choose another name')
    try:
        copied = _copy_with_annotations(source, target, rows, dict(provenance or {}))
    except BaseException as exc:
        if target.exists():
            shutil.rmtree(target)
        if isinstance(exc, (AnyReaderError, ReaderError, OSError, KeyError, ValueError)):
            raise InputError(
                f'{source}: cannot copy the bag: {type(exc).__name__}: {exc}'
            ) from exc
        raise
    return copied


def _copy_with_annotations(
    source: Path, target: Path, rows: list[AnnotatedSegment], provenance: dict[str, object]
) -> int:
    with AnyReader([source], default_typestore=TYPESTORE) as reader:
        storage = _storage_of(source)
        with Writer(target, version=9, storage_plugin=storage) as writer:
            added = {}
            has_trial = any(c.topic == TRIAL_TOPIC for c in reader.connections)
            if provenance and not has_trial:
                info = writer.add_connection(
                    TRIAL_TOPIC, STRING, typestore=TYPESTORE, offered_qos_profiles=[LATCHED_QOS]
                )
                first = min((r.segment.start for r in rows), default=0.0)
                writer.write(info, _stamp(first)[1], _string(json.dumps(provenance)))
            for conn in reader.connections:
                if conn.topic == ANNOTATION_TOPIC:
                    continue
                known = conn.msgtype in TYPESTORE.fielddefs
                added[conn.id] = writer.add_connection(
                    conn.topic,
                    conn.msgtype,
                    typestore=TYPESTORE if known else None,
                    msgdef=None if known else conn.msgdef.data,
                    rihs01=None if known else conn.digest,
                    serialization_format=conn.ext.serialization_format,
                    offered_qos_profiles=conn.ext.offered_qos_profiles,
                )
            notes = writer.add_connection(
                ANNOTATION_TOPIC, STRING, typestore=TYPESTORE, offered_qos_profiles=[RELIABLE_QOS]
            )
            copied = 0
            for conn, log_ns, raw in reader.messages():
                if conn.id in added:
                    if provenance and conn.topic == TRIAL_TOPIC:
                        metadata = json.loads(reader.deserialize(raw, conn.msgtype).data)
                        raw = _string(json.dumps({**metadata, **provenance}))
                    writer.write(added[conn.id], log_ns, raw)
                    copied += 1
            for row in rows:
                writer.write(notes, _stamp(row.segment.start)[1], _annotation(row))
    return copied


def _storage_of(path: Path) -> StoragePlugin:
    """Return the storage plugin of the bag at ``path`` (MCAP or sqlite3)."""
    files = [p.suffix for p in Path(path).iterdir()]
    if '.mcap' in files:
        return StoragePlugin.MCAP
    if '.db3' in files:
        return StoragePlugin.SQLITE3
    raise InputError(f'{path}: neither an MCAP nor a sqlite3 bag')
