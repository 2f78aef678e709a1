# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ``train`` command line's options, parsed into a :class:`~desk_ros.study.config.TrainConfig`.

Shared by ``train`` and by ``pipeline``'s ``--train-args`` (a command does not import another).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shlex
import sys
from typing import Optional

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.io.engine import BACKENDS
from desk_ros.mapping_options import add_mapping_options
from desk_ros.study.config import MIRROR_CHOICES, PROTOCOL_CHOICES, TrainConfig
from desk_ros.study.folds import FOLD_CHOICES
from desk_ros.study.names import CLASSIFIERS, DEPLOYABLE_FAMILIES, SERIES_CLASSIFIERS

DESCRIPTION = (
    "``ros2 run desk_ros train``: the study's experiments, a report, and the online model."
)
DEFAULTS = TrainConfig()


def parse_args(argv: Optional[list[str]] = None) -> TrainConfig:
    """Return the run the ``train`` command line ``argv`` asks for."""
    parser = argparse.ArgumentParser(prog='train', description=DESCRIPTION)
    _data_options(parser)
    _outputs_options(parser)
    _experiments_options(parser)
    _fits_options(parser)
    _provenance_options(parser)
    args = parser.parse_args(argv)
    if args.model is not None and args.model.suffix != '.json':
        parser.error(f'--model {args.model}: a model is written as its manifest, a .json file')
    if args.topics and args.data is None:
        parser.error('--topic maps the topics of bags given with --data')
    return TrainConfig(
        data=args.data,
        robot=args.robot,
        topics=tuple(args.topics),
        gripper_range=None if args.gripper_range is None else tuple(args.gripper_range),
        vocabulary=args.vocabulary,
        sim=args.sim,
        out=args.out,
        model=args.model,
        model_classifier=args.model_classifier,
        model_holdout=tuple(args.model_holdout),
        folds=args.folds,
        mirror=args.mirror,
        classifiers=tuple(args.classifiers),
        protocols=tuple(args.protocols),
        nested_families=tuple(args.nested_families),
        confirmed_lags=tuple(args.confirmed_lags),
        jobs=args.jobs,
        backend=args.backend,
        repeats=args.repeats,
        stride=args.stride,
        window=args.window,
        extra_windows=tuple(args.extra_windows),
        seed=args.seed,
        data_note=args.data_note,
        synthetic_subjects=args.synthetic_subjects,
        synthetic_trials=args.synthetic_trials,
        command='train ' + shlex.join(sys.argv[1:] if argv is None else argv),
    )


def _data_options(parser: argparse.ArgumentParser) -> None:
    """Add what to read: DESK files or bags, their mapping and vocabulary, the simulated domain."""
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
        '--source',
        '--sim',
        dest='sim',
        type=Path,
        help="the transfer sweep's source domain: DESK files of any robot, or bags (default: "
        "synthetic recordings of the robot's simulator, taurus_sim for taurus, else of the robot)",
    )


def _outputs_options(parser: argparse.ArgumentParser) -> None:
    """Add where the report and the model go (and the model's classifier without nested)."""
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


def _experiments_options(parser: argparse.ArgumentParser) -> None:
    """Add which classifiers and protocols run, what nested and confirmed choose among."""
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
        'segments = segment events, confidence gate and failure prediction on its outer folds; '
        'alignment (not run unless named) = training labels aligned to the gripper against as '
        'annotated, leave-one-subject-out, each scored as annotated and aligned',
    )
    parser.add_argument(
        '--folds',
        default=DEFAULTS.folds,
        choices=FOLD_CHOICES,
        help='what a held-out fold is: subject (an operator), trial (leave-one-trial-out), or '
        'auto: trial when the data has one operator, else subject',
    )
    parser.add_argument(
        '--mirror',
        default=DEFAULTS.mirror,
        choices=MIRROR_CHOICES,
        help="train nested selection's fits and the model also on mirrored copies of the "
        'training trials (the peg passed the other way: arms swapped, y reflected): off, on, or '
        'choose (the inner folds choose, beside the trials as recorded)',
    )
    parser.add_argument(
        '--nested-families',
        nargs='+',
        default=list(DEFAULTS.nested_families),
        choices=CLASSIFIERS,
        help='classifier families nested selection scores side by side (and the mean of each '
        f'two); a model is written with {", ".join(DEPLOYABLE_FAMILIES)} only',
    )
    parser.add_argument(
        '--confirmed-lags',
        nargs='+',
        type=float,
        default=list(DEFAULTS.confirmed_lags),
        help="lags, s, of the confirmed protocol's accuracy-latency table (0, the causal labels, "
        f'is always beside them; a model confirms {DEFAULT_LAG_S:g} s back)',
    )


def _fits_options(parser: argparse.ArgumentParser) -> None:
    """Add how the fits run: parallel jobs, splits, frame stride, windows and seed."""
    parser.add_argument(
        '--jobs',
        type=int,
        default=DEFAULTS.jobs,
        help='parallel jobs of the run (joblib n_jobs; -1: every core): reading the bags, the '
        "rows, every study's folds and fits, each job on one thread (docs/cluster.md)",
    )
    parser.add_argument(
        '--backend',
        default=DEFAULTS.backend,
        choices=BACKENDS,
        help='joblib backend of the parallel jobs: loky (processes, the default), threading, '
        'multiprocessing, or dask (the scheduler DASK_SCHEDULER_ADDRESS names, else a local '
        'cluster; docs/cluster.md)',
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


def _provenance_options(parser: argparse.ArgumentParser) -> None:
    """Add the data's provenance for the model card, and the synthetic default's size."""
    parser.add_argument(
        '--data-note',
        default=DEFAULTS.data_note,
        help='provenance of --data, written into the model card',
    )
    parser.add_argument('--synthetic-subjects', type=int, default=DEFAULTS.synthetic_subjects)
    parser.add_argument('--synthetic-trials', type=int, default=DEFAULTS.synthetic_trials)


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
