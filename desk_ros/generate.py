# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros generate``: write seeded synthetic DESK recordings."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Optional

from desk_ros.io.synthetic import PROFILES, generate


def main(argv: Optional[list[str]] = None) -> int:
    """Write synthetic native files for the chosen robots under ``--out/<robot>``."""
    parser = argparse.ArgumentParser(prog='generate', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, required=True)
    parser.add_argument('--robots', nargs='+', default=sorted(PROFILES), choices=sorted(PROFILES))
    parser.add_argument('--subjects', type=int, default=4)
    parser.add_argument('--trials', type=int, default=3)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    for robot in args.robots:
        folder = args.out / robot
        paths = generate(folder, robot, args.subjects, args.trials, args.seed)
        print(f'{robot}: {len(paths)} files in {folder}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
