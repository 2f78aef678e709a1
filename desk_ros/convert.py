# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros convert``: DESK recordings to one rosbag2 per trial."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Optional

from desk_ros.errors import DONE, NOT_DONE, PARTLY_DONE, DeskError
from desk_ros.io.conversion import convert_folder
from desk_ros.io.readers import FORMATS
from desk_ros.io.readers.message_table import MESSAGE_TABLE
from desk_ros.io.stopping import stops_cleanly


@stops_cleanly('convert')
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
    parser.add_argument(
        '--message-table',
        type=Path,
        help="the DESK authors' message table that labels trials without annotation files "
        f'(default: {MESSAGE_TABLE!r} in the input folder, if there)',
    )
    args = parser.parse_args(argv)
    try:
        loaded, summaries = convert_folder(
            args.input,
            args.output,
            robot=args.robot,
            storage=args.storage,
            only=args.trials,
            table=args.message_table,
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
