# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""da Vinci Research Kit logs: ``time, j1..j6, qx qy qz qw, x y z, jaw`` (m, rad)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from desk_ros.core.frames import common_frame, matrix_from_quaternion, normalise_opening
from desk_ros.core.trial import ArmSeries, LoadReport
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.readers.common import ROTATION_TOLERANCE, arm_series, read_table
from desk_ros.io.readers.format import RobotFormat

__all__ = ['FORMAT', 'WIDTH', 'read_arm']

WIDTH = 15
JAW_CLOSED, JAW_OPEN = 0.0, 1.0  # radians; the PSM jaw opens to about 1 rad in peg transfer


def read_arm(path: Path, report: LoadReport) -> ArmSeries:
    """One PSM log in the common frame; the jaw angle is mapped from [0, 1] rad."""
    values, _, numbers = read_table(path, ',', width=WIDTH, report=report)
    norms = np.linalg.norm(values[:, 7:11], axis=1)
    bad = np.abs(norms - 1.0) > ROTATION_TOLERANCE
    if bad.any():
        raise DeskFormatError(
            path,
            int(numbers[bad.argmax()]),
            f'not a unit quaternion (norm {norms[bad.argmax()]:.3g})',
        )
    opening, outside = normalise_opening(values[:, 14], JAW_CLOSED, JAW_OPEN)
    report.count('gripper_readings_clipped', outside)
    frame = common_frame(values[:, 11:14], matrix_from_quaternion(values[:, 7:11]), opening)
    return arm_series(values[:, 0], frame, joints=values[:, 1:7], path=path, report=report)


FORMAT = RobotFormat(
    robot='dvrk',
    arm_files={'left': '{subject}_{trial}_PSM2.txt', 'right': '{subject}_{trial}_PSM1.txt'},
    read_arm=read_arm,
    nominal_rate_hz=100.0,
    description=(
        'dVRK: metres, quaternion x y z w, joints in radians, jaw in radians; '
        'PSM2 left, PSM1 right'
    ),
)
