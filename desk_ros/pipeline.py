# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros pipeline``: the main job, end to end.

recordings (synthetic by default, or a DESK folder) -> rosbag2 bags ->
training report and an online model that has not seen the held-out
subject -> live replay of that subject's bags through the recognizer node
-> one summary. Every figure on synthetic recordings is labelled so.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path
import shlex
import shutil
import sys
from typing import Optional

from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.io import synthetic
from desk_ros.io.conversion import bag_name, convert_folder
from desk_ros.io.errors import output_folder
from desk_ros.io.evaluation import BagEvaluation
from desk_ros.io.evaluation_report import evaluation_lines, write_evaluation
from desk_ros.io.progress import LiveView
from desk_ros.io.readers import load_folder
from desk_ros.io.stopping import stops_cleanly
from desk_ros.ros.bag_evaluation import evaluate_bag
from desk_ros.study.run import train
from desk_ros.train_options import parse_args as train_config


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='pipeline', description=__doc__.splitlines()[0])
    parser.add_argument(
        '--data', type=Path, help='DESK folder of one robot (default: synthetic YuMi recordings)'
    )
    parser.add_argument('--out', type=Path, default=Path('reports/pipeline'))
    parser.add_argument(
        '--holdout', help='subject replayed live and left out of the model (default: the last)'
    )
    parser.add_argument(
        '--speed', type=float, default=1.0, help='live replay speed, 1.0 = real time'
    )
    parser.add_argument(
        '--replay-trials',
        type=int,
        default=0,
        help="replay at most this many of the held-out subject's trials (0: all)",
    )
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument(
        '--train-args',
        default='',
        help='options of the training step, one string (its data, report folder, model and '
        "held-out subject are the pipeline's)",
    )
    return parser.parse_args(argv)


def run(args: argparse.Namespace) -> Path:
    """Run every step; returns the summary's path."""
    out = output_folder(args.out)  # before any work: a file in its way is refused now
    data = args.data
    if data is None:
        data = synthetic.generated_folder(
            out / 'recordings' / 'yumi', 'yumi', subjects=4, trials=3, seed=0
        )
    holdout = _held_out_subject(data, args.holdout)
    bags = out / 'bags'
    if bags.exists():
        shutil.rmtree(bags)
    loaded, summaries = convert_folder(data, bags)
    model = out / 'training' / 'online_model.json'
    config = replace(
        train_config(shlex.split(args.train_args)),
        data=data,
        out=out / 'training',
        model=model,
        model_holdout=(holdout,),
        command='pipeline ' + shlex.join(sys.argv[1:]),
    )
    report = train(config, tell=lambda note: print(f'pipeline: {note}', file=sys.stderr)).report
    replayed = [bags / bag_name(t) for t in loaded.trials if t.subject == holdout and t.segments]
    results = _replay_live(replayed[: args.replay_trials or None], model, args)
    evaluation = write_evaluation(results, out / 'evaluation', model=model, speed=args.speed)
    label = 'SYNTHETIC data' if synthetic.is_synthetic(data) else 'real data'
    lines = [
        f'# desk_ros pipeline — {label}',
        '',
        f'- recordings: `{data}` ({label}; {len(loaded.trials)} trials)',
        f'- bags: `{bags}` ({len(summaries)} written; '
        f'{sum(sum(s.dropped.values()) for s in summaries)} input rows dropped, reasons in the '
        'reader report)',
        f'- training report: `{report}`',
        f'- model: `{model}` (subject {holdout} held out)',
        f'- live replay of {holdout} ({len(results)} bags): `{evaluation}`',
        '',
        *evaluation_lines(results),
        *_figure_lines(evaluation.parent),
    ]
    summary = out / 'SUMMARY.md'
    summary.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return summary


def _held_out_subject(data: Path, holdout: Optional[str]) -> str:
    """Return the subject to hold out (default: the last), refusing data of fewer than two."""
    subjects = sorted({t.subject for t in load_folder(data).trials if t.segments})
    if len(subjects) < 2:
        raise DeskError(
            f'{data}: the pipeline holds one subject out of training and needs annotated trials '
            f'of two or more subjects; found {len(subjects)}'
        )
    holdout = holdout or subjects[-1]
    if holdout not in subjects:
        raise DeskError(f'--holdout {holdout}: no annotated trials of that subject in {data}')
    return holdout


def _replay_live(bags: list[Path], model: Path, args: argparse.Namespace) -> list[BagEvaluation]:
    """Replay each bag through the live node (and offline), at ``args.speed``."""
    results = []
    for i, bag in enumerate(bags, start=1):
        print(
            f'live replay [{i}/{len(bags)}] {bag.name} at {args.speed:g}x',
            file=sys.stderr,
            flush=True,
        )
        results.append(
            evaluate_bag(
                bag,
                model,
                'both',
                speed=args.speed,
                domain_id=args.domain_id,
                on_status=LiveView(bag.name),
            )
        )
    return results


def _figure_lines(folder: Path) -> list[str]:
    """Markdown lines that show the evaluation's timelines and confusion matrices."""
    lines = [
        f'\n![timeline of {path.stem[len("timeline_") :]}](evaluation/{path.name})'
        for path in sorted(folder.glob('timeline_*.png'))
    ]
    return lines + [
        f'\n![{mode} confusion](evaluation/confusion_{mode}.png)'
        for mode in ('offline', 'live')
        if (folder / f'confusion_{mode}.png').is_file()
    ]


@stops_cleanly('pipeline')
def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``pipeline`` executable."""
    try:
        summary = run(parse_args(argv))
    except DeskError as exc:
        print(f'pipeline: {exc}', file=sys.stderr)
        return NOT_DONE
    print(summary.read_text(encoding='utf-8'))
    return DONE


if __name__ == '__main__':
    sys.exit(main())
