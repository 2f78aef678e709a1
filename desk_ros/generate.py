# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros generate``: write seeded synthetic recordings.

By default DESK native files, one folder per robot. ``--lab ROBOT`` writes what a lab has
instead: bags of the robot's own topics (the robot table's, e.g. dVRK's CRTK names) with a
CSV of annotations beside each, one folder per operator, a stand-in for ``ros2 bag record``
(``--gestures four`` relabels them with a vocabulary of four gestures of its own).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Optional

from desk_ros.core.inputs import ROBOTS
from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.io.errors import output_folder
from desk_ros.io.lab_bags import FOUR_GESTURE_NAMES, FOUR_GESTURES, write_lab_recordings
from desk_ros.io.stopping import stops_cleanly
from desk_ros.io.synthetic import PROFILES, generate

GESTURE_SETS = {'desk': None, 'four': FOUR_GESTURES}


@stops_cleanly('generate')
def main(argv: Optional[list[str]] = None) -> int:
    """Write synthetic native files for the chosen robots under ``--out/<robot>``."""
    parser = argparse.ArgumentParser(prog='generate', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--robots', nargs='+', default=sorted(PROFILES), choices=sorted(PROFILES))
    parser.add_argument(
        '--lab',
        choices=sorted(set(ROBOTS) & set(PROFILES)),
        help="write a lab's recordings of this robot (bags + CSV) under --out instead",
    )
    parser.add_argument('--gestures', choices=sorted(GESTURE_SETS), default='desk')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap')
    parser.add_argument('--subjects', type=int, default=4)
    parser.add_argument('--trials', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    try:
        output_folder(args.out)
    except DeskError as exc:
        print(f'generate: {exc}', file=sys.stderr)
        return NOT_DONE
    if args.lab:
        bags = write_lab_recordings(
            args.out,
            args.lab,
            subjects=args.subjects,
            trials=args.trials,
            seed=args.seed,
            gestures=GESTURE_SETS[args.gestures],
            storage=args.storage,
        )
        if args.gestures == 'four':
            vocabulary = args.out / 'vocabulary.csv'
            vocabulary.write_text(
                ''.join(f'{label},{name}\n' for label, name in FOUR_GESTURE_NAMES.items()),
                encoding='utf-8',
            )
            print(f'{vocabulary}: the four gestures and their names')
        print(f'{args.lab}: {len(bags)} bags with CSV annotations under {args.out / "bags"}')
        return DONE
    for robot in args.robots:
        folder = args.out / robot
        paths = generate(folder, robot, subjects=args.subjects, trials=args.trials, seed=args.seed)
        print(f'{robot}: {len(paths)} files in {folder}')
    return DONE


if __name__ == '__main__':
    sys.exit(main())
