"""``ros2 run desk_ros convert``: DESK recordings to one rosbag2 per trial."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Optional

from desk_ros.bag import write_bag
from desk_ros.progress import Progress
from desk_ros.readers import FORMATS, FolderLoad, load_folder


def bag_name(trial) -> str:
    """The bag folder name of a trial: ``<robot>_<subject>_<trial>``."""
    return f'{trial.robot}_{trial.subject}_{trial.trial}'


def convert_folder(source: Path, output: Path, robot: Optional[str] = None, storage: str = 'mcap',
                   only: Optional[list] = None) -> tuple[FolderLoad, list]:
    """Convert every trial (or those named in ``only``, e.g. ``S2_T1``) of a DESK folder.

    Returns the reader's load and one :class:`ConversionSummary` per bag.
    Refuses to overwrite an existing bag.
    """
    loaded = load_folder(source, robot)
    trials = [t for t in loaded.trials if not only or f'{t.subject}_{t.trial}' in only]
    output.mkdir(parents=True, exist_ok=True)
    progress = Progress(len(trials), f'converting {source}')
    summaries = []
    for trial in trials:
        target = output / bag_name(trial)
        if target.exists():
            raise SystemExit(f'{target}: already exists; remove it or choose another output folder')
        summaries.append(write_bag(trial, target, storage))
        progress.step(trial.name)
    return loaded, summaries


def main(argv=None) -> int:
    """Convert every trial under ``input`` into ``output/<robot>_<subject>_<trial>``."""
    parser = argparse.ArgumentParser(prog='convert', description=__doc__.splitlines()[0])
    parser.add_argument('input', type=Path, help='a DESK folder of one robot')
    parser.add_argument('output', type=Path, help='folder for the bags')
    parser.add_argument('--robot', choices=sorted(FORMATS), help='default: detected from the file names')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--trials', nargs='+', help='only these trials, e.g. S2_T1')
    args = parser.parse_args(argv)
    loaded, summaries = convert_folder(args.input, args.output, args.robot, args.storage, args.trials)
    for summary in summaries:
        print(summary.text())
    print(f'{len(summaries)} bags written to {args.output}; reader report:\n{loaded.report.summary()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
