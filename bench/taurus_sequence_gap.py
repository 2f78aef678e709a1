# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Why the paper's classifiers fall short of its Taurus figure here (#43): a measured account.

The study's Table 1 scenario: one row per segment (resampled to 40 frames, 14 channels, the
paper's raw window), stratified random 80/20 splits, random forest / SVM / MLP as
``desk_ros.study.classifiers`` makes them, extra trees beside them. Every setting below is
fixed before the run; nothing is chosen on these splits. Printed, mean ± sd over the splits:

1. **Taurus as published** (80 segments of four trials of one operator, labels derived from the
   message table): the figure ``train --protocols sequence`` reports.
2. **Taurus, training segments with their mirrored copies** (the other transfer direction:
   arms swapped, y reflected; never a test segment's copy): two trials pass left to right and
   two right to left, so each direction has two trials' examples.
3. **Taurus, displacement beside the window** (each frame minus the segment's first): the
   peg positions differ from one transfer to the next; the shape of the motion does not.
4. **YuMi with Taurus's amount of data**: four trials of one subject at a time (86-100
   segments), the same splits, against all 29 trials (652 segments).

    python bench/taurus_sequence_gap.py --desk ../shared/desk
"""

from __future__ import annotations

import sys
import time
from typing import Optional

from desk_trials import labelled_trials
import numpy as np
from sklearn.model_selection import train_test_split

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.study.augment import mirrored
from desk_ros.study.classifiers import make_classifier
from desk_ros.study.dataset import build
from desk_ros.study.grids import DEFAULT_SEQUENCE

CLASSIFIERS = ('rf', 'svm', 'mlp', 'extra_trees')
SPLITS = 5


def _rows(trials) -> tuple[np.ndarray, np.ndarray]:
    data = build(trials, 'sequence', FeatureSpec(**DEFAULT_SEQUENCE, **domain_calibration(trials)))
    return data.features, data.labels


def _displacement(features: np.ndarray) -> np.ndarray:
    frames = features.reshape(len(features), 40, -1)
    return np.hstack([features, (frames - frames[:, :1]).reshape(len(features), -1)])


def _score(features, labels, classifier, *, mirror=None) -> tuple[float, float]:
    """Mean and sd of accuracy over SPLITS stratified 80/20 splits (``mirror``: copies' rows)."""
    accuracies = []
    for seed in range(SPLITS):
        train, test = train_test_split(
            np.arange(len(labels)), test_size=0.2, random_state=seed, stratify=labels
        )
        x, y = features[train], labels[train]
        if mirror is not None:  # the mirrored copies of the training segments only
            x, y = np.vstack([x, mirror[train]]), np.concatenate([y, y])
        model = make_classifier(classifier, seed).fit(x, y)
        accuracies.append(model.score(features[test], labels[test]))
    return 100 * float(np.mean(accuracies)), 100 * float(np.std(accuracies))


def _line(name: str, n: int, cells: dict[str, tuple[float, float]]) -> str:
    return (
        f'| {name} | {n} | ' + ' | '.join(f'{m:.1f} ± {s:.1f}' for m, s in cells.values()) + ' |'
    )


def main(argv: Optional[list[str]] = None) -> int:
    started = time.monotonic()
    taurus, yumi = labelled_trials(__doc__.splitlines()[0], argv)
    print('| data | segments | ' + ' | '.join(CLASSIFIERS) + ' |')
    print('|---|---|' + '---|' * len(CLASSIFIERS))
    x, y = _rows(taurus)
    xm, ym = _rows([mirrored(t) for t in taurus])
    assert np.array_equal(y, ym), 'a mirrored trial keeps its segments in order'
    print(_line('Taurus, raw window', len(y), {c: _score(x, y, c) for c in CLASSIFIERS}))
    print(
        _line(
            'Taurus, raw window, mirrored training copies',
            len(y),
            {c: _score(x, y, c, mirror=xm) for c in CLASSIFIERS},
        )
    )
    print(
        _line(
            'Taurus, raw window + displacement',
            len(y),
            {c: _score(_displacement(x), y, c) for c in CLASSIFIERS},
        )
    )
    for subject in sorted({t.subject for t in yumi}):
        x, y = _rows([t for t in yumi if t.subject == subject][:4])
        print(
            _line(
                f'YuMi {subject}, its first 4 trials',
                len(y),
                {c: _score(x, y, c) for c in CLASSIFIERS},
            )
        )
    x, y = _rows(yumi)
    print(_line('YuMi, all 29 trials', len(y), {c: _score(x, y, c) for c in CLASSIFIERS}))
    print(
        f'\nreal data; {SPLITS} stratified 80/20 splits each; {time.monotonic() - started:.0f} s'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
