# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros evaluate``: replay bags through the recognizer and score it.

``--mode offline`` pushes each bag's messages through the OnlineRecognizer
in this process as fast as it goes; ``--mode live`` starts the installed
recognizer node and publishes the bag to it over DDS at ``--speed``;
``--mode both`` does both and reports how far they agree (labels and segment events). Scores are
frame accuracy, macro and per-class F1, segmental edit score and confusion
(PNG); the live run adds label latency and input dropped. Both say how
many input samples the recognizer counted as missing: offline, the gaps
of the recording itself; live, those plus whatever the transport lost.

Bags of a lab's own robot are read on the topics and gripper range the
model was trained with (a model trained from bags records them), or as
``--robot`` / ``--topic`` / ``--gripper-range`` say; live, the node gets the
same mapping, started directly or (``--launch``) through the launch file.
"""

from __future__ import annotations

import argparse
from functools import partial
from pathlib import Path
import sys
from typing import Iterator, Optional

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.inputs import InputMapping
from desk_ros.core.labelling import SEGMENT_SOURCES
from desk_ros.core.model import ModelError, default_model_path, load_model
from desk_ros.errors import DONE, NOT_DONE, PARTLY_DONE, DeskError
from desk_ros.io.engine import BACKENDS, in_order
from desk_ros.io.errors import output_folder
from desk_ros.io.evaluation import BagEvaluation
from desk_ros.io.evaluation_report import write_evaluation
from desk_ros.io.progress import LiveView
from desk_ros.io.stopping import stops_cleanly
from desk_ros.mapping_options import add_mapping_options, mapping_from
from desk_ros.ros.bag_evaluation import MODES, evaluate_bag, model_mapping


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    """Read the command line (``--lag`` and ``--segments-from`` refused with ``--launch``)."""
    parser = argparse.ArgumentParser(prog='evaluate', description=__doc__.splitlines()[0])
    parser.add_argument('bags', nargs='+', type=Path, help='rosbag2 folders written by `convert`')
    parser.add_argument(
        '--model',
        type=Path,
        default=None,
        help="online model manifest, .json (default: --robot's shipped model where it has one, "
        'taurus; else the shipped YuMi one)',
    )
    parser.add_argument('--mode', choices=MODES, default='both')
    parser.add_argument(
        '--speed', type=float, default=1.0, help='live replay speed, 1.0 = real time'
    )
    parser.add_argument('--domain-id', type=int, default=None, help='ROS domain for the live run')
    add_mapping_options(
        parser,
        robot_help="the row of the robot table that maps the bags' topics",
        default="the model's",
    )
    parser.add_argument(
        '--launch',
        action='store_true',
        help='live: start the node with ros2 launch desk_ros recognizer.launch.py robot:=ROBOT '
        'model:=MODEL (needs the ros2 command line) instead of its executable',
    )
    parser.add_argument(
        '--lag',
        type=float,
        default=DEFAULT_LAG_S,
        help="s the confirmed labels wait, offline and live (the node's parameter lag; 0: off)",
    )
    parser.add_argument(
        '--segments-from',
        choices=SEGMENT_SOURCES,
        default='causal',
        help="which labels the segment events follow, offline and live (the node's parameter)",
    )
    parser.add_argument(
        '--jobs',
        type=int,
        default=1,
        help='offline: bags evaluated side by side (-1: every core); live replays run in turn',
    )
    parser.add_argument(
        '--backend',
        choices=BACKENDS,
        default='loky',
        help="joblib's backend for --jobs, as train's (dask: docs/cluster.md)",
    )
    parser.add_argument('--out', type=Path, default=Path('reports/evaluation'))
    args = parser.parse_args(argv)
    if args.jobs != 1 and args.mode != 'offline':
        parser.error('--jobs evaluates bags side by side offline only; live replays run in turn')
    if (args.lag != DEFAULT_LAG_S or args.segments_from != 'causal') and args.launch:
        parser.error(
            '--lag and --segments-from go to the executable; the launch file takes robot and '
            'model only'
        )
    return args


@stops_cleanly('evaluate')
def main(argv: Optional[list[str]] = None) -> int:
    """Evaluate every bag given and write the evaluation report."""
    args = parse_args(argv)
    model = args.model or default_model_path(args.robot)
    try:
        load_model(model, row_kind='online')
    except ModelError as exc:
        print(f'evaluate: {exc}', file=sys.stderr)
        return NOT_DONE
    try:
        output_folder(args.out)  # before the bags, not after them
        mapping = mapping_from(args, base=model_mapping(model))
    except DeskError as exc:
        print(f'evaluate: {exc}', file=sys.stderr)
        return NOT_DONE
    results, failed = _evaluate_each(args, model, mapping)
    path = write_evaluation(results, args.out, model=model, speed=args.speed, failed=failed)
    print(path.read_text())
    if failed:
        print(
            f'evaluate: {len(failed)} of {len(args.bags)} bags not evaluated (listed in {path})',
            file=sys.stderr,
        )
        return NOT_DONE if not results else PARTLY_DONE
    return DONE


def _evaluate_each(
    args: argparse.Namespace, model: Path, mapping: InputMapping
) -> tuple[list[BagEvaluation], dict[Path, str]]:
    """Evaluate the bags (offline with ``--jobs``: side by side, on the run's engine), in order.

    Returns the results, and why each bag that failed did.
    """
    results, failed = [], {}
    for i, (bag, result, error) in enumerate(_evaluations(args, model, mapping), start=1):
        print(f'[{i}/{len(args.bags)}] {bag} ({args.mode})', file=sys.stderr, flush=True)
        if result is not None:
            results.append(result)
        else:
            failed[bag] = error
            print(f'evaluate: {error}', file=sys.stderr)
    return results, failed


def _evaluations(
    args: argparse.Namespace, model: Path, mapping: InputMapping
) -> Iterator[tuple[Path, Optional[BagEvaluation], str]]:
    """Yield each bag's evaluation, or why it failed, in the bags' order."""
    options = {
        'speed': args.speed,
        'domain_id': args.domain_id,
        'mapping': mapping,
        'launch': args.launch,
        'lag_s': args.lag,
        'segments_from': args.segments_from,
    }
    if args.jobs == 1:  # in turn, each live replay with its view of the replay
        options['on_status'] = LiveView
    work = partial(_evaluated, model=model, mode=args.mode, **options)
    yield from in_order(work, args.bags, jobs=args.jobs, backend=args.backend)


def _evaluated(
    bag: Path, *, model: Path, mode: str, on_status: Optional[type] = None, **options: object
) -> tuple[Path, Optional[BagEvaluation], str]:
    """Return one bag's evaluation (else None and why not): a job of the engine, or a turn.

    ``on_status``: the class of the live replay's view, made for this bag.
    """
    view = {'on_status': on_status(bag.name)} if on_status is not None else {}
    try:
        return bag, evaluate_bag(bag, model, mode, **options, **view), ''
    except DeskError as exc:
        return bag, None, str(exc)


if __name__ == '__main__':
    sys.exit(main())
