# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The real DESK trials the Taurus benches read: ``--desk FOLDER``, each robot's labelled ones."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Optional

from desk_ros.core.trial import Trial
from desk_ros.io.readers import load_folder


def labelled_trials(
    description: str, argv: Optional[list[str]] = None
) -> tuple[list[Trial], list[Trial]]:
    """Parse ``--desk`` and return the labelled Taurus and YuMi trials under it."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument('--desk', type=Path, default=Path('../shared/desk'))
    desk = parser.parse_args(argv).desk
    return tuple(
        [t for t in load_folder(desk / robot).trials if t.segments] for robot in ('taurus', 'yumi')
    )
