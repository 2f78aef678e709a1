# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What a classifier's training-row cap costs: held-out accuracy and fit time, with and without.

On the real YuMi trials' online rows (every 4th frame; MiniRocket on the raw 8 s window of the
nested grid, SVM on the online study's windows), each subject held out in turn: the classifier
is fit on the other subjects' rows (their own calibration) once on every row and once on at
most ``--cap`` random ones (as :func:`desk_ros.study.classifiers.fit` draws them), and scored
on the held-out subject's rows. Prints one row per held-out subject and the pooled accuracy;
the cap is the one ``study/classifiers.py`` sets unless ``--cap`` says otherwise.

    python bench/row_cap.py                        # MiniRocket at its cap, ~6 min on 2 cores
"""

from __future__ import annotations

import argparse
from pathlib import Path
import statistics
import sys
import time
from typing import Optional

from joblib import Parallel, delayed
import numpy as np

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.trial import Trial
from desk_ros.io.readers import load_folder
from desk_ros.study import classifiers
from desk_ros.study.dataset import build
from desk_ros.study.grids import NESTED_GRID
from desk_ros.study.names import DEFAULT_ONLINE

HERE = Path(__file__).resolve().parent
DEFAULT_DESK = HERE.parent.parent / 'shared' / 'desk' / 'yumi'
STRIDE, SEED = 4, 0  # nested selection's
# each family's features (name, FeatureSpec fields): MiniRocket's in the nested grid, SVM's in
# the online study
FEATURES = {
    'minirocket': ('raw 8 s', NESTED_GRID.features['raw 8 s']),
    'svm': ('3 s + 8 s + 0.5 s', DEFAULT_ONLINE),
}


def held_out_fold(
    trials: list[Trial], subject: str, *, classifier: str, cap: Optional[int]
) -> tuple[int, int, int, float]:
    """Fit without ``subject`` (at most ``cap`` rows; None: every row), score on its rows.

    Returns the rows trained on, the held-out rows, how many of those it labels right, and the
    fit's seconds.
    """
    if cap is None:
        classifiers.MAX_TRAIN_ROWS.pop(classifier, None)  # this process's copy of the table
    else:
        classifiers.MAX_TRAIN_ROWS[classifier] = cap
    train = [t for t in trials if t.subject != subject]
    spec = FeatureSpec(**FEATURES[classifier][1], **domain_calibration(train))
    rows = build(train, 'online', spec, stride=STRIDE)
    test = build([t for t in trials if t.subject == subject], 'online', spec, stride=STRIDE)
    started = time.process_time()
    model, n_train = classifiers.fit(classifier, rows, seed=SEED, n_jobs=1)
    seconds = time.process_time() - started
    right = int(np.sum(model.predict(test.features) == test.labels))
    return n_train, len(test), right, seconds


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=DEFAULT_DESK, help='real YuMi folder')
    parser.add_argument('--classifier', default='minirocket', choices=FEATURES)
    parser.add_argument('--cap', type=int, help='rows (default: study/classifiers.py)')
    parser.add_argument('--jobs', type=int, default=2)
    args = parser.parse_args(argv)
    cap = args.cap or classifiers.MAX_TRAIN_ROWS[args.classifier]
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    subjects = sorted({t.subject for t in trials})
    caps = (None, cap)
    work = [(s, c) for s in subjects for c in caps]
    found = Parallel(n_jobs=args.jobs)(
        delayed(held_out_fold)(trials, s, classifier=args.classifier, cap=c) for s, c in work
    )
    by = dict(zip(work, found, strict=True))
    print(
        f'{args.classifier} on the real YuMi online rows (every {STRIDE}th frame, '
        f'{FEATURES[args.classifier][0]}), leave-one-subject-out; fit CPU seconds'
    )
    print(
        '| held-out | training rows | accuracy %, every row | accuracy %, '
        f'{cap} rows | fit s, every row | fit s, {cap} rows |'
    )
    print('|---|---|---|---|---|---|')
    for s in subjects:
        (n, held, right_all, s_all), (_, _, right_cap, s_cap) = by[s, None], by[s, cap]
        print(
            f'| {s} | {n} | {100 * right_all / held:.1f} | {100 * right_cap / held:.1f} | '
            f'{s_all:.1f} | {s_cap:.1f} |'
        )
    pooled = {
        c: 100 * sum(by[s, c][2] for s in subjects) / sum(by[s, c][1] for s in subjects)
        for c in caps
    }
    ratio = statistics.median(by[s, cap][3] / by[s, None][3] for s in subjects)
    print(
        f'| **pooled** | | {pooled[None]:.1f} | {pooled[cap]:.1f} | median fit time ratio, '
        f'capped / every row: {ratio:.2f} | |'
    )
    return 0


if __name__ == '__main__':
    sys.exit(main())
