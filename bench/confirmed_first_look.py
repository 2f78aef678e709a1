# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""First look at confirmed labels (#30): how much waiting ``lag`` seconds buys, and by what.

Plain leave-one-subject-out on the real YuMi trials (not nested: every setting below is fixed
before the run, none is chosen on these folds): extra trees on the shipped model's windows
(1.5 s + 8 s + 0.5 s), the task model learned from the training subjects with the shipped
decoder setting (exponent 0.5, durations x0.5, blend 0.75). For each lag, every frame of a
held-out trial is confirmed by the first frame ``lag`` seconds after it, and scored against
its own annotation, by:

- ``causal``: the causal decoded label of the frame itself (no waiting; the baseline),
- ``smoothed``: the fixed-lag smoother over the causal classifier's frames
  (:class:`desk_ros.core.confirmed.FixedLagSmoother`),
- ``lagged raw``: a classifier of the label ``lag`` back (trained on the training subjects'
  windows ending ``lag`` after each labelled frame), from the confirming frame's window,
- ``lagged + smoothed``: the smoother starting each confirmed frame from the forward filter
  over the lagged classifier's probabilities.

Frames of the last ``lag`` seconds of a trial are never confirmed and are left out of every
method's score alike. Real data; prints a table.

    python bench/confirmed_first_look.py --desk ../shared/desk/yumi
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time
from typing import Optional

import numpy as np

from desk_ros.core.confirmed import FixedLagSmoother
from desk_ros.core.decoder import TaskDecoder, decoded_probabilities, learn_task_model
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.scoring import edit_score, f1_at
from desk_ros.core.trial import Trial, label_at
from desk_ros.io.readers import load_folder
from desk_ros.study.dataset import Dataset, build, trigger_times
from desk_ros.study.experiments import fit

FEATURES = {
    'variant': 'rfft_phase',
    'coefficients': 8,
    'window_seconds': 1.5,
    'extra_windows': ((8.0, 4), (0.5, 4)),
}
SETTING = {'weight': 0.5, 'duration_scale': 0.5, 'blend': 0.75}
LAGS = (0.25, 0.5, 1.0, 2.0)
METHODS = ('causal', 'smoothed', 'lagged raw', 'lagged + smoothed')


def lagged_rows(trials: list[Trial], spec: FeatureSpec, lag: float, stride: int) -> Dataset:
    """Rows of windows ending at each (strided) frame, labelled ``lag`` seconds before it."""
    parts = []
    for trial in trials:
        times = trigger_times(trial, spec)[::stride]
        labels = label_at(trial.segments, times - lag)
        keep = labels >= 0
        n = int(keep.sum())
        parts.append(
            Dataset(
                causal_features(trial.arms, times[keep], spec).reshape(n, -1),
                labels[keep],
                np.full(n, trial.subject),
                np.full(n, trial.name),
                trial.classes,
            )
        )
    return Dataset.concat(parts)


def confirming(times: np.ndarray, lag: float) -> np.ndarray:
    """Index of the frame that confirms each frame (-1: none, the recording ended first)."""
    index = np.searchsorted(times, times + lag, side='left')
    return np.where(index < len(times), index, -1)


def trial_labels(
    trial: Trial, spec: FeatureSpec, causal, lagged: dict, task, classes: int
) -> tuple[np.ndarray, dict]:
    """Return the trial's annotated labels and, per lag, each method's labels at every frame."""
    times = trigger_times(trial, spec)
    features = causal_features(trial.arms, times, spec)
    raw = class_probabilities(causal.predict_proba(features), causal.classes_, classes)
    causal_labels = decoded_probabilities(task, times, raw).argmax(axis=1)
    truth = label_at(trial.segments, times)
    out = {}
    for lag, model in lagged.items():
        q = class_probabilities(model.predict_proba(features), model.classes_, classes)
        by = confirming(times, lag)
        labels = {m: np.full(len(times), -1) for m in METHODS}
        labels['causal'] = causal_labels.copy()
        labels['lagged raw'] = np.where(by >= 0, q[by].argmax(axis=1), -1)
        for method, with_lagged in (('smoothed', False), ('lagged + smoothed', True)):
            smoother = FixedLagSmoother(TaskDecoder(task), lag)
            where = {t: i for i, t in enumerate(times)}
            for n, stamp in enumerate(times):
                for c in smoother.step(stamp, raw[n], q[n] if with_lagged else None)[1]:
                    labels[method][where[c.stamp]] = int(c.probabilities.argmax())
        confirmed = by >= 0
        out[lag] = {m: np.where(confirmed, v, -1) for m, v in labels.items()}
    return truth, out


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=Path('../shared/desk/yumi'))
    parser.add_argument('--stride', type=int, default=4)
    args = parser.parse_args(argv)
    started = time.monotonic()
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    classes = len(trials[0].classes)
    subjects = sorted({t.subject for t in trials})
    # scores[lag][method][subject] = (correct, frames, edits, f1s)
    scores = {lag: {m: {} for m in METHODS} for lag in LAGS}
    for subject in subjects:
        train = [t for t in trials if t.subject != subject]
        spec = FeatureSpec(**FEATURES, **domain_calibration(train))
        causal, _ = fit('extra_trees', build(train, 'online', spec, stride=args.stride), seed=0)
        lagged = {
            lag: fit('extra_trees', lagged_rows(train, spec, lag, args.stride), seed=0)[0]
            for lag in LAGS
        }
        task = learn_task_model(train, classes, **SETTING)
        for trial in (t for t in trials if t.subject == subject):
            truth, labels = trial_labels(trial, spec, causal, lagged, task, classes)
            for lag in LAGS:
                for method, predicted in labels[lag].items():
                    scored = (truth >= 0) & (predicted >= 0)
                    t, p = truth[scored], predicted[scored]
                    c, n, e, f = scores[lag][method].get(subject, (0, 0, [], []))
                    scores[lag][method][subject] = (
                        c + int((t == p).sum()),
                        n + len(t),
                        e + [edit_score(t, p)],
                        f + [f1_at(t, p, 0.5)],
                    )
        print(f'{subject} done ({time.monotonic() - started:.0f} s)', file=sys.stderr, flush=True)
    print('| lag s | method | pooled % | ' + ' | '.join(subjects) + ' | edit | F1@50 |')
    print('|---' * (len(subjects) + 5) + '|')
    for lag in LAGS:
        for method in METHODS:
            per = scores[lag][method]
            pooled = 100 * sum(v[0] for v in per.values()) / sum(v[1] for v in per.values())
            cells = ' | '.join(f'{100 * per[s][0] / per[s][1]:.1f}' for s in subjects)
            edit = np.mean([e for v in per.values() for e in v[2]])
            f1 = np.mean([f for v in per.values() for f in v[3]])
            print(f'| {lag:g} | {method} | {pooled:.1f} | {cells} | {edit:.1f} | {f1:.1f} |')
    print(f'\n{time.monotonic() - started:.0f} s', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
