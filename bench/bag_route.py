# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The bag route on real data: the real YuMi trials as a foreign lab's bags, trained both ways.

Writes every annotated trial of ``--desk`` (``../shared/desk/yumi``) as a bag a lab with other
topic names would record (``/yumi/<arm>/tool_pose``, gripper in millimetres, 0 closed and 20
open, the right arm's stamps jittered by up to ``--jitter-ms`` (3), receive times after
the stamps) with its
annotations as ``<bag>.csv`` (overlapping DESK segments trimmed, say how many), then runs
``train`` on the DESK files and on the bags with the same options and prints the
leave-one-subject-out figures of both side by side. Real data; nothing synthetic.

    python bench/bag_route.py --desk ../shared/desk/yumi --out reports/bag_route
"""

from __future__ import annotations

import argparse
from pathlib import Path
import re
import shutil
import sys
import time
from typing import Optional

from desk_ros.io.lab_bags import FOREIGN_YUMI, write_lab_bag
from desk_ros.io.readers import load_folder
from desk_ros.train import main as train


def loso_lines(report: Path) -> list[str]:
    """Return the report's table rows and per-subject lines (the figures to compare)."""
    text = report.read_text(encoding='utf-8')
    return [
        line
        for line in text.splitlines()
        if re.match(r'^\| (extra_trees|random_forest|svm|mlp) \|', line)
        or 'per held-out subject' in line
        or re.match(r'^\| (S\d+|\*\*pooled\*\*) \|', line)
    ]


def main(argv: Optional[list[str]] = None) -> int:
    """Write the foreign bags, train on both routes, print their figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=Path('../shared/desk/yumi'))
    parser.add_argument('--out', type=Path, default=Path('reports/bag_route'))
    parser.add_argument('--protocols', nargs='+', default=['online'])
    parser.add_argument('--classifiers', nargs='+', default=['extra_trees'])
    parser.add_argument('--jitter-ms', type=float, default=3.0, help="of the right arm's stamps")
    args = parser.parse_args(argv)
    shutil.rmtree(args.out, ignore_errors=True)
    bags, trimmed = args.out / 'bags', 0
    for k, trial in enumerate(t for t in load_folder(args.desk).trials if t.segments):
        bag = bags / trial.subject / f'{trial.subject}_{trial.trial}'
        bag.parent.mkdir(parents=True, exist_ok=True)
        trimmed += write_lab_bag(
            trial, bag, FOREIGN_YUMI, jitter_arm='right', jitter_s=args.jitter_ms / 1e3, seed=k
        )[1]
    print(f'{bags}: {k + 1} bags; {trimmed} segments trimmed or clipped for the CSV', flush=True)
    common = ['--protocols', *args.protocols, '--classifiers', *args.classifiers]
    topics = [f'--topic={name}={topic}' for name, topic in FOREIGN_YUMI.topics.items()]
    runs = {
        'DESK files': ['--data', str(args.desk)],
        'foreign bags': ['--data', str(bags), *topics, '--gripper-range', '0', '20'],
    }
    for name, data in runs.items():
        started = time.monotonic()
        out = args.out / name.replace(' ', '_')
        assert train([*data, *common, '--out', str(out)]) == 0
        print(f'## {name} ({time.monotonic() - started:.0f} s)')
        print('\n'.join(loso_lines(out / 'report.md')), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
