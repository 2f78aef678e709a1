# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The two input messages read from their serialized (CDR) bytes, only the fields used.

rclpy's deserialisation builds a Python object per nested message (a PoseStamped is six):
20-25 µs a message here, a tenth of a core at four topics of 1 kHz. The recognizer needs a
stamp and seven numbers of a pose, a stamp and ``position[0]`` of a gripper's JointState;
this reads those from the bytes the subscription takes (``raw=True``) in 2-3 µs. The layout is
OMG CDR (XCDR1, as rmw serializes ROS messages): a 4-byte encapsulation header whose first two
bytes say the byte order, then the fields, each aligned to its size counted from the end of
that header. Equality with rclpy's deserialisation is tested on both byte orders.
"""

from __future__ import annotations

import struct

from desk_ros.core.reception import Sample
from desk_ros.core.stamps import seconds
from desk_ros.ros.errors import NodeError

__all__ = [
    'MAX_JOINT_NAMES',
    'WireError',
    'read_gripper',
    'read_pose',
]

# a JointState naming more joints is no gripper's, and is refused unread: its names must be
# skipped one by one to reach position[0] (100,000 names took 30 ms a message, a node at 100 Hz
# fell seconds behind and its diagnostics stopped)
MAX_JOINT_NAMES = 1000

# the encapsulation header's representation id: plain CDR, big or little endian
_BYTE_ORDER = {b'\x00\x00': '>', b'\x00\x01': '<'}
_HEADER = 4  # bytes of the encapsulation header; alignment counts from its end
_STAMP = {order: struct.Struct(order + 'iII') for order in _BYTE_ORDER.values()}
_COUNT = {order: struct.Struct(order + 'I') for order in _BYTE_ORDER.values()}
_POSE = {order: struct.Struct(order + '7d') for order in _BYTE_ORDER.values()}
_DOUBLE = {order: struct.Struct(order + 'd') for order in _BYTE_ORDER.values()}


class WireError(NodeError):
    """Bytes that are not a message of the expected type in a byte order rmw writes."""


def _aligned(offset: int, size: int) -> int:
    return offset + (-offset) % size


def _header(data: bytes) -> tuple[str, float, int]:
    """Return (byte order, stamp in s, offset past its frame_id) of a std_msgs/Header."""
    order = _BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        raise WireError(f'unknown CDR representation {bytes(data[:2]).hex()}')
    sec, nanosec, frame_id_length = _STAMP[order].unpack_from(data, _HEADER)
    end = 12 + frame_id_length  # the string's bytes, NUL included
    if _HEADER + end > len(data):
        raise WireError(f'frame_id of {frame_id_length} bytes runs past the message end')
    return order, seconds(sec, nanosec), end


def read_pose(data: bytes) -> Sample:
    """Read a serialized geometry_msgs/msg/PoseStamped: its stamp, x y z, quaternion x y z w."""
    try:
        order, stamp, offset = _header(data)
        values = _POSE[order].unpack_from(data, _HEADER + _aligned(offset, 8))
    except struct.error as exc:
        raise WireError(f'PoseStamped of {len(data)} bytes too short: {exc}') from None
    return Sample(stamp, values)


def read_gripper(data: bytes) -> Sample:
    """Read a serialized sensor_msgs/msg/JointState's stamp and first position (if any)."""
    try:
        order, stamp, offset = _header(data)
        count = _COUNT[order]
        offset = _aligned(offset, 4)
        (names,) = count.unpack_from(data, _HEADER + offset)
        if names > MAX_JOINT_NAMES:
            raise WireError(
                f'JointState naming {names} joints, more than {MAX_JOINT_NAMES}: not a '
                "gripper's, not read"
            )
        offset += 4
        for _ in range(names):  # skip the joint names
            offset = _aligned(offset, 4)
            (length,) = count.unpack_from(data, _HEADER + offset)
            offset += 4 + length
        offset = _aligned(offset, 4)
        (positions,) = count.unpack_from(data, _HEADER + offset)
        if positions == 0:
            return Sample(stamp, ())
        (reading,) = _DOUBLE[order].unpack_from(data, _HEADER + _aligned(offset + 4, 8))
    except struct.error as exc:
        raise WireError(f'JointState of {len(data)} bytes too short: {exc}') from None
    return Sample(stamp, (reading,))
