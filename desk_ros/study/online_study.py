# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Online recognition on unseen operators: feature choices and task decoding, by subject.

For each held-out subject a classifier is trained on the other subjects'
online rows and a :class:`~desk_ros.core.decoder.TaskModel` on their
annotations; every reference-arm frame of the held-out trials is then
classified in order, exactly as the recognizer would (causal windows,
causal decoding), and scored per trial: frame accuracy, segmental edit
score and F1@{10,25,50}, raw and decoded.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import partial
from typing import Callable, Mapping, Optional

import numpy as np

from desk_ros.core.decoder import TaskModel, decode
from desk_ros.core.features import FeatureSpec, causal_features
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.scoring import FrameScores, score
from desk_ros.core.trial import Trial, classes_of
from desk_ros.io.engine import in_order
from desk_ros.study.classifiers import fit
from desk_ros.study.config import FitSettings
from desk_ros.study.dataset import build, trigger_times

__all__ = [
    'METRICS',
    'STUDY_WINDOWS',
    'StudyResult',
    'default_choices',
    'run_study',
    'study_table',
]

# 1 s measured below both (report of 2026-12-14); dropped to keep the run under 5 min
STUDY_WINDOWS = (1.5, 3.0)
METRICS = ('frame_accuracy', 'edit_score', 'f1@10', 'f1@25', 'f1@50')


@dataclass
class StudyResult:
    """Pooled figures of one (features, classifier, decoding) choice over all held-out subjects."""

    choice: str
    weight: Optional[float]  # the decoder's exponent; None: the classifier's own labels
    per_subject: dict[str, dict[str, float]] = field(default_factory=dict)  # subject -> metrics
    totals: dict[str, float] = field(default_factory=dict)  # metric -> over all held-out trials

    @property
    def decoding(self) -> str:
        """Return how the labels were made, as the report's tables say it."""
        return 'raw' if self.weight is None else f'decoded (w={self.weight:g})'


def run_study(
    trials: list[Trial],
    choices: dict[str, FeatureSpec],
    *,
    classifier: str = 'extra_trees',
    settings: FitSettings = FitSettings(),
    tasks: Mapping[float, Mapping[str, TaskModel]],
    tick: Optional[Callable] = None,
) -> list[StudyResult]:
    """LOSO figures for each named FeatureSpec in ``choices``, raw and decoded at each weight.

    ``tasks``: by weight, each subject's task model learned without it.

    Each (choice, held-out subject) is one job of the run's engine, fitted on one thread; the
    jobs come back in order, so the figures do not depend on the engine.
    """
    subjects = sorted({t.subject for t in trials if t.segments})
    folds = [(name, subject) for name in choices for subject in subjects]
    work = partial(
        _held_out_scores,
        trials,
        choices,
        classifier=classifier,
        settings=settings,
        tasks=tasks,
    )
    scored = {name: {w: [] for w in (None, *tasks)} for name in choices}
    for (name, subject), by_weight in zip(
        folds, in_order(work, folds, jobs=settings.jobs, backend=settings.backend), strict=True
    ):
        for weight, per_trial in by_weight.items():
            scored[name][weight] += [(subject, s) for s in per_trial]
        if tick:
            tick(f'{name} held out {subject}')
    return [
        _pool(name, weight, per_trial)
        for name, by_weight in scored.items()
        for weight, per_trial in by_weight.items()
    ]


def _held_out_scores(
    trials: list[Trial],
    choices: dict[str, FeatureSpec],
    fold: tuple[str, str],
    *,
    classifier: str,
    settings: FitSettings,
    tasks: dict[float, dict],
) -> dict[Optional[float], list[FrameScores]]:
    """Score each trial of the held-out subject of ``fold`` (choice, subject), raw and decoded."""
    name, subject = fold
    spec, classes = choices[name], classes_of(trials)
    train = [t for t in trials if t.subject != subject and t.segments]
    rows = build(train, 'online', spec, stride=settings.stride)
    model, _ = fit(classifier, rows, seed=settings.seed, n_jobs=1)  # a job of the engine
    scored = {w: [] for w in (None, *tasks)}
    for trial in (t for t in trials if t.subject == subject and t.segments):
        times = trigger_times(trial, spec)
        proba = class_probabilities(
            model.predict_proba(causal_features(trial.arms, times, spec)),
            model.classes_,
            len(classes),
        )
        scored[None].append(
            score(times, proba.argmax(axis=1), segments=trial.segments, classes=classes)
        )
        for w, by_subject in tasks.items():
            decoded = decode(by_subject[subject], times, proba)
            scored[w].append(score(times, decoded, segments=trial.segments, classes=classes))
    return scored


def _segmental(scores: FrameScores, metric: str) -> float:
    """Return one of METRICS' segmental scores (edit score, F1@k) of one trial's labels."""
    return scores.edit_score if metric == 'edit_score' else scores.f1[int(metric[len('f1@') :])]


def _pool(
    choice: str, weight: Optional[float], per_trial: list[tuple[str, FrameScores]]
) -> StudyResult:
    """Frame accuracy pooled over frames; segmental scores averaged over trials."""

    def totals(items: list[FrameScores]) -> dict[str, float]:
        frames = np.array([s.frames_scored for s in items])
        out = {
            'frame_accuracy': 100
            * float(
                np.sum([s.frame_accuracy * n for s, n in zip(items, frames, strict=True)])
                / max(frames.sum(), 1)
            )
        }
        out.update({m: float(np.mean([_segmental(s, m) for s in items])) for m in METRICS[1:]})
        return out

    result = StudyResult(choice, weight, totals=totals([s for _, s in per_trial]))
    for subject in sorted({sub for sub, _ in per_trial}):
        result.per_subject[subject] = totals([s for sub, s in per_trial if sub == subject])
    return result


def study_table(results: list[StudyResult]) -> list[str]:
    """Markdown lines: one row per choice and decoding."""
    lines = [
        '| features | labels | frame accuracy % | edit score | F1@10 | F1@25 | F1@50 |',
        '|---|---|---|---|---|---|---|',
    ]
    for r in results:
        lines.append(
            '| '
            + ' | '.join([r.choice, r.decoding] + [f'{r.totals[m]:.1f}' for m in METRICS])
            + ' |'
        )
    return lines


def default_choices(base: FeatureSpec) -> dict[str, FeatureSpec]:
    """Return the online feature choices the report compares; ``base`` is the last of them.

    Plain windows of :data:`STUDY_WINDOWS`, then ``base``'s main window with
    its extra windows added one at a time, so each row shows what one more
    window brings.
    """
    plain = replace(base, extra_windows=())
    specs = [replace(plain, window_seconds=w) for w in STUDY_WINDOWS]
    specs += [
        replace(base, extra_windows=base.extra_windows[:k])
        for k in range(len(base.extra_windows) + 1)
    ]
    return {spec.name: spec for spec in specs}
