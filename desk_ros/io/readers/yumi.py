# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""ABB YuMi logs: ``time, 7 joints (deg), x y z (m), 3x3 rotation, True/False``."""

from __future__ import annotations

from pathlib import Path
import re

import numpy as np

from desk_ros.core.frames import common_frame
from desk_ros.core.trial import ArmSeries, LoadReport
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.readers.common import arm_series, check_rotations, read_table
from desk_ros.io.readers.format import RobotFormat

__all__ = ['FORMAT', 'GLUED_COLUMN', 'WIDTH', 'read_arm', 'split_glued']

WIDTH = 21
GLUED_COLUMN = 10  # tr_z and rot_00 logged with no comma between them
_GLUED = re.compile(r'^([-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?)([-+]\d*\.?\d+(?:[eE][-+]?\d+)?)$')


def split_glued(fields: list[str], path: Path, number: int) -> list[str]:
    """Split the ``tr_z`` and ``rot_00`` fields a logging bug glued together.

    Only a glued pair whose second number carries a sign can be split
    unambiguously; anything else raises.
    """
    if len(fields) != WIDTH - 1:
        return fields
    match = _GLUED.match(fields[GLUED_COLUMN])
    if match is None:
        raise DeskFormatError(
            path,
            number,
            f'20 fields and field {GLUED_COLUMN + 1} '
            f'({fields[GLUED_COLUMN]!r}) is not two glued numbers',
        )
    return fields[:GLUED_COLUMN] + [match.group(1), match.group(2)] + fields[GLUED_COLUMN + 1 :]


def read_arm(path: Path, report: LoadReport) -> ArmSeries:
    """One YuMi arm log in the common frame; gripper ``True`` means closed."""
    glued = []

    def fix(fields: list[str], path_: Path, number: int) -> list[str]:
        repaired = split_glued(fields, path_, number)
        if repaired is not fields:
            glued.append(number)
        return repaired

    values, gripper, numbers = read_table(
        path, ',', width=WIDTH, report=report, fix=fix, text_last=True
    )
    report.count('glued_fields_split', len(glued))
    closed = np.empty(len(gripper))
    for i, state in enumerate(gripper):
        if state not in ('True', 'False'):
            raise DeskFormatError(
                path, int(numbers[i]), f'gripper must be True or False, found {state!r}'
            )
        closed[i] = state == 'True'
    rot = values[:, 11:20].reshape(-1, 3, 3)
    check_rotations(rot, path, numbers)
    frame = common_frame(values[:, 8:11], rot, 1.0 - closed)
    return arm_series(
        values[:, 0], frame, joints=np.radians(values[:, 1:8]), path=path, report=report
    )


FORMAT = RobotFormat(
    robot='yumi',
    arm_files={
        'left': '{subject}_{trial}_yumi_left.txt',
        'right': '{subject}_{trial}_yumi_right.txt',
    },
    read_arm=read_arm,
    nominal_rate_hz=8.5,
    description=(
        'ABB YuMi: metres, rotation matrix, joints in degrees, gripper True (closed) / False'
    ),
)
