# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros train``: the study's experiments, a report, and the online model.

With no ``--data`` it runs on synthetic YuMi-like recordings it writes
itself (the embedded default); point ``--data`` at ``../shared/desk/yumi``
for the real files, or at a folder of a lab's own bags (one sub-folder per
operator, annotations as ``<bag>.csv`` beside each bag or written into it by
``annotate``), their topics mapped by ``--robot`` or ``--topic``.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field, replace
import datetime
import os
from pathlib import Path
import platform
import shlex
import sys
import time
from typing import Callable, Literal, Optional, get_args

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.decoder import held_out_task_models, learn_task_model
from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.model import graph_path, lagged_graph_path
from desk_ros.core.trial import REFERENCE_ARM, Trial, classes_of
from desk_ros.errors import NOT_DONE, DeskError
from desk_ros.io import synthetic
from desk_ros.io.sources import Recordings, input_mapping, load_data, read_vocabulary
from desk_ros.io.synthetic import is_synthetic
from desk_ros.mapping_options import add_mapping_options
from desk_ros.progress import Progress, progress_callback
from desk_ros.study.classifiers import (
    CLASSIFIERS,
    MAX_TRAIN_ROWS,
    SERIES_CLASSIFIERS,
    STUDY_CLASSIFIERS,
    make_estimator,
    single_threaded,
    takes_series,
)
from desk_ros.study.confirmed_selection import (
    CONFIRMED_LAGS,
    ConfirmedStudy,
    confirmed_study,
    study_steps,
)
from desk_ros.study.dataset import PROTOCOLS, Dataset, build, fingerprint
from desk_ros.study.experiments import (
    FoldResult,
    leave_one_subject_out,
    random_splits,
    summarise,
    transfer_sweep,
)
from desk_ros.study.model_export import input_envelope, write_model
from desk_ros.study.online_study import StudyResult, default_choices, run_study
from desk_ros.study.report import ReportContext, write_report
from desk_ros.study.segment_study import (
    SegmentStudy,
    fitted_outcome_model,
    model_gate,
    outcome_rows,
    run_segment_study,
    segment_metrics,
)
from desk_ros.study.selection import (
    BACKENDS,
    Backend,
    Grid,
    NestedResult,
    model_setting,
    nested_loso,
)
from desk_ros.study.sequence_selection import (
    SequenceCandidate,
    SequenceGrid,
    SequenceNested,
    nested_sequence,
)

TRANSFER_RATIOS = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0)
# the sweep moves by several points from one real-trial split to another
TRANSFER_SPLITS = (0, 1, 2)
TrainProtocol = Literal[
    'sequence',
    'sequence-nested',
    'frame',
    'online',
    'decoding',
    'nested',
    'confirmed',
    'segments',
    'transfer',
]
PROTOCOL_CHOICES: tuple[TrainProtocol, ...] = get_args(TrainProtocol)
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
# What sequence-wise nested selection chooses among (fixed before its first run on real data):
# the study's raw rows, with the segment's duration, or FFT coefficients with it; extra trees,
# MiniRocket, and the mean of the two
SEQUENCE_GRID = SequenceGrid(
    features={
        'raw': DEFAULT_SEQUENCE,
        'raw + duration': {**DEFAULT_SEQUENCE, 'include_duration': True},
        'rfft_phase 8 + duration': {
            'variant': 'rfft_phase',
            'coefficients': 8,
            'include_duration': True,
        },
    },
    candidates=(
        SequenceCandidate('raw', ('extra_trees',)),
        SequenceCandidate('raw + duration', ('extra_trees',)),
        SequenceCandidate('rfft_phase 8 + duration', ('extra_trees',)),
        SequenceCandidate('raw', ('minirocket',)),
        SequenceCandidate('raw', ('extra_trees', 'minirocket')),
    ),
)
# What nested selection chooses among (the report's "Nested selection"): the shipped windows and
# two neighbours, the decoder's exponent, expected durations and blend, with extra trees;
# LightGBM and its mean with extra trees are compared under the same procedure but not deployed:
# the mean would take the node past its footprint budget (README, Nested selection). MiniRocket
# (--nested-families ... minirocket) classifies the raw 8 s window (40 frames: the context the
# FFT choices carry as their 8 s window); its graph is over the per-frame budget, so it is
# compared, not deployed. Every candidate is scored after 3 s of history (the shipped main
# window), a longer window's start held as the extra windows' is.
NESTED_GRID = Grid(
    features={
        '3 s + 8 s + 0.5 s': DEFAULT_ONLINE,
        '3 s + 8 s': {**DEFAULT_ONLINE, 'extra_windows': ((8.0, 4),)},
        '1.5 s + 8 s + 0.5 s': {**DEFAULT_ONLINE, 'window_seconds': 1.5},
        'raw 8 s': {'variant': 'raw', 'window_seconds': 8.0},
    },
    families=('extra_trees', 'lightgbm'),
    blends=(0.0, 0.25, 0.5, 0.75, 1.0),
    duration_scales=(0.5, 0.7, 1.0),
    deployable=('extra_trees',),
    lead=DEFAULT_ONLINE['window_seconds'],
)


@dataclass(frozen=True)
class TrainConfig:
    """What one training run does: the ``train`` command line's options as data."""

    data: Optional[Path] = None  # None: write synthetic YuMi recordings under out
    robot: Optional[str] = None
    topics: tuple[tuple[str, str], ...] = ()  # (input, topic) of bags, beside --robot's
    gripper_range: Optional[tuple[float, float]] = None  # of bags: closed, open
    vocabulary: Optional[Path] = None  # a label[,name] file: the classes in model order
    sim: Optional[Path] = None
    out: Path = Path('reports/train')
    model: Optional[Path] = None
    model_classifier: str = 'extra_trees'
    model_holdout: tuple[str, ...] = ()
    classifiers: tuple[str, ...] = STUDY_CLASSIFIERS
    protocols: tuple[TrainProtocol, ...] = PROTOCOL_CHOICES
    nested_families: tuple[str, ...] = NESTED_GRID.families
    confirmed_lags: tuple[float, ...] = CONFIRMED_LAGS
    jobs: int = -1
    backend: Backend = 'loky'
    repeats: int = 5
    stride: int = 4
    window: float = DEFAULT_ONLINE['window_seconds']
    extra_windows: tuple[tuple[float, int], ...] = DEFAULT_ONLINE['extra_windows']
    seed: int = 0
    data_note: str = ''
    synthetic_subjects: int = 4
    synthetic_trials: int = 3
    command: str = ''  # the command line that asked for the run ('' when called from Python)

    def provenance(self) -> str:
        """Return how the run was asked for, for the report and the model card."""
        return self.command or f'desk_ros.train.train({self!r})'

    @property
    def nested_grid(self) -> Grid:
        """Return the grid nested selection runs: NESTED_GRID with this run's families."""
        return replace(NESTED_GRID, families=self.nested_families)


@dataclass
class Experiments:
    """What the stages of a run found, each stage filling its part."""

    folds: list[FoldResult] = field(default_factory=list)
    decoding: list[StudyResult] = field(default_factory=list)
    nested: Optional[NestedResult] = None
    confirmed: Optional[ConfirmedStudy] = None
    segments: Optional[SegmentStudy] = None
    sequence_nested: Optional[SequenceNested] = None


@dataclass
class TrainResult:
    """What a training run produced."""

    report: Path
    model: Optional[Path]
    config: TrainConfig  # as run: the data folder resolved, the protocols that could run
    experiments: Experiments


DEFAULTS = TrainConfig()


def parse_args(argv: Optional[list[str]] = None) -> TrainConfig:
    """Return the run the ``train`` command line ``argv`` asks for."""
    parser = argparse.ArgumentParser(prog='train', description=__doc__.splitlines()[0])
    parser.add_argument(
        '--data',
        type=Path,
        help='DESK folder of one robot, or a folder of bags (default: write synthetic YuMi data)',
    )
    parser.add_argument(
        '--robot',
        help='DESK files: their robot (default: detected from the file names); bags: the row '
        'of the robot table that maps their topics (desk, dvrk; default desk)',
    )
    add_mapping_options(parser, robot_help=None, default="bags: the robot table's row")
    parser.add_argument(
        '--vocabulary',
        type=Path,
        help='bags: a file of label[,human name] lines, the classes in model order (labels '
        'outside it are refused; default: the labels the annotations use)',
    )
    parser.add_argument(
        '--sim',
        type=Path,
        help='simulated-domain folder (DESK files or bags) for the transfer sweep '
        '(default: synthetic recordings of the same robot)',
    )
    parser.add_argument('--out', type=Path, default=DEFAULTS.out, help='report folder')
    parser.add_argument(
        '--model',
        type=Path,
        help='where to write the online model: its manifest (.json), with the ONNX graph '
        'and the model card beside it',
    )
    parser.add_argument(
        '--model-classifier',
        default=DEFAULTS.model_classifier,
        choices=[c for c in CLASSIFIERS if c not in SERIES_CLASSIFIERS],
        help="the model's classifier when the nested protocol does not run (it chooses otherwise)",
    )
    parser.add_argument(
        '--model-holdout',
        nargs='+',
        default=list(DEFAULTS.model_holdout),
        metavar='SUBJECT',
        help='subjects left out of the written model (to replay them as unseen operators)',
    )
    parser.add_argument(
        '--classifiers',
        nargs='+',
        default=list(DEFAULTS.classifiers),
        choices=CLASSIFIERS,
        help=f'classifiers scored side by side ({", ".join(SERIES_CLASSIFIERS)}: sequence-wise '
        'only; online in nested selection, see --nested-families)',
    )
    parser.add_argument(
        '--protocols',
        nargs='+',
        default=list(DEFAULTS.protocols),
        choices=PROTOCOL_CHOICES,
        help='sequence-nested = sequence-wise candidates chosen inside the training subjects; '
        'decoding = the online feature / task-decoding study (leave-one-subject-out); '
        'nested = settings chosen inside the training subjects, scored on the held-out one; '
        'confirmed = labels confirmed --confirmed-lags seconds back, chosen and scored on the '
        "nested run's folds (a model confirms 1 s back); "
        'segments = segment events, confidence gate and failure prediction on its outer folds',
    )
    parser.add_argument(
        '--nested-families',
        nargs='+',
        default=list(DEFAULTS.nested_families),
        choices=CLASSIFIERS,
        help='classifier families nested selection scores side by side (and the mean of each '
        f'two); a model is written with {", ".join(NESTED_GRID.deployable)} only',
    )
    parser.add_argument(
        '--confirmed-lags',
        nargs='+',
        type=float,
        default=list(DEFAULTS.confirmed_lags),
        help="lags, s, of the confirmed protocol's accuracy-latency table (0, the causal labels, "
        f'is always beside them; a model confirms {DEFAULT_LAG_S:g} s back)',
    )
    parser.add_argument(
        '--jobs',
        type=int,
        default=DEFAULTS.jobs,
        help='parallel jobs of the nested grid (joblib n_jobs; -1: every core)',
    )
    parser.add_argument(
        '--backend',
        default=DEFAULTS.backend,
        choices=BACKENDS,
        help='joblib backend of the nested grid: loky (processes, the default), threading, '
        'multiprocessing, or one registered for a cluster (dask, ray)',
    )
    parser.add_argument(
        '--repeats', type=int, default=DEFAULTS.repeats, help='random 80/20 splits per classifier'
    )
    parser.add_argument(
        '--stride',
        type=int,
        default=DEFAULTS.stride,
        help='use every n-th frame for frame-level rows',
    )
    parser.add_argument(
        '--window',
        type=float,
        default=DEFAULTS.window,
        help="online window length in seconds (the model's when nested does not run)",
    )
    parser.add_argument(
        '--extra-windows',
        type=extra_windows,
        default=DEFAULTS.extra_windows,
        help='online windows beside the main one, as SECONDS:COEFFICIENTS,... (none: ""; '
        "the model's when nested does not run)",
    )
    parser.add_argument(
        '--seed',
        type=int,
        default=DEFAULTS.seed,
        help='of the synthetic recordings and of every fit but the random splits (their seeds '
        'are 0..repeats-1): another seed says how far chance moves the figures',
    )
    parser.add_argument(
        '--data-note',
        default=DEFAULTS.data_note,
        help='provenance of --data, written into the model card',
    )
    parser.add_argument('--synthetic-subjects', type=int, default=DEFAULTS.synthetic_subjects)
    parser.add_argument('--synthetic-trials', type=int, default=DEFAULTS.synthetic_trials)
    args = parser.parse_args(argv)
    if args.model is not None and args.model.suffix != '.json':
        parser.error(f'--model {args.model}: a model is written as its manifest, a .json file')
    options = {
        name: tuple(value) if isinstance(value, list) else value
        for name, value in vars(args).items()
    }
    if args.topics and args.data is None:
        parser.error('--topic maps the topics of bags given with --data')
    command = 'train ' + shlex.join(sys.argv[1:] if argv is None else argv)
    return TrainConfig(**options, command=command)


def extra_windows(text: str) -> tuple[tuple[float, int], ...]:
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


Tick = Callable[[str], None]


@dataclass(frozen=True)
class Stage:
    """One experiment of a run: its name, its progress steps and what runs it."""

    name: str
    steps: int
    run: Callable[[Tick, Experiments], None]


def train(config: TrainConfig) -> TrainResult:
    """Run the experiments ``config`` asks for, write their report (and the model); return them."""
    started = time.monotonic()
    data = config.data or synthetic_folder(
        config.out / 'data' / 'yumi',
        'yumi',
        config.synthetic_subjects,
        config.synthetic_trials,
        config.seed,
    )
    loaded = read_data(config, data)
    for note in loaded.skipped:
        print(f'train: skipped {note}', file=sys.stderr)
    trials = [t for t in loaded.trials if t.segments]
    if not trials:
        raise DeskError(f'{data}: no annotated trials')
    protocols, limits = runnable_protocols(config.protocols, trials)
    series = [c for c in config.classifiers if takes_series(c)]
    elsewhere = [p for p in ('frame', 'online') if p in protocols]
    if series and elsewhere:
        note = (
            f'{", ".join(series)} scored sequence-wise only, not '
            f'{" or ".join(elsewhere)} (it classifies raw series, not FFT coefficients; '
            'nested selection scores it online with --nested-families)'
        )
        limits = f'{limits}; {note}' if limits else note
    if limits:
        print(f'train: {limits}', file=sys.stderr)
    config = replace(config, data=data, protocols=tuple(protocols))
    label = 'SYNTHETIC data' if is_synthetic(data) else 'real data'
    specs = feature_specs(config, domain_calibration(trials))
    sim_folder = None
    if 'transfer' in config.protocols:
        sim_folder = config.sim or synthetic_folder(
            config.out / 'data' / f'{loaded.robot}_simulated',
            loaded.robot,
            config.synthetic_subjects,
            config.synthetic_trials,
            config.seed + 1,
        )
    rows = {
        p: build(trials, p, specs[p], config.stride) for p in PROTOCOLS if p in config.protocols
    }
    sim_trials = None
    if sim_folder is not None:
        sim = read_data(config, sim_folder, loaded.robot if loaded.inputs is None else None)
        if sim.vocabulary.classes != loaded.vocabulary.classes:
            raise DeskError(
                f'{sim_folder}: annotated with {", ".join(sim.vocabulary.classes)}, the real '
                f'domain with {", ".join(loaded.vocabulary.classes)}'
            )
        sim_trials = [t for t in sim.trials if t.segments]
    stages = plan(config, trials, rows, specs, sim_trials)
    progress = Progress(sum(stage.steps for stage in stages), 'experiments')
    found = Experiments()
    for stage in stages:
        stage.run(lambda what: progress.step(what, stage=stage.name), found)
    model_text = ''
    if config.model is not None:
        model_text = _write_model(
            config, trials, rows.get('online'), specs['online'], found, label, loaded
        )
    context = ReportContext(
        label=label,
        data=str(data),
        robot=loaded.robot,
        classes=loaded.vocabulary.classes,
        trials=len(trials),
        segments=sum(len(t.segments) for t in trials),
        fingerprint=fingerprint(trials),
        command=config.provenance(),
        seconds=time.monotonic() - started,
        machine=f'{platform.machine()}, {platform.python_version()}, {os.cpu_count()} cores',
        load_report=loaded.report.summary() + (f'\n\n{limits}' if limits else ''),
        specs={k: v.to_dict() for k, v in specs.items()},
        notes=f'Frame-level rows use every {config.stride}. reference-arm ({REFERENCE_ARM}) '
        f'sample; SVM trains on at most {MAX_TRAIN_ROWS["svm"]} random rows.',
        transfer_title=f'sim-to-real, {label}',
        transfer_note=(
            _transfer_note(config, sim_folder, sim_trials, label) if sim_trials is not None else ''
        ),
        model=model_text,
        decoding=found.decoding,
        decoder_weight=DECODER_WEIGHT,
        nested=found.nested,
        nested_grid=config.nested_grid,
        segment_study=found.segments,
        sequence_nested=found.sequence_nested,
        confirmed=found.confirmed,
    )
    return TrainResult(write_report(config.out, found.folds, context), config.model, config, found)


def read_data(config: TrainConfig, folder: Path, robot: Optional[str] = None) -> Recordings:
    """Read the DESK files or bags at ``folder`` as ``config`` maps them."""
    bags_options = config.topics or config.gripper_range or config.vocabulary
    robot = robot or config.robot
    mapping = (
        input_mapping(robot, dict(config.topics), config.gripper_range) if bags_options else None
    )
    vocabulary = read_vocabulary(config.vocabulary) if config.vocabulary else None
    return load_data(
        folder, robot, mapping, vocabulary, progress=progress_callback(f'reading {folder}')
    )


def feature_specs(
    config: TrainConfig, calibration: dict[str, tuple[float, ...]]
) -> dict[str, FeatureSpec]:
    """Features of the sequence, frame and online rows (the online windows from ``config``)."""
    online = {
        **DEFAULT_ONLINE,
        'window_seconds': config.window,
        'extra_windows': config.extra_windows,
    }
    return {
        'sequence': FeatureSpec(**DEFAULT_SEQUENCE, **calibration),
        'frame': FeatureSpec('raw', frames=1, **calibration),
        'online': FeatureSpec(**online, **calibration),
    }


def plan(
    config: TrainConfig,
    trials: list[Trial],
    rows: dict[str, Dataset],
    specs: dict[str, FeatureSpec],
    sim_trials: Optional[list[Trial]],
) -> list[Stage]:
    """Return the stages of a run, in order; the progress total is the sum of their steps."""
    protocols = config.protocols
    subjects = sorted({t.subject for t in trials})
    # leave-one-subject-out folds, none with one subject
    subjects = subjects if len(subjects) > 1 else []
    task_models = (
        held_out_task_models(trials, len(classes_of(trials)), DECODER_WEIGHT)
        if 'sequence' in protocols and subjects
        else None
    )
    stages = []
    for protocol in rows:
        for clf in config.classifiers:
            if takes_series(clf) and protocol != 'sequence':
                continue
            name = f'{protocol} {clf}'
            if protocol != 'online':
                stages.append(
                    fold_stage(
                        name,
                        config.repeats,
                        random_splits,
                        rows[protocol],
                        protocol,
                        clf,
                        config.repeats,
                    )
                )
            if subjects:
                stages.append(
                    fold_stage(
                        name,
                        len(subjects),
                        leave_one_subject_out,
                        rows[protocol],
                        protocol,
                        clf,
                        task_models=task_models if protocol == 'sequence' else None,
                        seed=config.seed,
                    )
                )
    if 'sequence-nested' in protocols:

        def sequence_nested(tick: Tick, found: Experiments) -> None:
            found.sequence_nested = nested_sequence(trials, SEQUENCE_GRID, config.seed, tick)

        stages.append(Stage('sequence nested', SEQUENCE_GRID.steps(subjects), sequence_nested))
    if 'decoding' in protocols:
        choices = default_choices(specs['online'])

        def decoding(tick: Tick, found: Experiments) -> None:
            found.decoding = run_study(
                trials,
                choices,
                config.model_classifier,
                config.stride,
                STUDY_WEIGHTS,
                config.seed,
                tick=tick,
            )

        stages.append(Stage('decoding', len(choices) * len(subjects), decoding))
    if 'nested' in protocols:

        def nested(tick: Tick, found: Experiments) -> None:
            found.nested = nested_loso(
                trials,
                config.nested_grid,
                config.stride,
                config.seed,
                config.jobs,
                config.backend,
                tick,
            )

        stages.append(Stage('nested', config.nested_grid.steps(subjects), nested))
    if 'confirmed' in protocols:

        def confirmed(tick: Tick, found: Experiments) -> None:
            done = 0

            def counted(what: str) -> None:
                nonlocal done
                done += 1
                tick(what)

            base, held_out = None, frozenset(config.model_holdout)
            if model_lag is not None:
                base = model_setting(found.nested, config.nested_grid, subjects, held_out)
            found.confirmed = confirmed_study(
                trials,
                found.nested,
                config.nested_grid,
                config.confirmed_lags,
                stride=config.stride,
                seed=config.seed,
                n_jobs=config.jobs,
                model_base=base,
                model_held_out=held_out,
                model_lag=model_lag,
                tick=counted,
            )
            for _ in range(steps - done):  # the fits outer folds shared ran once
                tick('')

        # a written model confirms DEFAULT_LAG_S back, chosen here (one subject held out at most)
        writes = config.model is not None and len(config.model_holdout) <= 1
        model_lag = DEFAULT_LAG_S if writes else None
        steps = study_steps(len(subjects), config.confirmed_lags, model_lag)
        stages.append(Stage('confirmed', steps, confirmed))
    if 'segments' in protocols:

        def segments(tick: Tick, found: Experiments) -> None:
            found.segments = run_segment_study(trials, found.nested, tick=tick)

        stages.append(Stage('', len(subjects), segments))
    if sim_trials is not None:
        for protocol, clf, calibrations in transfer_sweeps(config):
            stages.append(
                fold_stage(
                    f'transfer {protocol} {clf}',
                    len(calibrations) * len(TRANSFER_RATIOS) * len(TRANSFER_SPLITS),
                    transfer_sweep,
                    sim_trials,
                    trials,
                    protocol,
                    clf,
                    specs[protocol],
                    TRANSFER_RATIOS,
                    TRANSFER_SPLITS,
                    calibrations,
                    config.stride if protocol == 'online' else 1,
                )
            )
    return stages


def fold_stage(
    name: str, steps: int, experiment: Callable[..., list[FoldResult]], *args, **kwargs
) -> Stage:
    """Return a stage of ``experiment(*args, **kwargs)``, which ticks ``steps`` times."""

    def run(tick: Tick, found: Experiments) -> None:
        found.folds.extend(experiment(*args, tick=lambda: tick(''), **kwargs))

    return Stage(name, steps, run)


def runnable_protocols(
    protocols: tuple[TrainProtocol, ...], trials: list[Trial]
) -> tuple[list[TrainProtocol], str]:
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
        dropped['sequence-nested'] = dropped['nested']
    if 'nested' in dropped or 'nested' not in protocols:
        dropped['segments'] = 'the nested protocol in the same run (it scores its outer folds)'
        dropped['confirmed'] = dropped['segments']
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


def transfer_sweeps(config: TrainConfig) -> list[tuple[str, str, tuple[str, ...]]]:
    """List (protocol, classifier, calibrations) of each sim-to-real sweep.

    Every classifier sequence-wise with per-domain calibration; the model's classifier with both
    calibrations, sequence-wise and online.
    """
    both = ('per-domain', 'shared')
    sweeps = [
        ('sequence', clf, both if clf == config.model_classifier else both[:1])
        for clf in config.classifiers
    ]
    if config.model_classifier not in config.classifiers:
        sweeps.append(('sequence', config.model_classifier, both))
    if 'online' in config.protocols:
        sweeps.append(('online', config.model_classifier, both))
    return sweeps


def _write_model(
    config: TrainConfig,
    trials: list[Trial],
    online: Optional[Dataset],
    spec: FeatureSpec,
    found: Experiments,
    label: str,
    data: Recordings,
) -> str:
    """Write the online model; with a nested run, in the setting chosen on its subjects.

    With the segment study, the model also carries the confidence gate (chosen by
    leave-one-subject-out among its training subjects) and the outcome model (trained on their
    annotated attempts).
    """
    holdout = set(config.model_holdout)
    nested, segments = found.nested, found.segments
    unknown = holdout - {t.subject for t in trials}
    if unknown:
        raise DeskError(
            f'--model-holdout: no trials of {", ".join(sorted(unknown))} in {config.data}'
        )
    classifier, families = config.model_classifier, (config.model_classifier,)
    weight, blend, duration_scale = DECODER_WEIGHT, 1.0, 1.0
    if nested is not None:
        subjects = sorted({t.subject for t in trials})
        try:
            chosen = model_setting(nested, config.nested_grid, subjects, frozenset(holdout))
        except ValueError as exc:
            raise DeskError(f'--model-holdout: {exc}') from None
        classifier, families = chosen.family, tuple(m.family for m in chosen.members)
        weight, blend, duration_scale = chosen.weight, chosen.blend, chosen.duration_scale
        spec = replace(spec, **NESTED_GRID.features[chosen.features])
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
        online = build(trials, 'online', spec, config.stride)
    model = single_threaded(
        make_estimator(families, config.seed).fit(online.features, online.labels)
    )
    confirmed = found.confirmed.model_setting if found.confirmed is not None else None
    lagged = None
    if confirmed is not None and confirmed.source == 'lagged':
        rows = build(trials, 'online', spec, config.stride, lag=confirmed.lag_s)
        lagged = single_threaded(
            make_estimator(families, config.seed, lagged=True).fit(rows.features, rows.labels)
        )
    table = summarise(
        [
            r
            for r in found.folds
            if r.protocol == 'online' and r.classifier == classifier and r.scheme == 'loso'
        ]
    )
    metrics = {
        f'online {scheme} accuracy': (
            f'{100 * v["pooled"]:.1f} % (pooled over held-out rows, {label})'
        )
        for (_, _, scheme), v in table.items()
    }
    for study in found.decoding:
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
    if confirmed is not None:
        decoded = found.confirmed.pooled(confirmed.lag_s)
        metrics[f'confirmed labels {confirmed.lag_s:g} s back, nested loso'] = (
            f'frame accuracy {decoded.accuracy:.1f} %, edit score {decoded.edit:.1f}, '
            f'F1@50 {decoded.f1:.1f}, end-event delay {decoded.delay:.2f} s (median; {label})'
        )
        metrics['confirmed setting'] = (
            f'{confirmed.describe()} (leave-one-subject-out on its training subjects)'
        )
    if segments is not None:
        metrics.update(segment_metrics(segments, label))
    task = learn_task_model(
        trials, len(classes_of(trials)), weight, blend=blend, duration_scale=duration_scale
    )
    provenance = {
        'data_source': (
            f'{config.data} ({label}; {len(trials)} trials'
            + (f'; subjects {", ".join(sorted(holdout))} held out' if holdout else '')
            + f') {config.data_note}'
        ).strip(),
        'data_fingerprint': fingerprint(trials),
        'training_rows': f'{len(online)} online rows '
        f'(every {config.stride}. reference-arm sample), seed {config.seed}',
        'created': datetime.datetime.now(datetime.timezone.utc).isoformat(timespec='seconds'),
        'command': config.provenance(),
    }
    write_model(
        config.model,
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
        classes=data.vocabulary.classes,
        class_names=dict(data.vocabulary.names),
        inputs=data.inputs,
        measure_memory=True,
        gate_thresholds=gate,
        outcome_model=outcome,
        confirmed=confirmed,
        lagged=lagged,
    )
    graph = graph_path(config.model)
    lagged_text = ''
    if lagged is not None:
        lagged_graph = lagged_graph_path(config.model)
        lagged_text = (
            f'; lagged classifier `{lagged_graph.name}`, '
            f'{lagged_graph.stat().st_size / 1e6:.1f} MB'
        )
    return (
        f'`{config.model}` (trained on all {len(online)} online rows; ONNX graph `{graph.name}`, '
        f'{graph.stat().st_size / 1e6:.1f} MB{lagged_text}), '
        f'card `{config.model.with_suffix(".md")}`'
    )


def _transfer_note(
    config: TrainConfig, sim_folder: Path, sim_trials: list[Trial], label: str
) -> str:
    """Return the report's paragraph on the sim-to-real sweep: what trained, what was tested."""
    return (
        'Sequence-wise for every classifier'
        + (
            f', online frame-wise for {config.model_classifier}'
            if 'online' in config.protocols
            else ''
        )
        + f'. Simulated domain: `{sim_folder}` '
        f'({"SYNTHETIC" if is_synthetic(sim_folder) else "as given"}, {len(sim_trials)} '
        f'trials, {sum(len(t.segments) for t in sim_trials)} segments). Real domain: '
        f'`{config.data}` ({label}). For each of {len(TRANSFER_SPLITS)} seeds, 30 % of the real '
        'trials are held out, by trial; the column is the share of the remaining real trials '
        'added to the simulated ones; cells are the mean ± standard deviation over the '
        "splits. `transfer`: each domain's features use their own calibration (angle centres, "
        "position centre and scale: unsupervised statistics of that domain's kinematics; the "
        "real domain's from the training pool, never the test trials); `transfer, shared "
        "calibration`: the simulated trials use the real domain's, for comparison."
    )


def main(argv: Optional[list[str]] = None) -> int:
    """Entry point of the ``train`` executable."""
    try:
        report = train(parse_args(argv)).report
    except DeskError as exc:
        print(f'train: {exc}', file=sys.stderr)
        return NOT_DONE
    print(f'report: {report}')
    print(report.read_text(encoding='utf-8'))
    return 0


if __name__ == '__main__':
    sys.exit(main())
