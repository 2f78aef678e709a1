# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros annotate``: a person's CSV annotations into a copy of a bag, and back.

    annotate write BAG CSV OUT   copy BAG to OUT with CSV's segments as /desk/annotations
    annotate export BAG [CSV]    write a bag's /desk/annotations as CSV (default: stdout)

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
from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.io.annotation_csv import annotations_text, read_annotations
from desk_ros.io.bag import read_bag, write_annotated_copy
from desk_ros.io.recordings import input_span
from desk_ros.io.sources import read_vocabulary
from desk_ros.mapping_options import add_mapping_options, mapping_from


def write(
    bag: Path,
    csv: Path,
    out: Path,
    *,
    mapping: Optional[InputMapping] = None,
    vocabulary: Optional[Path] = None,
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
        vocabulary=read_vocabulary(vocabulary) if vocabulary else None,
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


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``annotate`` executable."""
    parser = argparse.ArgumentParser(prog='annotate', description=__doc__.splitlines()[0])
    verbs = parser.add_subparsers(dest='verb', required=True)
    writing = verbs.add_parser('write', help='copy a bag with CSV annotations written into it')
    writing.add_argument('bag', type=Path)
    writing.add_argument('csv', type=Path, help='start,end,label[,outcome] per segment')
    writing.add_argument('out', type=Path, help='the annotated copy (a new folder)')
    writing.add_argument(
        '--vocabulary', type=Path, help='label[,name] lines: refuse labels outside them'
    )
    exporting = verbs.add_parser('export', help="write a bag's annotations as CSV")
    exporting.add_argument('bag', type=Path)
    exporting.add_argument('csv', type=Path, nargs='?', help='default: standard output')
    for verb in (writing, exporting):
        verb.add_argument(
            '--relative',
            action='store_true',
            help="times in seconds from the first input message's header stamp",
        )
        add_mapping_options(
            verb,
            robot_help="the row of the robot table naming the bag's input topics",
            default='desk',
        )
    args = parser.parse_args(argv)
    try:
        mapping = mapping_from(args)
        if args.verb == 'write':
            n = write(
                args.bag,
                args.csv,
                args.out,
                mapping=mapping,
                vocabulary=args.vocabulary,
                relative=args.relative,
            )
            print(f'{args.out}: a copy of {args.bag} with {n} annotated segments from {args.csv}')
        else:
            text = export(args.bag, mapping=mapping, relative=args.relative)
            if args.csv is None:
                sys.stdout.write(text)
            else:
                if args.csv.exists():
                    raise DeskError(f'{args.csv}: already exists; remove it or choose another')
                args.csv.write_text(text, encoding='utf-8')
                print(f'{args.csv}: {text.count(chr(10)) - 1} segments of {args.bag}')
    except DeskError as exc:
        print(f'annotate: {exc}', file=sys.stderr)
        return NOT_DONE
    return DONE


if __name__ == '__main__':
    sys.exit(main())
