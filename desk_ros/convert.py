# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros convert``: DESK recordings to one rosbag2 per trial."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Optional

from desk_ros.core.trial import Trial
from desk_ros.errors import DONE, NOT_DONE, PARTLY_DONE, DeskError
from desk_ros.io.bag import ConversionSummary, write_bag
from desk_ros.io.errors import output_folder
from desk_ros.io.readers import FORMATS, FolderLoad, load_folder
from desk_ros.progress import Progress


def bag_name(trial: Trial) -> str:
    """Return the bag folder name of a trial: ``<robot>_<subject>_<trial>``."""
    return f'{trial.robot}_{trial.subject}_{trial.trial}'


def convert_folder(
    source: Path,
    output: Path,
    robot: Optional[str] = None,
    storage: str = 'mcap',
    only: Optional[list[str]] = None,
) -> tuple[FolderLoad, list[ConversionSummary]]:
    """Convert every trial (or those named in ``only``, e.g. ``S2_T1``) of a DESK folder.

    Returns the reader's load and one :class:`ConversionSummary` per bag.
    Refuses to overwrite an existing bag.
    """
    loaded = load_folder(source, robot)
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


def main(argv: Optional[list[str]] = None) -> int:
    """Convert every trial under ``input`` into ``output/<robot>_<subject>_<trial>``."""
    parser = argparse.ArgumentParser(prog='convert', description=__doc__.splitlines()[0])
    parser.add_argument('input', type=Path, help='a DESK folder of one robot')
    parser.add_argument('output', type=Path, help='folder for the bags')
    parser.add_argument(
        '--robot', choices=sorted(FORMATS), help='default: detected from the file names'
    )
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--trials', nargs='+', help='only these trials, e.g. S2_T1')
    args = parser.parse_args(argv)
    try:
        loaded, summaries = convert_folder(
            args.input, args.output, args.robot, args.storage, args.trials
        )
    except DeskError as exc:
        print(f'convert: {exc}', file=sys.stderr)
        return NOT_DONE
    for summary in summaries:
        print(summary.text())
    print(
        f'{len(summaries)} bags written to {args.output}; reader report:\n'
        f'{loaded.report.summary()}'
    )
    for note in loaded.report.notes:
        print(f'convert: {note}', file=sys.stderr)
    skipped = (
        loaded.report.counts['trials_missing_kinematics']
        + loaded.report.counts['trials_unreadable']
    )
    if not summaries:
        print(
            f'convert: no bag written from {args.input}'
            + (f' ({skipped} trials skipped, see above)' if skipped else ''),
            file=sys.stderr,
        )
        return NOT_DONE
    if skipped:
        print(f'convert: {skipped} trials skipped (see above)', file=sys.stderr)
        return PARTLY_DONE
    return DONE


if __name__ == '__main__':
    sys.exit(main())
