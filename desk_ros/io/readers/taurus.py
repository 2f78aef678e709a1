# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""SRI Taurus II logs: 20 space-separated columns, micro-units, gripper 30..100."""

from __future__ import annotations

from pathlib import Path

from desk_ros.core.frames import common_frame, normalise_opening
from desk_ros.core.trial import ArmSeries, LoadReport
from desk_ros.io.readers.common import arm_series, check_rotations, read_table
from desk_ros.io.readers.format import RobotFormat

__all__ = ['FORMAT', 'WIDTH', 'read_arm']

WIDTH = 20
GRIPPER_CLOSED, GRIPPER_OPEN = 30.0, 100.0


def read_arm(path: Path, report: LoadReport) -> ArmSeries:
    """``time, rot x1e6 (9), tr_x tr_y tr_z, x y z (um), yaw pitch roll x1e6, gs``.

    Orientation comes from the rotation matrix (the logged Euler angles are
    redundant with it); position from ``x y z`` in microns.
    """
    values, _, numbers = read_table(path, None, width=WIDTH, report=report)
    opening, outside = normalise_opening(values[:, 19], GRIPPER_CLOSED, GRIPPER_OPEN)
    report.count('gripper_readings_clipped', outside)
    rot = values[:, 1:10].reshape(-1, 3, 3) / 1e6
    check_rotations(rot, path, numbers)
    frame = common_frame(values[:, 13:16] / 1e6, rot, opening)
    return arm_series(values[:, 0], frame, joints=None, path=path, report=report)


FORMAT = RobotFormat(
    robot='taurus',
    arm_files={
        'left': '{subject}_{trial}_left_kinematics.txt',
        'right': '{subject}_{trial}_right_kinematics.txt',
    },
    read_arm=read_arm,
    nominal_rate_hz=250.0,
    description='SRI Taurus II: rotation x1e6, microns, gripper 30 (closed) to 100 (open)',
)
