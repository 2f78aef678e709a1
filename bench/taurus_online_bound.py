# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What bounds the online Taurus figure (#43): four trials of one operator, measured on YuMi too.

Online frame-wise rows (the causal windows the node classifies: the shipped features, 3 s +
8 s + 0.5 s), extra trees (60 trees), plain leave-one-trial-out, raw classifier accuracy
pooled over the held-out frames. Every setting fixed before the run; nothing chosen here.

1. **Taurus**, its four labelled trials (labels derived from the message table), with and
   without the mirrored copies of the training trials (the other transfer direction).
2. **YuMi with Taurus's amount of data**: each subject's first four trials, leave one of them
   out in turn (the same operator, as on the Taurus), with and without mirrored copies.
3. **YuMi, every subject**: leave-one-subject-out over the 29 trials (a new operator), for
   reference.

    python bench/taurus_online_bound.py --desk ../shared/desk
"""

from __future__ import annotations

import sys
import time
from typing import Optional

from desk_trials import labelled_trials
import numpy as np

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.trial import Trial
from desk_ros.study.classifiers import make_classifier
from desk_ros.study.dataset import build
from desk_ros.study.folds import fold_groups
from desk_ros.study.names import DEFAULT_ONLINE

STRIDE = 4


def held_out_accuracy(trials: list[Trial], *, mirror: bool) -> tuple[float, list[float]]:
    """Return pooled and per-group accuracy (%) holding each ``Trial.subject`` out in turn."""
    right = frames = 0
    per_group = []
    for group in sorted({t.subject for t in trials}):
        train = [t for t in trials if t.subject != group]
        spec = FeatureSpec(**DEFAULT_ONLINE, **domain_calibration(train))
        rows = build(train, 'online', spec, stride=STRIDE, mirror=mirror)
        test = build([t for t in trials if t.subject == group], 'online', spec, stride=STRIDE)
        model = make_classifier('extra_trees', 0).fit(rows.features, rows.labels)
        hits = int(np.sum(model.predict(test.features) == test.labels))
        per_group.append(100 * hits / len(test))
        right, frames = right + hits, frames + len(test)
    return 100 * right / frames, per_group


def _line(name: str, trials: list[Trial]) -> None:
    cells = []
    for mirror in (False, True):
        pooled, groups = held_out_accuracy(trials, mirror=mirror)
        cells.append(f'{pooled:.1f} ({", ".join(f"{g:.0f}" for g in groups)})')
    print(f'| {name} | {len(trials)} | ' + ' | '.join(cells) + ' |')


def main(argv: Optional[list[str]] = None) -> int:
    started = time.monotonic()
    taurus, yumi = labelled_trials(__doc__.splitlines()[0], argv)
    print('| data, folds | trials | raw % (per fold) | with mirrored copies |')
    print('|---|---|---|---|')
    _line('Taurus S7, leave one trial out', fold_groups(taurus, 'trial').trials)
    for subject in sorted({t.subject for t in yumi}):
        four = [t for t in yumi if t.subject == subject][:4]
        _line(f'YuMi {subject}, first 4 trials, leave one out', fold_groups(four, 'trial').trials)
    _line('YuMi, every subject, leave one subject out', yumi)
    print(f'\nreal data; {time.monotonic() - started:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
