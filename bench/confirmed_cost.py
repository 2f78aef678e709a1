# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What confirmed labels cost per labelled frame and in memory, beside the causal labels alone.

Real YuMi trials as bags, every labelled frame timed (a ``push_pose`` that labels: readiness,
spacing, features, model, decoder, and with a lag the smoother and the lagged classifier), the
variants in turn on the same frames (each round starting with the next), ``--rounds``
times; medians of the rounds' p50 and p99, and the p50 and p99 of each frame's fastest round
(the same frames in the same order every round: what is left when a frame's slowness was the
machine's, an interrupt or another process, rather than the code's):

- ``causal``: lag 0 (what the benchmark's per-frame rows time);
- ``smoothed``: lag 1 s over the causal classifier (the model without its lagged classifier);
- ``lagged + smoothed``: lag 1 s as the model confirms (its lagged classifier, its blend).

A model without a lagged classifier (the shipped one confirms from the causal classifier, as
its training chose) is given one first, ``--lagged-copy``: the lagged classifier fitted as
``train`` fits it (its families at the lagged size, on every annotated trial's rows labelled
1 s back, the model's features and calibration), written beside a copy of the model.

Then the resident memory of a fresh process after start-up (bench/footprint.py) for the model
timed and for the one given (``--model``, the shipped one by default), in turn, median of
``--rounds``.

    python bench/confirmed_cost.py --desk ../shared/desk/yumi --lagged-copy /tmp/lagged
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import gc
import json
from pathlib import Path
import shutil
import sys
import tempfile
import time
from typing import Optional

from benchmark import probe_footprint  # bench/, beside this script
import numpy as np

from desk_ros.core.model import RecognitionModel, default_model_path, load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.readers import load_folder


def variants(model: RecognitionModel) -> dict[str, tuple[RecognitionModel, float]]:
    """Return name -> (model, lag) of the three ways to run ``model`` (see the docstring)."""
    alone = replace(model, manifest=replace(model.manifest, confirmed=None), lagged=None)
    return {'causal': (model, 0.0), 'smoothed': (alone, 1.0), 'lagged + smoothed': (model, 1.0)}


def frame_times(bags: list, model: RecognitionModel, lag: float) -> np.ndarray:
    """Return the ms of every labelling push over ``bags``."""
    times, clock = [], time.perf_counter
    for contents in bags:
        recognizer = OnlineRecognizer(model, lag_s=lag)
        for msg in contents.messages:
            started = clock()
            labelled = recognizer.push(msg.arm, msg.kind, msg.stamp, msg.values) is not None
            if labelled:
                times.append(clock() - started)
    return np.asarray(times) * 1e3


def round_percentiles(rounds: list[np.ndarray]) -> tuple[float, float]:
    """Return the medians over ``rounds`` of each round's p50 and p99."""
    p50, p99 = np.median([np.percentile(t, [50, 99]) for t in rounds], axis=0)
    return float(p50), float(p99)


def lagged_copy(path: Path, trials: list, folder: Path, seed: int = 0) -> Path:
    """Copy the model at ``path`` into ``folder`` with a lagged classifier (1 s); return it."""
    from desk_ros.core.confirmed import ConfirmedSetting
    from desk_ros.core.manifest import ConfirmedModel
    from desk_ros.core.model import graph_path, lagged_graph_path
    from desk_ros.study.classifiers import make_estimator, single_threaded
    from desk_ros.study.dataset import build
    from desk_ros.study.model_export import write_graph

    manifest = load_model(path, row_kind='online').manifest
    folder.mkdir(parents=True, exist_ok=True)
    copy = folder / path.name
    shutil.copy(graph_path(path), graph_path(copy))
    rows = build(trials, 'online', manifest.spec, stride=4, lag=1.0)
    families = tuple(manifest.classifier.split(' + '))
    estimator = single_threaded(
        make_estimator(families, seed, lagged=True).fit(rows.features, rows.labels)
    )
    graph = write_graph(
        copy,
        lagged_graph_path(copy),
        estimator,
        classifier=manifest.classifier,
        spec=manifest.spec,
        compact=True,
    )
    blend = manifest.task_model.blend
    confirmed = ConfirmedModel(ConfirmedSetting(1.0, 'lagged', blend), graph)
    text = json.dumps(replace(manifest, confirmed=confirmed).to_json(), indent=1)
    copy.write_text(text + '\n', encoding='utf-8')
    return copy


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=Path('../shared/desk/yumi'))
    parser.add_argument('--model', type=Path, default=None, help='default: the shipped model')
    parser.add_argument(
        '--lagged-copy',
        type=Path,
        default=None,
        help='a folder: time a copy of the model given a lagged classifier there',
    )
    parser.add_argument('--trials', type=int, default=8, help='annotated trials, in order')
    parser.add_argument('--rounds', type=int, default=3)
    args = parser.parse_args(argv)
    given = args.model or default_model_path()
    annotated = [t for t in load_folder(args.desk).trials if t.segments]
    path = given if args.lagged_copy is None else lagged_copy(given, annotated, args.lagged_copy)
    model = load_model(path, row_kind='online')
    confirmed = model.manifest.confirmed
    says = 'nothing (smooths the causal classifier)' if confirmed is None else confirmed.setting
    print(f'model {path}: confirms {says}', flush=True)
    trials = annotated[: args.trials]
    with tempfile.TemporaryDirectory(prefix='desk_confirmed_') as work:
        bags = []
        for trial in trials:
            write_bag(trial, Path(work) / trial.name.replace('/', '_'))
            bags.append(read_bag(Path(work) / trial.name.replace('/', '_')))
    gc.collect()
    gc.freeze()
    runs = {name: [] for name in variants(model)}
    order = list(variants(model).items())
    for round_ in range(args.rounds):
        # each round starts with another variant: none always runs first (cold) or last
        turn = round_ % len(order)
        for name, (variant, lag) in order[turn:] + order[:turn]:
            runs[name].append(frame_times(bags, variant, lag))
    base = round_percentiles(runs['causal'])
    print(f'\n{len(trials)} real trials, {args.rounds} rounds in turn; ms per labelled frame')
    print(
        '| variant | frames | p50 | p99 | p50 / causal | p99 / causal '
        "| each frame's fastest round: p50, p99 |"
    )
    print('|---|---|---|---|---|---|---|')
    for name, rounds in runs.items():
        p50, p99 = round_percentiles(rounds)
        f50, f99 = np.percentile(np.min(rounds, axis=0), [50, 99])
        print(
            f'| {name} | {len(rounds[0])} | {p50:.3f} | {p99:.3f} | {p50 / base[0]:.2f} | '
            f'{p99 / base[1]:.2f} | {f50:.3f}, {f99:.3f} |'
        )
    models = {'timed': path, **({'given': given} if given != path else {})}
    memory = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, manifest in models.items():
            memory[name].append(probe_footprint(manifest)['rss_mb']['freed heap returned'])
    print('\n| manifest | RSS after start-up, MB (median) | rounds |')
    print('|---|---|---|')
    for name, values in memory.items():
        print(f'| {name}: {models[name]} | {np.median(values):.1f} | {len(values)} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
