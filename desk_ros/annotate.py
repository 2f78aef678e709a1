# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros annotate``: a person's CSV annotations into a copy of a bag, and back.

    annotate write BAG CSV OUT   copy BAG to OUT with CSV's segments as /desk/annotations
    annotate export BAG [CSV]    write a bag's /desk/annotations as CSV (default: stdout)
    annotate check PATH...       each trial's and operator's offset from its gripper events
    annotate shift BAG OUT       a copy (bag, or CSV if OUT ends .csv) with its annotations
                                 moved by --by SECONDS or by the estimated offset

CSV rows are ``start,end,label[,outcome]``, seconds on the bag's header-stamp clock (with
``--relative``: seconds from the first input message's header stamp). A CSV is refused whole,
naming its line, for a row that does not parse, an end before its start, overlapping
segments, a segment outside the recording or (with ``--vocabulary``) an unknown label; the
copy is written to a new folder only once everything is read, so nothing is half-written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Optional

from desk_ros.core.inputs import ROBOTS, InputMapping
from desk_ros.core.vocabulary import Vocabulary
from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.io.annotation_csv import annotations_text, read_annotations
from desk_ros.io.annotation_offsets import check_files, offsets_text, shift_bag, write_offsets
from desk_ros.io.bag import read_bag, write_annotated_copy
from desk_ros.io.recordings import input_span
from desk_ros.io.sources import read_vocabulary
from desk_ros.io.stopping import stops_cleanly
from desk_ros.mapping_options import add_mapping_options, mapping_from


def write(
    bag: Path,
    csv: Path,
    out: Path,
    *,
    mapping: Optional[InputMapping] = None,
    vocabulary: Optional[Vocabulary] = None,
    relative: bool = False,
) -> int:
    """Copy ``bag`` to ``out`` with ``csv``'s segments; return how many were written.

    ``mapping`` names the bag's inputs (default: the node's own topics), whose header stamps
    give the recording's span.
    """
    contents = read_bag(bag, mapping or ROBOTS['desk'])
    span = input_span(contents, bag)
    rows = read_annotations(
        csv,
        vocabulary=vocabulary,
        recording=span,
        relative_to=span[0] if relative else None,
    )
    write_annotated_copy(bag, out, rows)
    return len(rows)


def export(bag: Path, *, mapping: Optional[InputMapping] = None, relative: bool = False) -> str:
    """Return a bag's /desk/annotations as CSV text (``mapping`` as for :func:`write`)."""
    contents = read_bag(bag, mapping or ROBOTS['desk'])
    if not contents.annotations:
        raise DeskError(f'{bag}: no /desk/annotations messages')
    first = input_span(contents, bag)[0] if relative else None
    return annotations_text(contents.annotations, relative_to=first)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='annotate', description=__doc__.splitlines()[0])
    verbs = parser.add_subparsers(dest='verb', required=True)
    writing = verbs.add_parser('write', help='copy a bag with CSV annotations written into it')
    writing.add_argument('bag', type=Path)
    writing.add_argument('csv', type=Path, help='start,end,label[,outcome] per segment')
    writing.add_argument('out', type=Path, help='the annotated copy (a new folder)')
    exporting = verbs.add_parser('export', help="write a bag's annotations as CSV")
    exporting.add_argument('bag', type=Path)
    exporting.add_argument('csv', type=Path, nargs='?', help='default: standard output')
    checking = verbs.add_parser(
        'check', help="how far each trial's annotations sit from its gripper events"
    )
    checking.add_argument(
        'paths', type=Path, nargs='+', help='bags, folders of bags, or DESK folders'
    )
    checking.add_argument(
        '--out', type=Path, help='also write offsets.csv and a plot per operator here'
    )
    shifting = verbs.add_parser('shift', help="a copy of a bag's annotations, moved in time")
    shifting.add_argument('bag', type=Path, help='its annotations: <bag>.csv, else its own')
    shifting.add_argument('out', type=Path, help='a copy of the bag, or a CSV if it ends .csv')
    shifting.add_argument(
        '--by',
        type=float,
        metavar='SECONDS',
        help='move every segment by this (default: the offset estimated from the gripper)',
    )
    for verb in (writing, checking, shifting):
        verb.add_argument(
            '--vocabulary',
            type=Path,
            help='label[,name[,grasp|release]] lines: refuse labels outside them; the third '
            'field names the gripper event that ends a label (check, shift)',
        )
    for verb in (writing, exporting):
        verb.add_argument(
            '--relative',
            action='store_true',
            help="times in seconds from the first input message's header stamp",
        )
    for verb in (writing, exporting, checking, shifting):
        add_mapping_options(
            verb,
            robot_help="the row of the robot table naming the bag's input topics",
            default='desk',
        )
    return parser


@stops_cleanly('annotate')
def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``annotate`` executable."""
    args = _parser().parse_args(argv)
    try:
        mapping = mapping_from(args)
        given = getattr(args, 'vocabulary', None)
        vocabulary = read_vocabulary(given) if given else None
        if args.verb == 'write':
            n = write(
                args.bag,
                args.csv,
                args.out,
                mapping=mapping,
                vocabulary=vocabulary,
                relative=args.relative,
            )
            print(f'{args.out}: a copy of {args.bag} with {n} annotated segments from {args.csv}')
        elif args.verb == 'export':
            text = export(args.bag, mapping=mapping, relative=args.relative)
            if args.csv is None:
                sys.stdout.write(text)
            else:
                if args.csv.exists():
                    raise DeskError(f'{args.csv}: already exists; remove it or choose another')
                args.csv.write_text(text, encoding='utf-8')
                print(f'{args.csv}: {text.count(chr(10)) - 1} segments of {args.bag}')
        elif args.verb == 'check':
            check, read = check_files(
                args.paths, robot=args.robot, mapping=mapping, vocabulary=vocabulary
            )
            for line in read:
                print(line, file=sys.stderr)
            sys.stdout.write(offsets_text(check))
            if args.out is not None:
                for path in write_offsets(check, args.out):
                    print(f'wrote {path}')
        else:
            shift = shift_bag(
                args.bag, args.out, by=args.by, mapping=mapping, vocabulary=vocabulary
            )
            print(f'{args.out}: {shift.note()} (from {args.bag}, which is unchanged)')
    except DeskError as exc:
        print(f'annotate: {exc}', file=sys.stderr)
        return NOT_DONE
    return DONE


if __name__ == '__main__':
    sys.exit(main())
