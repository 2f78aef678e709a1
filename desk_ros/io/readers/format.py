# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What a reader must know about one robot's native files."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from desk_ros.core.trial import ArmSeries, LoadReport

__all__ = ['RobotFormat']


@dataclass(frozen=True)
class RobotFormat:
    """One robot's file layout and its conversion to the common frame.

    ``arm_files`` maps each arm to a file name pattern with ``{subject}``
    and ``{trial}`` fields; ``read_arm`` turns one such file into an
    :class:`ArmSeries` in metres, radians and openings in [0, 1].
    """

    robot: str
    arm_files: dict[str, str]
    read_arm: Callable[[Path, LoadReport], ArmSeries]
    nominal_rate_hz: float
    description: str

    def arm_path(self, folder: Path, *, subject: str, trial: str, arm: str) -> Path:
        """Where this robot keeps one arm's file of a trial."""
        return Path(folder) / self.arm_files[arm].format(subject=subject, trial=trial)
