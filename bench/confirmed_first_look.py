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
  over the lagged classifier's probabilities,
- ``two-window raw``, ``two-window + smoothed`` (``--two-window``): the same with a lagged
  classifier that sees the frame's own window beside the confirming frame's (their features
  side by side). A confirming frame that confirms two frames at once gives the smoother the
  older one's probabilities; the run says how often that happened.

Frames of the last ``lag`` seconds of a trial are never confirmed and are left out of every
method's score alike. Real data; prints a table. ``--lags 0.5 1 2 4 8`` asks how far waiting
longer goes (what bounds the accuracy at 1 s).

    python bench/confirmed_first_look.py --desk ../shared/desk/yumi
    python bench/confirmed_first_look.py --desk ../shared/desk/yumi --lags 0.5 1 2 4 8 --two-window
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
from desk_ros.study.classifiers import fit
from desk_ros.study.dataset import Dataset, build, trigger_times

FEATURES = {
    'variant': 'rfft_phase',
    'coefficients': 8,
    'window_seconds': 1.5,
    'extra_windows': ((8.0, 4), (0.5, 4)),
}
SETTING = {'weight': 0.5, 'duration_scale': 0.5, 'blend': 0.75}
LAGS = (0.25, 0.5, 1.0, 2.0)
METHODS = ('causal', 'smoothed', 'lagged raw', 'lagged + smoothed')
TWO_WINDOW = ('two-window raw', 'two-window + smoothed')


def lagged_rows(
    trials: list[Trial], spec: FeatureSpec, lag: float, stride: int, two_window: bool = False
) -> Dataset:
    """Rows of windows ending at each (strided) frame, labelled ``lag`` seconds before it.

    ``two_window``: beside each window, the window ending at the labelled frame (frames whose
    labelled frame has no full window are left out).
    """
    parts = []
    for trial in trials:
        all_times = trigger_times(trial, spec)
        times = all_times[::stride]
        labels = label_at(trial.segments, times - lag)
        keep = (labels >= 0) & ((times - lag >= all_times[0]) | (not two_window))
        n = int(keep.sum())
        features = causal_features(trial.arms, times[keep], spec).reshape(n, -1)
        if two_window:
            own = causal_features(trial.arms, times[keep] - lag, spec).reshape(n, -1)
            features = np.hstack([own, features])
        parts.append(
            Dataset(
                features,
                labels[keep],
                np.full(n, trial.subject),
                np.full(n, trial.name),
                trial.classes,
            )
        )
    return Dataset.concat(parts)


def fit_lagged(trials: list[Trial], spec: FeatureSpec, lag: float, stride: int, two_window: bool):
    """Return extra trees fitted on :func:`lagged_rows` (the first look's size, 60 trees)."""
    return fit('extra_trees', lagged_rows(trials, spec, lag, stride, two_window), seed=0)[0]


def confirming(times: np.ndarray, lag: float) -> np.ndarray:
    """Index of the frame that confirms each frame (-1: none, the recording ended first)."""
    index = np.searchsorted(times, times + lag, side='left')
    return np.where(index < len(times), index, -1)


def trial_labels(
    trial: Trial, spec: FeatureSpec, causal, lagged: dict, task, classes: int
) -> tuple[np.ndarray, dict, tuple[int, int]]:
    """Return a trial's annotated labels, each method's labels per lag, and frames shared.

    Frames shared (two-window methods): confirmed by a frame that also confirmed an older one,
    and of how many confirmed.
    ``lagged``: lag -> {'lagged': classifier, 'two-window': classifier (or absent)}.
    """
    times = trigger_times(trial, spec)
    features = causal_features(trial.arms, times, spec).reshape(len(times), -1)
    raw = class_probabilities(causal.predict_proba(features), causal.classes_, classes)
    causal_labels = decoded_probabilities(task, times, raw).argmax(axis=1)
    truth = label_at(trial.segments, times)
    where = {t: i for i, t in enumerate(times)}  # a confirmed frame's index, by its stamp
    out, shared, total = {}, 0, 0
    for lag, models in lagged.items():
        by = confirming(times, lag)
        confirmed = by >= 0
        # each frame's lagged probabilities, from its confirming frame's window
        q = {
            'lagged': class_probabilities(
                models['lagged'].predict_proba(features[by]), models['lagged'].classes_, classes
            )
        }
        if 'two-window' in models:
            model = models['two-window']
            pairs = np.hstack([features, features[by]])
            q['two-window'] = class_probabilities(
                model.predict_proba(pairs), model.classes_, classes
            )
        labels = {'causal': causal_labels.copy()}
        for kind, probabilities in q.items():
            labels[f'{kind} raw'] = probabilities.argmax(axis=1)
        for kind in (None, *q):
            method = 'smoothed' if kind is None else f'{kind} + smoothed'
            labels[method] = np.full(len(times), -1)
            smoother = FixedLagSmoother(TaskDecoder(task), lag)
            oldest = 0  # the oldest frame not yet confirmed
            for n, stamp in enumerate(times):
                given = None if kind is None else q[kind][oldest]
                done = smoother.step(stamp, raw[n], given if confirmed[oldest] else None)[1]
                for c in done:
                    labels[method][where[c.stamp]] = int(c.probabilities.argmax())
                if done:
                    oldest = where[done[-1].stamp] + 1
                    if kind == 'two-window':
                        shared, total = shared + len(done) - 1, total + len(done)
        out[lag] = {m: np.where(confirmed, v, -1) for m, v in labels.items()}
    return truth, out, (shared, total)


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=Path('../shared/desk/yumi'))
    parser.add_argument('--stride', type=int, default=4)
    parser.add_argument('--lags', type=float, nargs='+', default=list(LAGS))
    parser.add_argument(
        '--two-window', action='store_true', help='add the two-window lagged classifier'
    )
    args = parser.parse_args(argv)
    lags = tuple(args.lags)
    methods = METHODS + (TWO_WINDOW if args.two_window else ())
    started = time.monotonic()
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    classes = len(trials[0].classes)
    subjects = sorted({t.subject for t in trials})
    # scores[lag][method][subject] = (correct, frames, edits, f1s)
    scores = {lag: {m: {} for m in methods} for lag in lags}
    shared = np.zeros(2, dtype=int)
    for subject in subjects:
        train = [t for t in trials if t.subject != subject]
        spec = FeatureSpec(**FEATURES, **domain_calibration(train))
        causal, _ = fit('extra_trees', build(train, 'online', spec, stride=args.stride), seed=0)
        kinds = {'lagged': False, **({'two-window': True} if args.two_window else {})}
        lagged = {
            lag: {
                kind: fit_lagged(train, spec, lag, args.stride, two_window)
                for kind, two_window in kinds.items()
            }
            for lag in lags
        }
        task = learn_task_model(train, **SETTING)
        for trial in (t for t in trials if t.subject == subject):
            truth, labels, together = trial_labels(trial, spec, causal, lagged, task, classes)
            shared += together
            for lag in lags:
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
    for lag in lags:
        for method in methods:
            per = scores[lag][method]
            pooled = 100 * sum(v[0] for v in per.values()) / sum(v[1] for v in per.values())
            cells = ' | '.join(f'{100 * per[s][0] / per[s][1]:.1f}' for s in subjects)
            edit = np.mean([e for v in per.values() for e in v[2]])
            f1 = np.mean([f for v in per.values() for f in v[3]])
            print(f'| {lag:g} | {method} | {pooled:.1f} | {cells} | {edit:.1f} | {f1:.1f} |')
    if args.two_window:
        print(
            f'\ntwo-window: {shared[0]} of {shared[1]} confirmed frames were confirmed together'
            ' with an older one (and given its probabilities)'
        )
    print(f'\n{time.monotonic() - started:.0f} s', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
