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
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Literal, Optional

from desk_ros.core.model import ModelError, default_model_path, load_model
from desk_ros.errors import DONE, NOT_DONE, PARTLY_DONE, DeskError
from desk_ros.io.bag import read_bag
from desk_ros.io.evaluation import (
    BagEvaluation,
    compare,
    compare_events,
    duration,
    live_run,
    offline_run,
    write_evaluation,
)

# offline: through the core in this process; live: through the installed node over DDS
Mode = Literal['offline', 'live', 'both']
MODES: tuple[Mode, ...] = ('offline', 'live', 'both')


def evaluate_bag(
    path: Path, model: Path, mode: Mode, speed: float = 1.0, domain_id: Optional[int] = None
) -> BagEvaluation:
    """Score one bag in ``mode``; ``both`` also compares the two runs."""
    contents = read_bag(path)
    if not contents.segments:
        raise DeskError(f'{path}: the bag has no /desk/annotations messages to score against')
    result = BagEvaluation(Path(path), contents.segments, duration(contents))
    if mode in ('offline', 'both'):
        result.offline = offline_run(contents, model)
    if mode in ('live', 'both'):
        from desk_ros.ros.live import live_replay  # rclpy: only for a live run

        result.live = live_run(
            contents, live_replay(contents, model, speed=speed, domain_id=domain_id)
        )
    if mode == 'both':
        result.agreement = compare(result.offline.frames, result.live.result)
        result.event_agreement = compare_events(
            result.offline.frames.events, result.live.result.events
        )
    return result


def main(argv: Optional[list[str]] = None) -> int:
    """Evaluate every bag given and write the evaluation report."""
    parser = argparse.ArgumentParser(prog='evaluate', description=__doc__.splitlines()[0])
    parser.add_argument('bags', nargs='+', type=Path, help='rosbag2 folders written by `convert`')
    parser.add_argument(
        '--model',
        type=Path,
        default=None,
        help='online model manifest, .json (default: the shipped one)',
    )
    parser.add_argument('--mode', choices=MODES, default='both')
    parser.add_argument(
        '--speed', type=float, default=1.0, help='live replay speed, 1.0 = real time'
    )
    parser.add_argument('--domain-id', type=int, default=None, help='ROS domain for the live run')
    parser.add_argument('--out', type=Path, default=Path('reports/evaluation'))
    args = parser.parse_args(argv)
    model = args.model or default_model_path()
    try:
        load_model(model, protocol='online')
    except ModelError as exc:
        print(f'evaluate: {exc}', file=sys.stderr)
        return NOT_DONE
    results, failed = [], {}
    for i, bag in enumerate(args.bags, start=1):
        print(f'[{i}/{len(args.bags)}] {bag} ({args.mode})', file=sys.stderr, flush=True)
        try:
            results.append(evaluate_bag(bag, model, args.mode, args.speed, args.domain_id))
        except DeskError as exc:
            failed[bag] = str(exc)
            print(f'evaluate: {exc}', file=sys.stderr)
    path = write_evaluation(results, args.out, model, args.speed, failed)
    print(path.read_text())
    if failed:
        print(
            f'evaluate: {len(failed)} of {len(args.bags)} bags not evaluated (listed in {path})',
            file=sys.stderr,
        )
        return NOT_DONE if not results else PARTLY_DONE
    return DONE


if __name__ == '__main__':
    sys.exit(main())
