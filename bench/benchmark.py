# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""desk_ros benchmark: per-frame inference, end to end over DDS, offline replay.

Every comparison runs side by side in this one run and is printed as one
table (also written as CSV); the DDS rows run the shipped model and a
baseline with its main window only in turn, ``--dds-rounds`` times each.
Real data: the YuMi files in ../shared/desk. The DDS load is synthetic
motion published by a separate driver process.

    make bench                      # or: python bench/benchmark.py --help

``--baseline PREFIX`` (an install of another commit, ``bash bench/baseline.sh REV`` builds
it) runs labelled frames and the node at 1 and 2 kHz under that code beside today's, in turn.
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import replace
import gc
import json
import os
from pathlib import Path
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from typing import Optional

import numpy as np
import psutil

from desk_ros.core.decoder import TaskDecoder
from desk_ros.core.envelope import input_envelope
from desk_ros.core.features import causal_series_features
from desk_ros.core.model import RecognitionModel, default_model_path, load_model
from desk_ros.core.readiness import spacing_problem
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.trial import ARMS
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.readers import load_folder
from desk_ros.io.replay import replay
from desk_ros.ros.live import recognizer_command, stop_node, stoppable
from desk_ros.study.classifiers import SklearnPredictor, make_classifier, single_threaded
from desk_ros.study.dataset import build
from desk_ros.study.model_export import ModelParts, write_model

HERE = Path(__file__).resolve().parent
DEFAULT_DESK = HERE.parent.parent / 'shared' / 'desk' / 'yumi'


STRIDE, SEED = 4, 0  # how the shipped model was trained (its manifest's provenance says so)


def timed_replay(contents, model: RecognitionModel) -> tuple[np.ndarray, list]:
    """Seconds of each push_pose that produced a label (features + model), and the labels."""
    recognizer = OnlineRecognizer(model)
    times = []
    labels = []
    clock = time.perf_counter
    for msg in contents.messages:
        started = clock()
        result = recognizer.push(msg.arm, msg.kind, msg.stamp, msg.values)
        if result is not None:  # a gripper reading triggers nothing: not timed
            times.append(clock() - started)
            labels.append(result.raw_index)
    return np.asarray(times), labels


def stage_profile(bags: list, model: RecognitionModel, min_frames: int, rows: list) -> None:
    """Where a labelled frame's time goes: each stage of ``classify`` timed on its own.

    The recognizer runs as in the node; at each reference-arm pose the stages are
    timed once more outside it (readiness checks, the spacing check, features, the
    graph, the task decoder on a decoder of its own), then ``classify`` moves it on.
    """
    stages = {name: [] for name in ('readiness', 'spacing', 'features', 'model', 'decoder')}
    clock = time.perf_counter
    frames = 0
    for contents in bags:
        recognizer = OnlineRecognizer(model, trigger='rate')  # pushes only; labels below
        decoder = TaskDecoder(model.task_model) if model.task_model is not None else None
        for msg in contents.messages:
            recognizer.push(msg.arm, msg.kind, msg.stamp, msg.values)
            if msg.kind != 'pose' or msg.arm != recognizer.reference_arm:
                continue
            stamp = msg.stamp
            t0 = clock()
            ready = recognizer.why_not_ready(stamp)
            t1 = clock()
            spacing_problem(
                recognizer.buffers,
                stamp,
                spec=recognizer.spec,
                spacing=model.manifest.envelope.spacing,
            )
            t2 = clock()
            if ready is None:
                views = [recognizer.buffers[a].view() for a in ARMS]
                t3 = clock()
                features = causal_series_features(views, np.array([stamp]), model.spec)
                t4 = clock()
                raw = model.predict_proba(features)[0]
                t5 = clock()
                if decoder is not None:
                    decoder.step(stamp, raw)
                t6 = clock()
                # readiness includes the spacing check: it is timed apart above
                stages['readiness'].append((t1 - t0) - (t2 - t1))
                stages['spacing'].append(t2 - t1)
                stages['features'].append(t4 - t3)
                stages['model'].append(t5 - t4)
                stages['decoder'].append(t6 - t5)
                frames += 1
            recognizer.classify(stamp)
        if frames >= min_frames:
            break
    for name, times in stages.items():
        t = np.asarray(times) * 1e3
        rows.append(
            {
                'benchmark': 'per frame, one stage, real YuMi',
                'variant': name,
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )


def sklearn_counterpart(
    trials: list, model: RecognitionModel, work: Path
) -> tuple[RecognitionModel, Path]:
    """Retrain the shipped model's recipe for scikit-learn (model files hold no estimator).

    Also writes the same forest as skl2onnx exports it, with every zero leaf
    weight kept (the shipped graph before it was compacted); returns its path.
    """
    data = build(trials, 'online', model.spec, stride=STRIDE)
    estimator = single_threaded(
        make_classifier(model.classifier, SEED).fit(data.features, data.labels)
    )
    path = work / 'not_compacted.json'
    m = model.manifest
    write_model(
        path,
        ModelParts(
            estimator=estimator,
            classifier=m.classifier,
            spec=m.spec,
            reference_arm=m.reference_arm,
            task_model=m.task_model,
            envelope=m.envelope,
            provenance={
                'data_source': 'benchmark: the shipped recipe retrained, graph not compacted'
            },
            classes=m.classes,
        ),
        check_rows=data.features,
        compact=False,
    )
    return replace(
        model, predictor=SklearnPredictor(estimator, len(model.classes)), backend='scikit-learn'
    ), path


def per_frame(bags: list, models: list, min_frames: int, rows: list) -> None:
    """Features + model per labelled frame, scikit-learn vs onnxruntime, over the same frames."""
    labels = {}
    for model in models:
        samples, labels[model.backend] = [], []
        for contents in bags:
            times, frame_labels = timed_replay(contents, model)
            samples.append(times)
            labels[model.backend] += frame_labels
            if sum(map(len, samples)) >= min_frames:
                break
        t = np.concatenate(samples) * 1e3
        rows.append(
            {
                'benchmark': 'per frame (features + model), real YuMi',
                'variant': model.backend,
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )
    slow, fast = rows[-2], rows[-1]
    fast['speedup_p50'] = slow['p50_ms'] / fast['p50_ms']
    fast['speedup_p99'] = slow['p99_ms'] / fast['p99_ms']
    agree = np.mean(np.array(labels['scikit-learn']) == np.array(labels['onnxruntime']))
    slow['variant'] += (
        f' (retrained here; same label as the graph on {100 * agree:.2f} % of frames)'
    )
    model = models[-1]
    if model.task_model is not None:
        decoder, rng = TaskDecoder(model.task_model), np.random.default_rng(0)
        proba = rng.dirichlet(np.ones(len(model.classes)), size=fast['frames'])
        t = []
        for i, p in enumerate(proba):
            started = time.perf_counter()
            decoder.step(0.1 * i, p)
            t.append(time.perf_counter() - started)
        t = np.asarray(t) * 1e3
        rows.append(
            {
                'benchmark': 'task decoding per frame (included above)',
                'variant': 'numpy forward filter',
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )


def segment_events_cost(bags: list, model: RecognitionModel, min_frames: int, rows: list) -> None:
    """Time the segment events of each labelled frame of real bags (the labeller's last step).

    The frames that issue an outcome event (the features of a whole attempt) are quoted apart.
    """
    every, judged = [], []

    def timed(own):
        def segment_events(recognition):
            started = time.perf_counter()
            events = own(recognition)
            every.append(time.perf_counter() - started)
            if any(e.kind == 'outcome' for e in events):
                judged.append(every[-1])
            return events

        return segment_events

    for contents in bags:
        recognizer = OnlineRecognizer(model)
        recognizer.labels.segment_events = timed(recognizer.labels.segment_events)
        for msg in contents.messages:
            recognizer.push(msg.arm, msg.kind, msg.stamp, msg.values)
        if len(every) >= min_frames:
            break
    for variant, t in (('every frame', every), ('frames issuing an outcome event', judged)):
        if t:
            t = np.asarray(t) * 1e3
            rows.append(
                {
                    'benchmark': 'segment events per frame (after its label, not included above)',
                    'variant': variant,
                    'frames': len(t),
                    'p50_ms': np.percentile(t, 50),
                    'p99_ms': np.percentile(t, 99),
                }
            )


def extra_windows_cost(
    trials: list, bags: list, shipped: RecognitionModel, work: Path, min_frames: int, rows: list
) -> Optional[Path]:
    """Time per frame on onnxruntime: the shipped features against its main window alone.

    The baseline is trained here on the same trials with the extra windows
    left out, so the two differ only in the features; their frames are timed
    in turn, bag by bag. Returns the baseline model's path (None when the
    shipped model has no extra windows).
    """
    if not shipped.spec.extra_windows:
        return None
    spec = replace(shipped.spec, extra_windows=())
    data = build(trials, 'online', spec, stride=STRIDE)
    estimator = single_threaded(
        make_classifier(shipped.classifier, SEED).fit(data.features, data.labels)
    )
    path = work / 'baseline.json'
    baseline = write_model(
        path,
        ModelParts(
            estimator=estimator,
            classifier=shipped.classifier,
            spec=spec,
            reference_arm=shipped.reference_arm,
            task_model=shipped.task_model,
            envelope=input_envelope(trials, spec),
            provenance={'data_source': 'benchmark baseline'},
            classes=data.classes,
        ),
        check_rows=data.features,
    )
    times = timed_in_turn(
        bags,
        {
            f'{spec.name} (baseline, trained here)': baseline,
            f'shipped: {shipped.spec.name}': shipped,
        },
        min_frames,
    )
    for name, t in times.items():
        rows.append(
            {
                'benchmark': 'per frame, extra windows cost, onnxruntime',
                'variant': name,
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )
    return path


def timed_in_turn(bags: list, models: dict, min_frames: int) -> dict:
    """Milliseconds per labelled frame of each model, timed in turn per bag (machines drift)."""
    samples = {name: [] for name in models}
    for contents in bags:
        for name, model in models.items():
            samples[name].append(timed_replay(contents, model)[0])
        if sum(map(len, next(iter(samples.values())))) >= min_frames:
            break
    return {name: np.concatenate(s) * 1e3 for name, s in samples.items()}


def compared_per_frame(bags: list, models: dict, min_frames: int, rows: list) -> None:
    """Per frame on onnxruntime: the shipped model beside the models given with --compare-model."""
    for name, t in timed_in_turn(bags, models, min_frames).items():
        rows.append(
            {
                'benchmark': 'per frame, shipped and compared models, onnxruntime',
                'variant': name,
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )


def spacing_cost(bags: list, shipped: RecognitionModel, min_frames: int, rows: list) -> None:
    """Per frame with and without the spacing check (the model's limits removed), in turn."""
    envelope = replace(shipped.manifest.envelope, spacing=None)
    without = replace(shipped, manifest=replace(shipped.manifest, envelope=envelope))
    timed = timed_in_turn(bags, {'shipped': shipped, 'no spacing limits': without}, min_frames)
    for name, t in timed.items():
        rows.append(
            {
                'benchmark': 'per frame (features + model), spacing check on and off',
                'variant': name,
                'frames': len(t),
                'p50_ms': np.percentile(t, 50),
                'p99_ms': np.percentile(t, 99),
            }
        )


def offline_replay(contents, path: Path, models: list, rows: list) -> None:
    """One real trial replayed through the core as fast as it goes, as a multiple of real time."""
    stamps = [m.stamp for m in contents.messages]
    duration = max(stamps) - min(stamps)
    for model in models:
        runs = []
        for _ in range(3 if model.backend == 'onnxruntime' else 1):
            started = time.perf_counter()
            replay(contents, OnlineRecognizer(model))
            runs.append(time.perf_counter() - started)
        rows.append(
            {
                'benchmark': f'offline replay of {path.name} ({duration:.0f} s)',
                'variant': model.backend,
                'seconds': float(np.median(runs)),
                'x_real_time': duration / float(np.median(runs)),
            }
        )
    started = time.perf_counter()
    read_bag(path)
    rows.append(
        {
            'benchmark': f'reading {path.name} from rosbag2 (decode only)',
            'variant': 'rosbags',
            'seconds': time.perf_counter() - started,
        }
    )


def probe_footprint(path: Path) -> dict:
    """Run bench/footprint.py on the model at ``path`` in a fresh process; return its JSON."""
    done = subprocess.run(
        [sys.executable, str(HERE / 'footprint.py'), str(path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=True,
    )
    return json.loads(done.stdout.splitlines()[-1])


def footprint(models: dict, rounds: int, rows: list) -> None:
    """RSS of a fresh process after each start-up stage (bench/footprint.py), models in turn."""
    results = {name: [] for name in models}
    for _ in range(rounds):
        for name, path in models.items():
            results[name].append(probe_footprint(path))
    for name, runs in results.items():
        stages = list(runs[0]['rss_mb'])
        median = {s: float(np.median([r['rss_mb'][s] for r in runs])) for s in stages}
        steps = ', '.join(f'{s} {median[s]:.0f}' for s in stages)
        rows.append(
            {
                'benchmark': 'footprint of a fresh process, RSS MB after each start-up stage '
                '(median)',
                'variant': f'{name}: {steps}',
                'rss_mb': median[stages[-1]],
                'seconds': float(np.median([r['import_and_load_s'] for r in runs])),
                'model_files_mb': sum(p.stat().st_size for p in _model_files(models[name])) / 1e6,
            }
        )


def install_env(prefix: Path) -> dict[str, str]:
    """Return the environment that makes ``prefix``'s desk_ros the one imported and run."""
    version = f'python{sys.version_info.major}.{sys.version_info.minor}'
    return {
        'PYTHONPATH': str(prefix / 'lib' / version / 'site-packages'),
        'AMENT_PREFIX_PATH': str(prefix),
    }


def frames_versus_baseline(desk: Path, baseline: Path, rounds: int, rows: list) -> None:
    """Time labelled frames of the real bags under today's code and ``baseline``'s, in turn."""
    script = [sys.executable, str(HERE / 'frame_times.py'), '--desk', str(desk)]
    results: dict[str, list] = {'today': [], 'baseline': []}
    for _ in range(rounds):
        for name, env in (('today', {}), ('baseline', install_env(baseline))):
            out = subprocess.run(
                script, env=dict(os.environ, **env), capture_output=True, text=True, check=True
            ).stdout
            results[name].append(json.loads(out.splitlines()[-1]))
    for name, runs in results.items():
        rows.append(
            {
                'benchmark': 'per frame (push_pose that labels), real YuMi, 29 trials',
                'variant': f'{name}'
                + (f' ({baseline.parent.parent.name})' if name != 'today' else '')
                + f', median of {rounds} runs',
                'frames': runs[0]['frames'],
                'p50_ms': float(np.median([r['p50_ms'] for r in runs])),
                'p99_ms': float(np.median([r['p99_ms'] for r in runs])),
            }
        )
    today, before = rows[-2], rows[-1]
    today['speedup_p50'] = before['p50_ms'] / today['p50_ms']
    today['speedup_p99'] = before['p99_ms'] / today['p99_ms']
    same = {r['labels_sha256'] for runs in results.values() for r in runs}
    today['variant'] += ', same label on every frame' if len(same) == 1 else ', LABELS DIFFER'


def _model_files(manifest: Path) -> list:
    return [manifest, manifest.with_name(json.loads(manifest.read_text())['graph']['file'])]


def wait_until_ready(node: subprocess.Popen, timeout: float = 60.0) -> float:
    """Seconds until the node logs that it loaded its model (its subscriptions are up then)."""
    started = time.monotonic()
    while time.monotonic() - started < timeout:
        line = node.stderr.readline()
        if not line:
            raise SystemExit(f'the recognizer exited during start-up (code {node.wait()})')
        if 'loaded ' in line:
            return time.monotonic() - started
    raise SystemExit(f'the recognizer did not start within {timeout:g} s')


def end_to_end(
    model: Path,
    rate: float,
    seconds: float,
    parameters: dict,
    domain_id: int,
    rows: list,
    name: str = 'shipped',
    prefix: Optional[Path] = None,
) -> None:
    """Run the installed node, driven over DDS by a publisher process; ``name`` names the model.

    ``prefix``: run the node of that install (another commit's, see ``bench/baseline.sh``).
    """
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    command = recognizer_command(model, parameters)
    if prefix is not None:
        command[0] = str(prefix / 'lib' / 'desk_ros' / 'recognizer')
    node = subprocess.Popen(
        stoppable(command),
        env=env if prefix is None else dict(env, **install_env(prefix)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    startup_s = wait_until_ready(node)
    rss_ready = psutil.Process(node.pid).memory_info().rss
    driver = subprocess.Popen(
        [sys.executable, str(HERE / 'drive.py'), '--rate', str(rate), '--seconds', str(seconds)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        process = psutil.Process(node.pid)
        driver.stderr.readline()  # READY: discovery done, driving starts
        time.sleep(3.0)  # the driver's warm-up
        cpu0, rss0, t0 = sum(process.cpu_times()[:2]), process.memory_info().rss, time.monotonic()
        out, err = driver.communicate(timeout=seconds + 120)
        cpu1, rss1, t1 = sum(process.cpu_times()[:2]), process.memory_info().rss, time.monotonic()
    finally:
        stop_node(node)
    lines = [line for line in out.splitlines() if line.startswith('{')]
    if not lines:
        raise SystemExit(f'the driver printed no result:\n{out}\n{err}\n{node.stderr.read()}')
    result = json.loads(lines[-1])
    trigger = parameters.get('trigger', 'reference')
    rows.append(
        {
            'benchmark': f'DDS end to end, {rate:g} Hz per topic',
            'variant': f'trigger {trigger}'
            + (f' at {parameters["rate_hz"]} Hz' if trigger == 'rate' else '')
            + f', {result["node_backend"]}, {name}'
            + ('' if prefix is None else f', code of {prefix.parent.parent.name}'),
            'seconds': result['seconds'],
            'p50_ms': result['latency_ms'].get('p50'),
            'p99_ms': result['latency_ms'].get('p99'),
            'latency_p50_first_half_ms': result['latency_p50_ms_first_half'],
            'latency_p50_second_half_ms': result['latency_p50_ms_second_half'],
            'labels_per_s': result['labels_per_s'],
            'input_sent': 4 * result['sent_per_topic'],
            'input_dropped': sum(result['dropped'].values()),
            'driver_stalls': result['driver_stalls'],
            'driver_ticks_skipped': result['driver_ticks_skipped'],
            'node_missing': result['node_missing'],
            'periods_not_ok': f'{result["periods_not_ok"]}/{result["diagnostics_periods"]}',
            'late_samples': sum(result['late'].values()),
            'node_cpu_cores': (cpu1 - cpu0) / (t1 - t0),
            'node_startup_s': startup_s,
            'node_rss_ready_mb': rss_ready / 1e6,
            'node_rss_start_mb': rss0 / 1e6,
            'node_rss_end_mb': rss1 / 1e6,
            'rss_growth_pct': 100 * (rss1 - rss0) / rss0,
            'node_exit_code': node.returncode,
        }
    )


COLUMNS = [
    'benchmark',
    'variant',
    'frames',
    'p50_ms',
    'p99_ms',
    'speedup_p50',
    'speedup_p99',
    'seconds',
    'x_real_time',
    'labels_per_s',
    'input_sent',
    'input_dropped',
    'driver_stalls',
    'driver_ticks_skipped',
    'node_missing',
    'periods_not_ok',
    'late_samples',
    'latency_p50_first_half_ms',
    'latency_p50_second_half_ms',
    'node_cpu_cores',
    'node_startup_s',
    'node_rss_ready_mb',
    'node_rss_start_mb',
    'node_rss_end_mb',
    'rss_growth_pct',
    'rss_mb',
    'model_files_mb',
    'node_exit_code',
]


def _fmt(value) -> str:
    if value is None:
        return ''
    if isinstance(value, float):
        return f'{value:.4g}' if abs(value) < 1000 else f'{value:.0f}'
    return str(value)


def print_table(rows: list) -> None:
    for row in rows:
        head = f'{row["benchmark"]} [{row["variant"]}]'
        cells = ', '.join(f'{k}={_fmt(row[k])}' for k in COLUMNS[2:] if row.get(k) is not None)
        print(f'- {head}: {cells}')


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, default=DEFAULT_DESK, help='real YuMi folder')
    parser.add_argument('--model', type=Path, default=None, help='default: the shipped model')
    parser.add_argument(
        '--frames', type=int, default=10000, help='labelled frames per backend, at least'
    )
    parser.add_argument('--seconds', type=float, default=60.0, help='measured seconds per DDS run')
    parser.add_argument('--domain-id', type=int, default=77)
    parser.add_argument(
        '--dds-rounds', type=int, default=2, help='DDS runs per model and rate, in turn'
    )
    parser.add_argument(
        '--footprint-rounds',
        type=int,
        default=3,
        help='fresh processes per model for the footprint',
    )
    parser.add_argument(
        '--compare-model',
        action='append',
        default=[],
        metavar='NAME=MANIFEST',
        help='another model run beside the shipped one (footprint, per frame, 100 Hz DDS)',
    )
    parser.add_argument('--skip-dds', action='store_true')
    parser.add_argument(
        '--baseline',
        type=Path,
        default=None,
        metavar='PREFIX',
        help="another commit's install (bash bench/baseline.sh REV prints it): its node and "
        "frames run beside today's, in turn",
    )
    parser.add_argument(
        '--only-versus',
        action='store_true',
        help='with --baseline: only the rows that compare with it (frames, DDS at 1 and 2 kHz)',
    )
    parser.add_argument('--out', type=Path, default=Path('reports/bench/benchmark.csv'))
    args = parser.parse_args(argv)
    model = args.model or default_model_path()
    try:
        shipped = load_model(model, row_kind='online')
        compare = {
            name: Path(path) for name, path in (item.split('=', 1) for item in args.compare_model)
        }
        for path in compare.values():
            load_model(path, row_kind='online')
    except ValueError as exc:  # a ModelError, or NAME=MANIFEST without its '='
        print(f'benchmark: {exc}', file=sys.stderr)
        return 2
    print(
        f'machine: {platform.machine()}, {os.cpu_count()} cores, Python '
        f'{platform.python_version()}; model {model}',
        flush=True,
    )

    if args.only_versus and args.baseline is None:
        print('benchmark: --only-versus needs --baseline', file=sys.stderr)
        return 2
    rows = []
    if args.only_versus:
        versus_baseline(args, model, rows)
        return write_rows(rows, args.out)
    trials = [t for t in load_folder(args.desk).trials if t.segments]
    work = Path(tempfile.mkdtemp(prefix='desk_bench_'))
    try:
        bags, paths = [], []
        for trial in trials:
            paths.append(work / trial.name.replace('/', '_'))
            write_bag(trial, paths[-1])
            bags.append(read_bag(paths[-1]))
        # The bags are hundreds of thousands of Python objects a live node never holds: keep the
        # collector from walking them inside timed frames.
        gc.collect()
        gc.freeze()
        print(f'{len(bags)} real trials as bags in {work}', flush=True)
        slow, not_compacted = sklearn_counterpart(trials, shipped, work)
        footprint(
            {'shipped': model, 'same forest, graph not compacted': not_compacted, **compare},
            args.footprint_rounds,
            rows,
        )
        models = [slow, shipped]
        per_frame(bags, models, args.frames, rows)
        stage_profile(bags, shipped, args.frames, rows)
        spacing_cost(bags, shipped, args.frames, rows)
        segment_events_cost(bags, shipped, args.frames, rows)
        if compare:
            compared_per_frame(
                bags,
                {'shipped': shipped, **{name: load_model(path) for name, path in compare.items()}},
                args.frames,
                rows,
            )
        baseline = extra_windows_cost(trials, bags, shipped, work, args.frames, rows)
        offline_replay(bags[0], paths[0], models, rows)
        if not args.skip_dds:
            nodes = {'shipped': model}
            if baseline is not None:
                nodes['baseline, main window only'] = baseline
            for rate, parameters in ((100.0, {}), (1000.0, {'trigger': 'rate', 'rate_hz': 100.0})):
                # the compared models only at 100 Hz: the footprint and latency rows are what they
                # are for
                runs = dict(nodes, **(compare if rate == 100.0 else {}))
                for _ in range(args.dds_rounds):  # the models in turn: the machine drifts
                    for name, path in runs.items():
                        end_to_end(
                            path, rate, args.seconds, parameters, args.domain_id, rows, name
                        )
        if args.baseline is not None:
            versus_baseline(args, model, rows)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return write_rows(rows, args.out)


def versus_baseline(args: argparse.Namespace, model: Path, rows: list) -> None:
    """Today's code beside ``args.baseline``'s: labelled frames, then the node at 1 and 2 kHz."""
    frames_versus_baseline(args.desk, args.baseline, args.dds_rounds, rows)
    for rate in (1000.0, 2000.0):
        for _ in range(args.dds_rounds):  # in turn: the machine drifts
            for name, prefix in (('shipped', None), ('shipped', args.baseline)):
                end_to_end(
                    model,
                    rate,
                    args.seconds,
                    {'trigger': 'rate', 'rate_hz': 100.0},
                    args.domain_id,
                    rows,
                    name,
                    prefix,
                )


def write_rows(rows: list, out: Path) -> int:
    """Print the table and write it as CSV to ``out``; return the exit code."""
    print_table(rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, 'w', newline='', encoding='utf-8') as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(row.get(k)) for k in COLUMNS})
    print(f'written: {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
