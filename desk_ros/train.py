# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros train``: the study's experiments, a report, and the online model.

With no ``--data`` it runs on synthetic YuMi-like recordings it writes
itself (the embedded default); point ``--data`` at ``../shared/desk/yumi``
for the real files.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import datetime
from pathlib import Path
import platform
import shlex
import sys
import time

from desk_ros.core.decoder import held_out_task_models, learn_task_model
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import graph_path
from desk_ros.core.trial import REFERENCE_ARM, SURGEMES, Trial
from desk_ros.errors import NOT_DONE, DeskError
from desk_ros.io import synthetic
from desk_ros.io.readers import load_folder
from desk_ros.io.synthetic import is_synthetic
from desk_ros.progress import Progress, progress_callback
from desk_ros.study.classifiers import (
    CLASSIFIERS,
    MAX_TRAIN_ROWS,
    STUDY_CLASSIFIERS,
    make_estimator,
    single_threaded,
)
from desk_ros.study.dataset import Dataset, build, fingerprint
from desk_ros.study.experiments import (
    leave_one_subject_out,
    random_splits,
    summarise,
    transfer_sweep,
)
from desk_ros.study.model_export import input_envelope, write_model
from desk_ros.study.online_study import default_choices, run_study
from desk_ros.study.report import ReportContext, write_report
from desk_ros.study.segment_study import (
    fitted_outcome_model,
    model_gate,
    outcome_rows,
    run_segment_study,
    segment_metrics,
)
from desk_ros.study.selection import BACKENDS, Grid, model_setting, nested_loso

TRANSFER_RATIOS = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0)
# the sweep moves by several points from one real-trial split to another
TRANSFER_SPLITS = (0, 1, 2)
PROTOCOL_CHOICES = (
    'sequence',
    'frame',
    'online',
    'decoding',
    'nested',
    'segments',
    'transfer',
)
# the plain forward filter; other weights are reported, not chosen on test subjects
DECODER_WEIGHT = 1.0
STUDY_WEIGHTS = (0.5, DECODER_WEIGHT, 2.0)
# Measured on unseen YuMi operators (the training report's decoding study and `make extras`): a 3 s
# window best of 1, 1.5 and 3 s; beside it an 8 s context of 4 coefficients, best of the contexts
# tried, and a 0.5 s window of 4 coefficients, best of the short windows tried
DEFAULT_ONLINE = {
    'variant': 'rfft_phase',
    'coefficients': 8,
    'window_seconds': 3.0,
    'extra_windows': ((8.0, 4), (0.5, 4)),
}
DEFAULT_SEQUENCE = {'variant': 'raw'}
# What nested selection chooses among (the report's "Nested selection"): the shipped windows and
# two neighbours, the decoder's exponent, expected durations and blend, with extra trees;
# LightGBM and its mean with extra trees are compared under the same procedure but not deployed:
# the mean would take the node past its footprint budget (README, Nested selection)
NESTED_GRID = Grid(
    features={
        '3 s + 8 s + 0.5 s': DEFAULT_ONLINE,
        '3 s + 8 s': {**DEFAULT_ONLINE, 'extra_windows': ((8.0, 4),)},
        '1.5 s + 8 s + 0.5 s': {**DEFAULT_ONLINE, 'window_seconds': 1.5},
    },
    families=('extra_trees', 'lightgbm'),
    blends=(0.0, 0.25, 0.5, 0.75, 1.0),
    duration_scales=(0.5, 0.7, 1.0),
    deployable=('extra_trees',),
)


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog='train', description=__doc__.splitlines()[0])
    parser.add_argument(
        '--data', type=Path, help='DESK folder of one robot (default: write synthetic YuMi data)'
    )
    parser.add_argument('--robot', help='robot of --data (default: detected from the file names)')
    parser.add_argument(
        '--sim',
        type=Path,
        help='simulated-domain folder for the transfer sweep '
        '(default: synthetic recordings of the same robot)',
    )
    parser.add_argument('--out', type=Path, default=Path('reports/train'), help='report folder')
    parser.add_argument(
        '--model',
        type=Path,
        help='where to write the online model: its manifest (.json), with the ONNX graph '
        'and the model card beside it',
    )
    parser.add_argument(
        '--model-classifier',
        default='extra_trees',
        choices=CLASSIFIERS,
        help="the model's classifier when the nested protocol does not run (it chooses otherwise)",
    )
    parser.add_argument(
        '--model-holdout',
        nargs='+',
        default=[],
        metavar='SUBJECT',
        help='subjects left out of the written model (to replay them as unseen operators)',
    )
    parser.add_argument(
        '--classifiers', nargs='+', default=list(STUDY_CLASSIFIERS), choices=CLASSIFIERS
    )
    parser.add_argument(
        '--protocols',
        nargs='+',
        default=list(PROTOCOL_CHOICES),
        choices=PROTOCOL_CHOICES,
        help='decoding = the online feature / task-decoding study (leave-one-subject-out); '
        'nested = settings chosen inside the training subjects, scored on the held-out one; '
        'segments = segment events, confidence gate and failure prediction on its outer folds',
    )
    parser.add_argument(
        '--jobs',
        type=int,
        default=-1,
        help='parallel jobs of the nested grid (joblib n_jobs; -1: every core)',
    )
    parser.add_argument(
        '--backend',
        default='loky',
        choices=BACKENDS,
        help='joblib backend of the nested grid: loky (processes, the default), threading, '
        'multiprocessing, or one registered for a cluster (dask, ray)',
    )
    parser.add_argument(
        '--repeats', type=int, default=5, help='random 80/20 splits per classifier'
    )
    parser.add_argument(
        '--stride', type=int, default=4, help='use every n-th frame for frame-level rows'
    )
    parser.add_argument(
        '--window',
        type=float,
        default=DEFAULT_ONLINE['window_seconds'],
        help="online window length in seconds (the model's when nested does not run)",
    )
    parser.add_argument(
        '--extra-windows',
        type=extra_windows,
        default=DEFAULT_ONLINE['extra_windows'],
        help='online windows beside the main one, as SECONDS:COEFFICIENTS,... (none: ""; '
        "the model's when nested does not run)",
    )
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument(
        '--data-note', default='', help='provenance of --data, written into the model card'
    )
    parser.add_argument('--synthetic-subjects', type=int, default=4)
    parser.add_argument('--synthetic-trials', type=int, default=3)
    args = parser.parse_args(argv)
    if args.model is not None and args.model.suffix != '.json':
        parser.error(f'--model {args.model}: a model is written as its manifest, a .json file')
    return args


def extra_windows(text: str) -> tuple:
    """``--extra-windows`` text, e.g. ``8:4,0.5:4``, as ((seconds, coefficients), ...)."""
    try:
        return tuple(
            (float(w), int(c))
            for w, c in (item.split(':') for item in text.split(',') if item.strip())
        )
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'{text!r}: expected SECONDS:COEFFICIENTS pairs separated by commas'
        ) from None


def synthetic_folder(folder: Path, robot: str, subjects: int, trials: int, seed: int) -> Path:
    """Write a seeded synthetic recording set unless it is already there."""
    if not is_synthetic(folder):
        synthetic.generate(folder, robot, subjects, trials, seed)
    return folder


def run(args: argparse.Namespace) -> Path:
    """Run the experiments of ``args``; returns the report's path."""
    started = time.monotonic()
    out = args.out
    if args.data is None:
        args.data = synthetic_folder(
            out / 'data' / 'yumi',
            'yumi',
            args.synthetic_subjects,
            args.synthetic_trials,
            args.seed,
        )
    loaded = load_folder(args.data, args.robot, progress=progress_callback(f'reading {args.data}'))
    trials = [t for t in loaded.trials if t.segments]
    if not trials:
        raise DeskError(f'{args.data}: no annotated trials')
    label = 'SYNTHETIC data' if is_synthetic(args.data) else 'real data'
    args.protocols, limits = runnable_protocols(args.protocols, trials)
    if limits:
        print(f'train: {limits}', file=sys.stderr)
    calibration = domain_calibration(trials)
    specs = {
        'sequence': FeatureSpec(**DEFAULT_SEQUENCE, **calibration),
        'frame': FeatureSpec('raw', frames=1, **calibration),
        'online': FeatureSpec(
            **{
                **DEFAULT_ONLINE,
                'window_seconds': args.window,
                'extra_windows': args.extra_windows,
            },
            **calibration,
        ),
    }
    data = {
        p: build(trials, p, specs[p], args.stride)
        for p in ('sequence', 'frame', 'online')
        if p in args.protocols
    }
    subjects = sorted({t.subject for t in trials})
    # leave-one-subject-out folds, none with one subject
    subjects = subjects if len(subjects) > 1 else []
    steps = 0
    for p in ('sequence', 'frame', 'online'):
        if p in args.protocols:
            steps += len(args.classifiers) * (
                (args.repeats if p != 'online' else 0) + len(subjects)
            )
    sweeps = transfer_sweeps(args) if 'transfer' in args.protocols else []
    steps += (
        sum(len(calibrations) for _, _, calibrations in sweeps)
        * len(TRANSFER_RATIOS)
        * len(TRANSFER_SPLITS)
    )
    if 'decoding' in args.protocols:
        steps += len(default_choices(specs['online'])) * len(subjects)
    if 'nested' in args.protocols:
        steps += NESTED_GRID.steps(subjects)
    if 'segments' in args.protocols:
        steps += len(subjects)
    progress = Progress(steps, 'experiments')
    task_models = (
        held_out_task_models(trials, len(SURGEMES), DECODER_WEIGHT)
        if 'sequence' in args.protocols and subjects
        else None
    )
    results = []
    for protocol in ('sequence', 'frame', 'online'):
        if protocol not in args.protocols:
            continue
        for clf in args.classifiers:
            tick = lambda: progress.step(f'{protocol} {clf}')  # noqa: E731
            if protocol != 'online':
                results += random_splits(data[protocol], protocol, clf, args.repeats, tick=tick)
            if subjects:
                results += leave_one_subject_out(
                    data[protocol],
                    protocol,
                    clf,
                    tick=tick,
                    task_models=task_models if protocol == 'sequence' else None,
                )
    decoding = []
    if 'decoding' in args.protocols:
        decoding = run_study(
            trials,
            default_choices(specs['online']),
            args.model_classifier,
            args.stride,
            STUDY_WEIGHTS,
            args.seed,
            tick=lambda what: progress.step(f'decoding {what}'),
        )
    nested = None
    if 'nested' in args.protocols:
        nested = nested_loso(
            trials,
            NESTED_GRID,
            args.stride,
            args.seed,
            args.jobs,
            args.backend,
            tick=lambda what: progress.step(f'nested {what}'),
        )
    segments = None
    if 'segments' in args.protocols:
        segments = run_segment_study(trials, nested, tick=progress.step)
    transfer_note = ''
    if 'transfer' in args.protocols:
        sim_folder = args.sim or synthetic_folder(
            out / 'data' / f'{loaded.robot}_simulated',
            loaded.robot,
            args.synthetic_subjects,
            args.synthetic_trials,
            args.seed + 1,
        )
        sim_trials = [t for t in load_folder(sim_folder, loaded.robot).trials if t.segments]
        for protocol, clf, calibrations in sweeps:
            results += transfer_sweep(
                sim_trials,
                trials,
                protocol,
                clf,
                specs[protocol],
                TRANSFER_RATIOS,
                TRANSFER_SPLITS,
                calibrations,
                args.stride if protocol == 'online' else 1,
                tick=lambda: progress.step(f'transfer {protocol} {clf}'),
            )
        transfer_note = (
            'Sequence-wise for every classifier'
            + (
                f', online frame-wise for {args.model_classifier}'
                if 'online' in args.protocols
                else ''
            )
            + f'. Simulated domain: `{sim_folder}` '
            f'({"SYNTHETIC" if is_synthetic(sim_folder) else "as given"}, {len(sim_trials)} '
            f'trials, {sum(len(t.segments) for t in sim_trials)} segments). Real domain: '
            f'`{args.data}` ({label}). For each of {len(TRANSFER_SPLITS)} seeds, 30 % of the real '
            'trials are held out, by trial; the column is the share of the remaining real trials '
            'added to the simulated ones; cells are the mean ± standard deviation over the '
            "splits. `transfer`: each domain's features use their own calibration (angle centres, "
            "position centre and scale: unsupervised statistics of that domain's kinematics; the "
            "real domain's from the training pool, never the test trials); `transfer, shared "
            "calibration`: the simulated trials use the real domain's, for comparison."
        )
    model_text = ''
    if args.model is not None:
        model_text = _write_model(
            args,
            trials,
            data.get('online'),
            specs['online'],
            results,
            label,
            decoding,
            nested,
            segments,
        )
    context = ReportContext(
        label=label,
        data=str(args.data),
        robot=loaded.robot,
        trials=len(trials),
        segments=sum(len(t.segments) for t in trials),
        fingerprint=fingerprint(trials),
        command=_command(),
        seconds=time.monotonic() - started,
        machine=f'{platform.machine()}, {platform.python_version()}, 2 cores',
        load_report=loaded.report.summary() + (f'\n\n{limits}' if limits else ''),
        specs={k: v.to_dict() for k, v in specs.items()},
        notes=f'Frame-level rows use every {args.stride}. reference-arm ({REFERENCE_ARM}) '
        f'sample; SVM trains on at most {MAX_TRAIN_ROWS["svm"]} random rows.',
        transfer_title=f'sim-to-real, {label}',
        transfer_note=transfer_note,
        model=model_text,
        decoding=decoding,
        decoder_weight=DECODER_WEIGHT,
        nested=nested,
        nested_grid=NESTED_GRID,
        segment_study=segments,
    )
    return write_report(out, results, context)


def runnable_protocols(protocols: list, trials: list[Trial]) -> tuple[list, str]:
    """Return the protocols these trials can score, and what was left out and why ('' if nothing).

    Leave-one-subject-out (``online``, ``decoding``) needs two subjects, ``nested`` three;
    random splits (``sequence``, ``frame``) and the sim-to-real sweep need two trials. A model
    can be written from any one trial.
    """
    subjects = sorted({t.subject for t in trials})
    dropped = {}
    if len(subjects) < 2:
        dropped.update(
            dict.fromkeys(('online', 'decoding'), 'two subjects (leave-one-subject-out)')
        )
    if len(subjects) < 3:
        dropped['nested'] = 'three subjects (leave-one-subject-out inside leave-one-subject-out)'
    if 'nested' in dropped or 'nested' not in protocols:
        dropped['segments'] = 'the nested protocol in the same run (it scores its outer folds)'
    if len(trials) < 2:
        dropped.update(
            dict.fromkeys(('sequence', 'frame', 'transfer'), 'two trials (held-out splits)')
        )
    left_out = [p for p in protocols if p in dropped]
    if not left_out:
        return list(protocols), ''
    what = '; '.join(f'{p} needs {dropped[p]}' for p in left_out)
    scope = (
        f'{len(trials)} annotated trial{"s" if len(trials) != 1 else ""} of '
        f'{len(subjects)} subject{"s" if len(subjects) != 1 else ""}'
    )
    extra = (
        ' (sequence and frame are scored on random splits only)'
        if len(subjects) < 2 <= len(trials)
        else ''
    )
    return [p for p in protocols if p not in dropped], f'{scope}: not run: {what}{extra}'


def transfer_sweeps(args: argparse.Namespace) -> list:
    """List (protocol, classifier, calibrations) of each sim-to-real sweep.

    Every classifier sequence-wise with per-domain calibration; the model's classifier with both
    calibrations, sequence-wise and online.
    """
    both = ('per-domain', 'shared')
    sweeps = [
        ('sequence', clf, both if clf == args.model_classifier else both[:1])
        for clf in args.classifiers
    ]
    if args.model_classifier not in args.classifiers:
        sweeps.append(('sequence', args.model_classifier, both))
    if 'online' in args.protocols:
        sweeps.append(('online', args.model_classifier, both))
    return sweeps


def _write_model(
    args, trials, online: Dataset, spec: FeatureSpec, results, label, decoding, nested, segments
) -> str:
    """Write the online model; with a nested run, in the setting chosen on its subjects.

    With the segment study, the model also carries the confidence gate (chosen by
    leave-one-subject-out among its training subjects) and the outcome model (trained on their
    annotated attempts).
    """
    holdout = set(args.model_holdout)
    unknown = holdout - {t.subject for t in trials}
    if unknown:
        raise DeskError(
            f'--model-holdout: no trials of {", ".join(sorted(unknown))} in {args.data}'
        )
    classifier, families = args.model_classifier, (args.model_classifier,)
    weight, blend, duration_scale = DECODER_WEIGHT, 1.0, 1.0
    if nested is not None:
        subjects = sorted({t.subject for t in trials})
        try:
            chosen = model_setting(nested, NESTED_GRID, subjects, frozenset(holdout))
        except ValueError as exc:
            raise DeskError(f'--model-holdout: {exc}') from None
        classifier, families = chosen.family, tuple(m.family for m in chosen.members)
        weight, blend, duration_scale = chosen.weight, chosen.blend, chosen.duration_scale
        spec = replace(spec, **NESTED_GRID.features[chosen.members[0].features])
        online = None
    gate, outcome = None, None
    if segments is not None:
        kept = [s for s in subjects if s not in holdout]
        gate = tuple(model_gate(trials, nested, chosen, kept, frozenset(holdout)))
        rows = outcome_rows([t for t in trials if t.subject not in holdout])
        outcome = fitted_outcome_model(rows)
    if holdout:
        trials = [t for t in trials if t.subject not in holdout]
        spec = replace(spec, **domain_calibration(trials))
        online = None
    if online is None:
        online = build(trials, 'online', spec, args.stride)
    model = single_threaded(
        make_estimator(families, args.seed).fit(online.features, online.labels)
    )
    table = summarise(
        [
            r
            for r in results
            if r.protocol == 'online' and r.classifier == classifier and r.scheme == 'loso'
        ]
    )
    metrics = {
        f'online {scheme} accuracy': (
            f'{100 * v["pooled"]:.1f} % (pooled over held-out rows, {label})'
        )
        for (_, _, scheme), v in table.items()
    }
    for study in decoding:
        if study.choice == spec.name and study.weight in (None, DECODER_WEIGHT):
            t = study.totals
            metrics[f'online loso, every frame, {study.decoding}'] = (
                f'frame accuracy {t["frame_accuracy"]:.1f} %, edit score {t["edit_score"]:.1f}, '
                f'F1@10/25/50 {t["f1@10"]:.1f}/{t["f1@25"]:.1f}/{t["f1@50"]:.1f} ({label})'
            )
    if nested is not None:
        decoded, raw = nested.pooled(), nested.pooled('raw')
        metrics['online nested loso, every frame'] = (
            f'frame accuracy {decoded.accuracy:.1f} % (classifier alone {raw.accuracy:.1f} %), '
            f'edit score {decoded.edit:.1f}; every setting chosen inside the training subjects '
            f'({label})'
        )
        metrics['setting'] = f'{chosen.name} (leave-one-subject-out on its training subjects)'
    if segments is not None:
        metrics.update(segment_metrics(segments, label))
    task = learn_task_model(
        trials, len(SURGEMES), weight, blend=blend, duration_scale=duration_scale
    )
    provenance = {
        'data_source': (
            f'{args.data} ({label}; {len(trials)} trials'
            + (f'; subjects {", ".join(sorted(holdout))} held out' if holdout else '')
            + f') {args.data_note}'
        ).strip(),
        'data_fingerprint': fingerprint(trials),
        'training_rows': f'{len(online)} online rows (every {args.stride}. reference-arm sample), '
        f'seed {args.seed}',
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'command': _command(),
    }
    write_model(
        args.model,
        model,
        classifier,
        'online',
        spec,
        REFERENCE_ARM,
        task,
        input_envelope(trials, spec),
        metrics,
        provenance,
        online.features,
        measure_memory=True,
        gate_thresholds=gate,
        outcome_model=outcome,
    )
    graph = graph_path(args.model)
    return (
        f'`{args.model}` (trained on all {len(online)} online rows; ONNX graph `{graph.name}`, '
        f'{graph.stat().st_size / 1e6:.1f} MB), card `{args.model.with_suffix(".md")}`'
    )


def _command() -> str:
    return 'train ' + shlex.join(sys.argv[1:])


def main(argv=None) -> int:
    """Entry point of the ``train`` executable."""
    try:
        report = run(parse_args(argv))
    except DeskError as exc:
        print(f'train: {exc}', file=sys.stderr)
        return NOT_DONE
    print(f'report: {report}')
    print(report.read_text(encoding='utf-8'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
