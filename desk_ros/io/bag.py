# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 files of DESK trials: writing (conversion) and reading (replay).

Topics (DESIGN.md): ``/desk/{left,right}/pose`` (PoseStamped) and
``/desk/{left,right}/gripper`` (JointState, ``position[0]`` = opening in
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
from desk_ros.core.recognizer import InputKind, input_topic
from desk_ros.core.stamps import sec_nanosec, stamp_key, stamp_seconds
from desk_ros.core.trial import ARMS, REFERENCE_ARM, Segment, Trial
from desk_ros.errors import DeskError
from desk_ros.io.errors import InputError

CONVERTER_VERSION = '0.1.0'
ANNOTATION_TOPIC = '/desk/annotations'
TRIAL_TOPIC = '/desk/trial'
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
POSE = 'geometry_msgs/msg/PoseStamped'
JOINTS = 'sensor_msgs/msg/JointState'
STRING = 'std_msgs/msg/String'
_ZERO = QosTime(sec=0, nsec=0)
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
    }


def write_bag(trial: Trial, path: Path, storage: str = 'mcap') -> ConversionSummary:
    """Write one trial as a rosbag2 (metadata version 9, Jazzy)."""
    types = TYPESTORE.types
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
                _string(
                    json.dumps(
                        {
                            'surgeme': seg.surgeme,
                            'start': seg.start,
                            'end': seg.end,
                            'passed': seg.passed,
                            'line': seg.line,
                        }
                    )
                ),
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
                stamp, ns = _stamp(seconds)
                header = types['std_msgs/msg/Header'](stamp=stamp, frame_id=f'{trial.robot}_base')
                joint = types[JOINTS](
                    header=header,
                    name=[f'{arm}_gripper'],
                    position=np.array([series.frame[i, 6]]),
                    velocity=np.empty(0),
                    effort=np.empty(0),
                )
                writer.write(grippers, ns - 2, TYPESTORE.serialize_cdr(joint, JOINTS))
                x, y, z = series.frame[i, :3]
                qx, qy, qz, qw = quats[i]
                pose = types[POSE](
                    header=header,
                    pose=types['geometry_msgs/msg/Pose'](
                        position=types['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                        orientation=types['geometry_msgs/msg/Quaternion'](x=qx, y=qy, z=qz, w=qw),
                    ),
                )
                writer.write(poses, ns - lead, TYPESTORE.serialize_cdr(pose, POSE))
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
    values: tuple[float, ...]  # (x, y, z, qx, qy, qz, qw) or (opening,)
    raw: bytes
    msgtype: str


@dataclass
class BagContents:
    """A bag's inputs in log order, its annotated segments and metadata."""

    messages: list[BagMessage]
    segments: list[Segment]
    metadata: dict[str, object]


def read_bag(path: Path) -> BagContents:
    """Decode a bag written by :func:`write_bag` (or recorded with the same topics).

    A bag that cannot be read (missing or broken metadata, truncated storage,
    malformed annotation or trial messages) raises :class:`DeskError` naming it.
    """
    try:
        return _read_bag(Path(path))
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


def _read_bag(path: Path) -> BagContents:
    messages, segments, metadata = [], [], {}
    kinds = {pose_topic(a): (a, 'pose') for a in ARMS}
    kinds.update({gripper_topic(a): (a, 'gripper') for a in ARMS})
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        for conn, log_ns, raw in reader.messages():
            if conn.topic == TRIAL_TOPIC:
                metadata = json.loads(reader.deserialize(raw, conn.msgtype).data)
            elif conn.topic == ANNOTATION_TOPIC:
                s = json.loads(reader.deserialize(raw, conn.msgtype).data)
                segments.append(
                    Segment(s['surgeme'], s['start'], s['end'], s['passed'], s['line'])
                )
            elif conn.topic in kinds:
                arm, kind = kinds[conn.topic]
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
    return BagContents(messages, segments, metadata)
