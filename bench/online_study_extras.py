# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Figures behind the README's online-study remarks: seeds, extra windows, S6's annotations.

Leave-one-subject-out on the real YuMi files, through the training
report's own study (:func:`desk_ros.study.online_study.run_study`), decoded with
the plain filter (w = 1). Prints one line per figure.

    make extras                     # or: python bench/online_study_extras.py --help
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from itertools import pairwise
from pathlib import Path
import sys

import numpy as np

from desk_ros.core.decoder import held_out_task_models
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.io.readers import load_folder
from desk_ros.study.config import FitSettings
from desk_ros.study.names import DEFAULT_ONLINE
from desk_ros.study.online_study import run_study

DEFAULT_DESK = Path(__file__).resolve().parent.parent.parent / 'shared' / 'desk' / 'yumi'
SEEDS = (0, 1, 2)
# each replaces one of the shipped extra windows (8 s, 4 coef context; 0.5 s, 4 coef), the other
# kept
OTHER_CONTEXTS = ((5.0, 4), (12.0, 4), (16.0, 4), (8.0, 2), (8.0, 8))
OTHER_SHORT_WINDOWS = ((0.25, 2), (0.3, 3), (0.5, 2), (0.5, 6), (0.75, 4), (1.0, 6))
GAP_S = 0.1


def decoded_accuracy(trials: list, spec: FeatureSpec, seed: int = 0) -> float:
    """Pooled decoded frame accuracy (%) of ``spec``, leave-one-subject-out."""
    tasks = {1.0: held_out_task_models(trials)}
    results = run_study(trials, {spec.name: spec}, settings=FitSettings(seed=seed), tasks=tasks)
    return next(r.totals['frame_accuracy'] for r in results if r.weight == 1.0)


def annotation_style(trials: list, subject: str) -> dict:
    """How a subject's annotations are laid out, and where the grasp's gripper close falls."""
    gaps, unannotated, close_offsets = [], [], []
    durations = {}
    for trial in (t for t in trials if t.subject == subject):
        ordered = trial.segments_in_order
        gaps += [b.start - a.end for a, b in pairwise(ordered)]
        span = ordered[-1].end - ordered[0].start
        unannotated.append(1 - sum(s.end - s.start for s in ordered) / span)
        for seg in ordered:
            durations.setdefault(seg.surgeme, []).append(seg.end - seg.start)
        closes = np.concatenate([_gripper_closes(trial.arms[arm]) for arm in trial.arms])
        for a, b in pairwise(ordered):
            if (a.surgeme, b.surgeme) == ('S2', 'S3') and len(closes):
                close_offsets.append(closes[np.argmin(np.abs(closes - b.start))] - b.start)
    return {
        'mean segment s': np.mean([np.mean(d) for d in durations.values()]),
        'S4 mean s': np.mean(durations.get('S4', [np.nan])),
        f'pairs with gap > {GAP_S:g} s %': 100 * np.mean(np.array(gaps) > GAP_S),
        'unannotated share %': 100 * np.mean(unannotated),
        'gripper close - S3 start, median s': np.median(close_offsets)
        if close_offsets
        else np.nan,
    }


def _gripper_closes(arm) -> np.ndarray:
    """Stamps at which the gripper opening drops below one half."""
    opened = arm.frame[:, 6] >= 0.5
    return arm.time[np.flatnonzero(opened[:-1] & ~opened[1:]) + 1]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=DEFAULT_DESK, help='real YuMi folder')
    args = parser.parse_args(argv)
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    base = FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(trials))
    context, short = base.extra_windows
    print(
        f'{len(trials)} annotated trials in {args.desk}; leave-one-subject-out, decoded (w=1), '
        'frame accuracy %',
        flush=True,
    )
    for windows in ((), (context,), (context, short)):
        spec = replace(base, extra_windows=windows)
        figures = ', '.join(f'seed {s}: {decoded_accuracy(trials, spec, s):.1f}' for s in SEEDS)
        print(f'- {spec.name}: {figures}', flush=True)
    others = [(c, short) for c in OTHER_CONTEXTS] + [(context, s) for s in OTHER_SHORT_WINDOWS]
    for windows in others:
        spec = replace(base, extra_windows=windows)
        print(f'- {spec.name}: {decoded_accuracy(trials, spec):.1f}', flush=True)
    print('annotation layout per subject:')
    for subject in sorted({t.subject for t in trials}):
        style = annotation_style(trials, subject)
        print(f'- {subject}: ' + ', '.join(f'{k} {v:.2f}' for k, v in style.items()), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
