# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Does a source robot's data help the shipped Taurus model? Asked on its own training trials.

The shipped Taurus model trains on every real Taurus trial (four, one operator), with their
mirrored copies (nested selection chose them on every outer fold). Whether the YuMi recordings
should join its training rows is a setting of that model, so it is chosen as the model's other
settings are, on its training trials: leave one Taurus trial out in turn, train on the other
three (with their mirrored copies) with and without every YuMi trial (each domain in its own
calibration), score the held-out trial's frames raw and decoded (the task model of the three
training trials, the shipped decoder setting: exponent 1, blend 1). Extra trees, 60 trees;
every setting fixed before the run. Prints per held-out trial and pooled.

    python bench/taurus_source_choice.py --desk ../shared/desk
"""

from __future__ import annotations

import sys
import time
from typing import Optional

from desk_trials import labelled_trials
import numpy as np

from desk_ros.core.decoder import decoded_probabilities, learn_task_model
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.trial import label_at
from desk_ros.study.classifiers import make_classifier
from desk_ros.study.dataset import Dataset, build, trigger_times
from desk_ros.study.folds import fold_groups
from desk_ros.study.names import DEFAULT_ONLINE

STRIDE = 4


def _scores(model, trial, spec, task) -> tuple[int, int, int]:
    """Return (frames scored, right raw, right decoded) of one held-out trial."""
    times = trigger_times(trial, spec)
    truth = label_at(trial.segments, times)
    raw = class_probabilities(
        model.predict_proba(causal_features(trial.arms, times, spec)),
        model.classes_,
        len(trial.classes),
    )
    decoded = decoded_probabilities(task, times, raw)
    scored = truth >= 0
    return (
        int(scored.sum()),
        int(np.sum(raw.argmax(axis=1)[scored] == truth[scored])),
        int(np.sum(decoded.argmax(axis=1)[scored] == truth[scored])),
    )


def _print_row(held: str, training: str, frames: int, raw: float, decoded: float) -> None:
    raw_share, decoded_share = 100 * raw / frames, 100 * decoded / frames
    print(f'| {held} | {training} | {frames} | {raw_share:.1f} | {decoded_share:.1f} |')


def main(argv: Optional[list[str]] = None) -> int:
    started = time.monotonic()
    taurus, yumi = labelled_trials(__doc__.splitlines()[0], argv)
    taurus = fold_groups(taurus).trials
    source = build(
        yumi, 'online', FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(yumi)), stride=STRIDE
    )
    totals = {'Taurus (mirrored)': np.zeros(3), 'Taurus (mirrored) + YuMi': np.zeros(3)}
    print('| held out | training | frames | raw % | decoded % |')
    print('|---|---|---|---|---|')
    for held in taurus:
        train = [t for t in taurus if t is not held]
        spec = FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(train))
        rows = build(train, 'online', spec, stride=STRIDE, mirror=True)
        task = learn_task_model(train)
        for name, data in (
            ('Taurus (mirrored)', rows),
            ('Taurus (mirrored) + YuMi', Dataset.concat([rows, source])),
        ):
            model = make_classifier('extra_trees', 0).fit(data.features, data.labels)
            frames, raw, decoded = _scores(model, held, spec, task)
            totals[name] += (frames, raw, decoded)
            _print_row(held.subject, name, frames, raw, decoded)
    for name, (frames, raw, decoded) in totals.items():
        _print_row('pooled', name, int(frames), raw, decoded)
    seconds = time.monotonic() - started
    print(f'\nreal data (Taurus labels derived from the message table); {seconds:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
