# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Write a runtime model of each family nested selection compares, for the benchmark.

Each family is trained as the shipped model is (every real YuMi trial, every 4th frame, its
own calibration) on its feature choice of the nested grid: the shipped windows for the tree
families, the raw 8 s window for MiniRocket; each carries the shipped model's decoder setting.
The models are for measuring what a family costs in the node (``bench/benchmark.py
--compare-model``), not for their accuracy: that is nested selection's.

    python bench/family_models.py --out reports/bench/families
    python bench/benchmark.py $(cat reports/bench/families/compare-args)
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from desk_ros.core.decoder import learn_task_model
from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import default_model_path, load_model
from desk_ros.core.trial import REFERENCE_ARM
from desk_ros.io.readers import load_folder
from desk_ros.study.classifiers import make_estimator, single_threaded
from desk_ros.study.dataset import build, fingerprint
from desk_ros.study.grids import NESTED_GRID
from desk_ros.study.model_export import ModelParts, write_model

HERE = Path(__file__).resolve().parent
DEFAULT_DESK = HERE.parent.parent / 'shared' / 'desk' / 'yumi'
STRIDE, SEED = 4, 0  # the shipped model's
# family -> its members and the feature choice of NESTED_GRID it is fitted on
FAMILIES = {
    'lightgbm': (('lightgbm',), '3 s + 8 s + 0.5 s'),
    'extra_trees + lightgbm': (('extra_trees', 'lightgbm'), '3 s + 8 s + 0.5 s'),
    'minirocket': (('minirocket',), 'raw 8 s'),
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=DEFAULT_DESK, help='real YuMi folder')
    parser.add_argument('--out', type=Path, default=Path('reports/bench/families'))
    parser.add_argument('--families', nargs='+', default=list(FAMILIES), choices=FAMILIES)
    args = parser.parse_args(argv)
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    decoder = load_model(default_model_path(), row_kind='online').task_model
    task = learn_task_model(
        trials,
        weight=decoder.weight,
        blend=decoder.blend,
        duration_scale=decoder.duration_scale,
    )
    compare = []
    for name in args.families:
        members, features = FAMILIES[name]
        started = time.monotonic()
        spec = FeatureSpec(**NESTED_GRID.features[features], **domain_calibration(trials))
        rows = build(trials, 'online', spec, stride=STRIDE)
        estimator = single_threaded(make_estimator(members, SEED).fit(rows.features, rows.labels))
        path = args.out / f'{name.replace(" + ", "_and_")}.json'
        write_model(
            path,
            ModelParts(
                estimator=estimator,
                classifier=name,
                spec=spec,
                reference_arm=REFERENCE_ARM,
                task_model=task,
                envelope=input_envelope(trials, spec),
                metrics={
                    'note': 'benchmark model: what the family costs in the node, not its accuracy'
                },
                provenance={
                    'data_source': f'{args.desk} (real YuMi, {len(trials)} trials)',
                    'data_fingerprint': fingerprint(trials),
                    'training_rows': f'{len(rows)} online rows (every {STRIDE}. reference-arm '
                    f'sample), seed {SEED}',
                    'command': 'bench/family_models.py ' + ' '.join(argv or sys.argv[1:]),
                },
                classes=rows.classes,
            ),
            check_rows=rows.features,
            measure_memory=True,
        )
        print(f'{name}: {path} ({time.monotonic() - started:.0f} s)', flush=True)
        compare.append(f'--compare-model={name.replace(" ", "")}={path}')
    (args.out / 'compare-args').write_text(' '.join(compare) + '\n', encoding='utf-8')
    print(' '.join(compare))
    return 0


if __name__ == '__main__':
    sys.exit(main())
