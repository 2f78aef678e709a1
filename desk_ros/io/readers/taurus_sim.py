# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Taurus II simulator logs: ``ut x y z rx ry rz J0..J6 gs`` (inches, radians, 30..100)."""

from __future__ import annotations

from pathlib import Path

from desk_ros.core.frames import common_frame, matrix_from_rpy, normalise_opening
from desk_ros.core.trial import ArmSeries, LoadReport
from desk_ros.io.readers.common import arm_series, read_table
from desk_ros.io.readers.format import RobotFormat
from desk_ros.io.readers.taurus import GRIPPER_CLOSED, GRIPPER_OPEN

__all__ = ['FORMAT', 'METRES_PER_INCH', 'WIDTH', 'read_arm']

WIDTH = 15
METRES_PER_INCH = 0.0254


def read_arm(path: Path, report: LoadReport) -> ArmSeries:
    """One simulated arm; ``rx ry rz`` are read as roll, pitch, yaw of our convention."""
    values, _, _ = read_table(path, None, width=WIDTH, report=report)
    opening, outside = normalise_opening(values[:, 14], GRIPPER_CLOSED, GRIPPER_OPEN)
    report.count('gripper_readings_clipped', outside)
    frame = common_frame(
        values[:, 1:4] * METRES_PER_INCH, matrix_from_rpy(values[:, 4:7]), opening
    )
    return arm_series(values[:, 0], frame, joints=values[:, 7:14], path=path, report=report)


FORMAT = RobotFormat(
    robot='taurus_sim',
    arm_files={
        'left': '{subject}_{trial}_sim_left.txt',
        'right': '{subject}_{trial}_sim_right.txt',
    },
    read_arm=read_arm,
    nominal_rate_hz=60.0,
    description=(
        'Taurus II simulator: inches, roll pitch yaw in radians, gripper 30 (closed) to 100 (open)'
    ),
)
