# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A folder of DESK recordings converted to one rosbag2 per trial."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from desk_ros.core.trial import Trial
from desk_ros.errors import DeskError
from desk_ros.io.bag import ConversionSummary, write_bag
from desk_ros.io.errors import output_folder
from desk_ros.io.progress import Progress
from desk_ros.io.readers import FolderLoad, load_folder

__all__ = ['bag_name', 'convert_folder']


def bag_name(trial: Trial) -> str:
    """Return the bag folder name of a trial: ``<robot>_<subject>_<trial>``."""
    return f'{trial.robot}_{trial.subject}_{trial.trial}'


def convert_folder(
    source: Path,
    output: Path,
    *,
    robot: Optional[str] = None,
    storage: str = 'mcap',
    only: Optional[list[str]] = None,
    table: Optional[Path] = None,
) -> tuple[FolderLoad, list[ConversionSummary]]:
    """Convert every trial (or those named in ``only``, e.g. ``S2_T1``) of a DESK folder.

    ``table``: the authors' message table that labels trials without annotation files (else
    the one in ``source``, if any); its segments go into the bags like annotations.

    Returns the reader's load and one :class:`~desk_ros.io.bag.ConversionSummary` per bag.

    Raises:
        DeskError: a bag of the output exists already (nothing is overwritten), or the
            folder cannot be read.
    """
    loaded = load_folder(source, robot, table=table)
    trials = [t for t in loaded.trials if not only or f'{t.subject}_{t.trial}' in only]
    output_folder(output)
    progress = Progress(len(trials), f'converting {source}')
    summaries = []
    for trial in trials:
        target = output / bag_name(trial)
        if target.exists():
            raise DeskError(f'{target}: already exists; remove it or choose another output folder')
        summaries.append(write_bag(trial, target, storage))
        progress.step(trial.name)
    return loaded, summaries
