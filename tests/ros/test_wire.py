# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The node reads its inputs' bytes as rclpy would deserialise them, in either byte order."""

import random
import struct

from geometry_msgs.msg import PoseStamped
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from desk_ros.core.stamps import stamp_seconds
from desk_ros.ros.wire import MAX_JOINT_NAMES, WireError, read_gripper, read_pose

pytestmark = pytest.mark.runtime


def _stamped(msg, rng: random.Random, frame_id: str):
    msg.header.frame_id = frame_id
    msg.header.stamp.sec = rng.randint(-(2**31), 2**31 - 1)
    msg.header.stamp.nanosec = rng.randint(0, 999_999_999)
    return msg


def test_poses_read_from_their_bytes_equal_rclpy_deserialisation_for_every_alignment():
    rng = random.Random(3)
    for length in range(17):  # every padding the frame_id can leave before the doubles
        pose = _stamped(PoseStamped(), rng, 'f' * length)
        values = [rng.uniform(-5, 5) for _ in range(7)]
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.y, p.z, q.x, q.y, q.z, q.w = values
        sample = read_pose(serialize_message(pose))
        assert sample.stamp == stamp_seconds(pose.header.stamp)
        assert list(sample.values) == values


def test_grippers_read_from_their_bytes_give_the_first_position_after_any_names():
    rng = random.Random(4)
    for case in range(200):
        joint = _stamped(JointState(), rng, 'g' * rng.randint(0, 9))
        joint.name = ['j' * rng.randint(0, 7) for _ in range(rng.randint(0, 3))]
        joint.position = [rng.uniform(-2, 2) for _ in range(rng.randint(0, 3))]
        joint.velocity = [1.0] * rng.randint(0, 2)
        sample = read_gripper(serialize_message(joint))
        assert sample.stamp == stamp_seconds(joint.header.stamp), case
        assert sample.values == tuple(joint.position[:1]), case  # () without positions


def test_big_endian_bytes_read_the_same():
    # rmw writes little endian here; CDR allows either, marked in the encapsulation header
    frame_id = b'arm\x00'
    header = b'\x00\x00\x00\x00' + struct.pack('>iII', 7, 250_000_000, len(frame_id)) + frame_id
    pose = header + struct.pack('>7d', 0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0)  # already 8-aligned
    assert read_pose(pose) == (7.25, (0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0))
    names = struct.pack('>I', 1) + struct.pack('>I', 2) + b'j\x00'
    positions = b'\x00\x00' + struct.pack('>I', 1) + struct.pack('>d', 0.75)  # 8-aligned
    assert read_gripper(header + names + positions) == (7.25, (0.75,))


def test_bytes_that_are_not_such_a_message_are_refused_with_what_was_wrong():
    pose = serialize_message(PoseStamped())
    with pytest.raises(WireError, match='unknown CDR representation 0007'):
        read_pose(b'\x00\x07' + pose[2:])  # XCDR2, which rmw does not write for these types
    with pytest.raises(WireError, match='PoseStamped of 30 bytes too short'):
        read_pose(pose[:30])
    with pytest.raises(WireError, match='frame_id of 1000 bytes runs past'):
        read_gripper(pose[:12] + struct.pack('<I', 1000) + pose[16:])


def test_a_joint_state_naming_more_joints_than_any_gripper_is_refused_unread():
    """Reaching position[0] means skipping every name: 100,000 of them cost 30 ms a message."""
    many = JointState(name=['j'] * (MAX_JOINT_NAMES + 1), position=[0.5])
    with pytest.raises(WireError, match=f'naming {MAX_JOINT_NAMES + 1} joints, more than'):
        read_gripper(serialize_message(many))
    most = JointState(name=['j'] * MAX_JOINT_NAMES, position=[0.5])
    assert read_gripper(serialize_message(most)).values == (0.5,)
