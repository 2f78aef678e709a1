# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Nested leave-one-subject-out: every tuned setting is chosen on the training subjects only.

For each held-out (outer) subject, every setting of the grid (a feature choice, a classifier
family or an ensemble of two, the decoder's exponent and its blend with the classifier) is
scored by leave-one-subject-out among the other subjects (inner folds); the best is refit on
all of them and scored once on the held-out subject. The pooled outer score is what a new
operator can expect. Selection picks among the settings of the grid's deployable families
(those the node can run within its budget); the other families are scored by the same
procedure, for comparison. Beside the outer score the report shows the setting that scores
best on the outer folds themselves: what choosing on the reporting folds gives, optimistic by
construction.

Eligible for the choice are the settings whose decoder cost no inner subject frame accuracy
(decoded >= the same classifier alone on every inner fold; the classifier alone always is): a
decoder that lowered a training operator's frame accuracy is not trusted with a new one. Among
them the ranking is frame accuracy among the settings reaching the edit floor, else edit score.

A fit trained without subjects {a, b} serves two inner folds (outer a with inner b, outer b
with inner a), so the grid costs one fit per candidate and pair of subjects plus one per
subject. Fits and decodings are jobs of the run's engine (:mod:`desk_ros.io.engine`); every
fit is seeded and single-threaded, so the result does not depend on how they are scheduled.

Calibration (angle centres, position centres and scales) comes from each fit's training
trials, as a shipped model's does; every candidate is scored at the same frames (those with
a full window of the grid's longest main window).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass, field, replace
import itertools
import time
from typing import Callable, Literal, Optional

from joblib import delayed
import numpy as np

from desk_ros.core.decoder import blend, decoded_probabilities, learn_task_model
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.trial import Trial, label_at
from desk_ros.io.engine import Runner, parallel_work
from desk_ros.io.spilled import SpilledArrays
from desk_ros.study.augment import Augmentation, augmented
from desk_ros.study.choice import (
    Candidate,
    Grid,
    OuterFold,
    Setting,
    Tally,
    TallyKey,
    best,
    check_model_holdout,
    choose,
    inner_folds,
    loso,
)
from desk_ros.study.classifiers import fit
from desk_ros.study.config import FitSettings
from desk_ros.study.dataset import build, trigger_times
from desk_ros.study.errors import StudyError

__all__ = [
    'NestedResult',
    'PredictionKey',
    'Published',
    'fit_job',
    'fit_predict',
    'member_mean',
    'model_setting',
    'nested_loso',
    'nested_subjects',
    'outer_fold_keys',
    'published_keys',
    'published_probabilities',
    'scored_times',
]


# a trial's scored frame stamps and the probabilities published at them
Published = tuple[np.ndarray, np.ndarray]
# a nested fit: the subjects it was trained without and its candidate
PredictionKey = tuple[frozenset, Candidate]


def nested_subjects(trials: list[Trial], what: str) -> tuple[list[Trial], list[str]]:
    """Return the annotated trials and their subjects; refuse fewer than three subjects."""
    trials = [t for t in trials if t.segments]
    subjects = sorted({t.subject for t in trials})
    if len(subjects) < 3:
        raise StudyError(
            f'{what} needs annotated trials of three or more subjects; found {len(subjects)}'
        )
    return trials, subjects


@dataclass
class NestedResult:
    """Outer folds of nested selection, the reporting-fold choice beside them, and timings."""

    folds: list[OuterFold]  # each outer subject's guarded choice among deployable settings
    unguarded: list[OuterFold]  # the same by the ranking alone, without the eligibility guard
    # members' families -> the choice restricted to the settings of those members
    by_family: dict[tuple[str, ...], list[OuterFold]]
    optimistic: Setting  # the setting best on the outer folds themselves
    optimistic_tally: Tally
    per_setting: dict[Setting, Tally]  # pooled over the outer folds (what a fixed choice gives)
    fit_seconds: dict[str, float]  # family -> seconds of fitting and predicting, summed
    seconds: float
    tallies: dict[TallyKey, Tally] = field(default_factory=dict)
    # (held out, Candidate) -> {trial name: class probabilities at its scored frames}; every
    # fit's on disk as nested_loso returns them (SpilledArrays), those kept in memory
    predictions: Mapping[PredictionKey, dict[str, np.ndarray]] = field(default_factory=dict)
    lead: float = 0.0  # the grid's longest main window: the scored frames have it

    def pooled(self, kind: Literal['decoded', 'raw'] = 'decoded') -> Tally:
        return sum((getattr(fold, kind) for fold in self.folds), Tally())

    def keeping(self, keys: Collection[PredictionKey]) -> NestedResult:
        """Return the result with the predictions of ``keys`` only (what is published from).

        Every fit's held-out probabilities grow with the data; the stages after selection
        publish from a few of them, read into memory here (docs/benchmark.md).
        """
        missing = set(keys) - self.predictions.keys()
        if missing:
            raise StudyError(f'no nested fit {_fit_name(min(missing, key=_fit_name))}')
        kept = {k: self.predictions[k] for k in self.predictions if k in keys}
        return replace(self, predictions=kept)


def _fit_name(key: PredictionKey) -> str:
    held_out, candidate = key
    return f'{candidate.name} without {"+".join(sorted(held_out))}'


def published_keys(setting: Setting, held_out: Iterable[frozenset]) -> set[PredictionKey]:
    """Return the fits ``setting`` publishes from, trained without each of ``held_out``."""
    return {(h, member) for h in held_out for member in setting.members}


def outer_fold_keys(fold: OuterFold, subjects: Iterable[str]) -> set[PredictionKey]:
    """Return the fits an outer fold's setting publishes from.

    Those trained without its subject, and without its subject and each other one (its inner
    folds, on which the confirmed label and the gate are chosen).
    """
    alone = frozenset([fold.subject])
    inner = [without for without, _ in inner_folds(subjects, alone)]
    return published_keys(fold.chosen, [alone, *inner])


def scored_times(trial: Trial, lead: float) -> np.ndarray:
    """Return the frames every candidate is scored at: ``lead`` seconds of both arms before."""
    return trigger_times(trial, FeatureSpec('raw', window_seconds=lead))


def fit_predict(
    trials: list[Trial],
    held_out: frozenset,
    *,
    features: dict[str, object],
    family: str,
    lead: float,
    settings: FitSettings,
    augmentation: Optional[Augmentation],
    lag: float = 0.0,
    mirrored: bool = False,
) -> tuple[dict, float]:
    """Train on the trials outside ``held_out``; return held-out trials' probabilities.

    ``lag``: train a confirmed label's lagged classifier (at its size) on the label ``lag``
    seconds before each window's end. ``mirrored``: the training trials with their mirrored
    copies.
    """
    started = time.monotonic()
    train = [t for t in trials if t.subject not in held_out]
    spec = FeatureSpec(**features, **domain_calibration(train))
    if augmentation is not None:
        train = augmented(train, augmentation, settings.seed)
    rows = build(train, 'online', spec, stride=settings.stride, lag=lag, mirror=mirrored)
    model, _ = fit(family, rows, seed=settings.seed, n_jobs=1, lagged=lag > 0)
    probabilities = {}
    for trial in trials:
        if trial.subject in held_out:
            times = scored_times(trial, lead)
            raw = model.predict_proba(causal_features(trial.arms, times, spec))
            probabilities[trial.name] = class_probabilities(
                raw, model.classes_, len(trial.classes)
            )
    return probabilities, time.monotonic() - started


def fit_job(
    grid: Grid,
    trials: list[Trial],
    *,
    held_out: frozenset,
    candidate: Candidate,
    lead: float,
    settings: FitSettings,
    lag: float = 0.0,
):
    """Return the joblib job of :func:`fit_predict` for ``candidate`` of ``grid``."""
    return delayed(fit_predict)(
        trials,
        held_out,
        features=grid.features[candidate.features],
        family=candidate.family,
        lead=lead,
        settings=settings,
        augmentation=grid.augmentation,
        lag=lag,
        mirrored=candidate.mirrored,
    )


def _score_side(
    trials: list[Trial],
    held_out: frozenset,
    *,
    side: str,
    member_probabilities: list[dict[str, np.ndarray]],
    weights: tuple[float, ...],
    duration_scales: tuple[float, ...],
    blends: tuple[float, ...],
    lead: float,
) -> dict[tuple[float, float, float], Tally]:
    """Tally every (weight, duration scale, blend) on ``side``'s trials.

    The task model learns from the trials outside ``held_out``.
    """
    train = [t for t in trials if t.subject not in held_out]
    tasks = {
        (w, d): learn_task_model(train, weight=w, duration_scale=d)
        for w, d in itertools.product(weights, duration_scales)
    }
    tallies = {(w, d, b): Tally() for w, d in tasks for b in blends}
    for trial in (t for t in trials if t.subject == side):
        times = scored_times(trial, lead)
        raw = member_mean(member_probabilities, trial.name)
        truth = label_at(trial.segments, times)
        scored = truth >= 0
        for (w, d), task in tasks.items():
            decoded = decoded_probabilities(task, times, raw)
            for b in blends:
                predicted = blend(decoded, raw, b).argmax(axis=1)[scored]
                tallies[w, d, b] += Tally.of(truth[scored], predicted)
    return tallies


def member_mean(member_probabilities: list[dict[str, np.ndarray]], name: str) -> np.ndarray:
    """Return the mean of the members' probabilities of trial ``name``, rows summing to 1."""
    raw = np.mean([p[name] for p in member_probabilities], axis=0)
    return raw / raw.sum(axis=1, keepdims=True)  # as the decoder normalises what it is given


def published_probabilities(
    trials: list[Trial],
    result: 'NestedResult',
    *,
    setting: Setting,
    held_out: frozenset,
    side: str,
) -> dict[str, Published]:
    """Map each trial of ``side`` to (frame stamps, published probabilities) under ``setting``.

    The classifiers are the nested run's fits without ``held_out``, the task model is learned
    from the trials outside it: what a model trained without ``held_out`` publishes.
    """
    train = [t for t in trials if t.subject not in held_out and t.segments]
    task = learn_task_model(
        train,
        weight=setting.weight,
        blend=setting.blend,
        duration_scale=setting.duration_scale,
    )
    members = [result.predictions[held_out, c] for c in setting.members]
    out = {}
    for trial in (t for t in trials if t.subject == side and t.segments):
        times = scored_times(trial, result.lead)
        out[trial.name] = (
            times,
            decoded_probabilities(task, times, member_mean(members, trial.name)),
        )
    return out


def nested_loso(
    trials: list[Trial],
    grid: Grid,
    *,
    settings: FitSettings = FitSettings(),
    tick: Optional[Callable[[str], None]] = None,
) -> NestedResult:
    """Run nested leave-one-subject-out selection over ``grid`` (see the module docstring)."""
    started = time.monotonic()
    trials, subjects = nested_subjects(trials, 'nested leave-one-subject-out')
    lead = grid.lead_seconds()
    fits, scored = grid.jobs(subjects)
    with parallel_work(jobs=settings.jobs, backend=settings.backend) as parallel:
        predictions, fit_seconds = _fit_all(
            parallel, grid, trials, fits=fits, lead=lead, settings=settings, tick=tick
        )
        tallies = _score_all(
            parallel, grid, trials, scored=scored, predictions=predictions, lead=lead, tick=tick
        )
    per_setting = loso(tallies, grid.settings(), subjects=subjects, held_out=frozenset())
    deployable = grid.deployable_settings()
    # the outer folds themselves (subjects held out of nothing but their own fit)
    optimistic = best(tallies, deployable, subjects=subjects, held_out=frozenset())
    by_family: dict[tuple[str, ...], list[Setting]] = {}
    for setting in per_setting:
        by_family.setdefault(tuple(m.family for m in setting.members), []).append(setting)
    return NestedResult(
        folds=choose(tallies, deployable, subjects=subjects),
        unguarded=choose(tallies, deployable, subjects=subjects, guarded=False),
        by_family={f: choose(tallies, s, subjects=subjects) for f, s in by_family.items()},
        optimistic=optimistic,
        optimistic_tally=per_setting[optimistic],
        per_setting=per_setting,
        fit_seconds=fit_seconds,
        seconds=time.monotonic() - started,
        tallies=tallies,
        predictions=predictions,
        lead=lead,
    )


def _fit_all(
    parallel: Runner,
    grid: Grid,
    trials: list[Trial],
    *,
    fits: list,
    lead: float,
    settings: FitSettings,
    tick: Optional[Callable[[str], None]],
) -> tuple[SpilledArrays, dict[str, float]]:
    """Fit each candidate without each set of held-out subjects: (probabilities, seconds).

    Each fit's probabilities go to disk as they come; the decodings read them back.
    """
    predictions, fit_seconds = SpilledArrays('desk_ros_nested_'), dict.fromkeys(grid.families, 0.0)
    jobs = (
        fit_job(
            grid,
            trials,
            held_out=held_out,
            candidate=candidate,
            lead=lead,
            settings=settings,
        )
        for held_out, candidate in fits
    )
    for key, (probabilities, seconds) in zip(fits, parallel(jobs), strict=True):
        predictions.put(key, probabilities)
        fit_seconds[key[1].family] += seconds
        if tick:
            tick(f'fit {_fit_name(key)}')
    return predictions, fit_seconds


def _score_all(
    parallel: Runner,
    grid: Grid,
    trials: list[Trial],
    *,
    scored: list,
    predictions: Mapping[PredictionKey, dict[str, np.ndarray]],
    lead: float,
    tick: Optional[Callable[[str], None]],
) -> dict:
    """Score each side: one held-out subject decoded with the fits of one set of members."""
    tallies = {}
    jobs = (
        delayed(_score_side)(
            trials,
            held_out,
            side=side,
            member_probabilities=[predictions[held_out, member] for member in members],
            weights=grid.weights,
            duration_scales=grid.duration_scales,
            blends=grid.blends,
            lead=lead,
        )
        for held_out, side, members in scored
    )
    for (held_out, side, members), side_tallies in zip(scored, parallel(jobs), strict=True):
        for (weight, duration_scale, share), tally in side_tallies.items():
            tallies[held_out, side, Setting(members, weight, share, duration_scale)] = tally
        if tick:
            tick(f'decode {side} without {"+".join(sorted(held_out))}')
    return tallies


def model_setting(
    result: NestedResult, grid: Grid, *, subjects: list[str], held_out: frozenset
) -> Setting:
    """Choose a written model's setting: leave-one-subject-out among its training subjects.

    The model is trained on ``subjects`` outside ``held_out`` (at most one subject, whose pair
    fits the nested run has); the setting is ranked as inner folds rank them.
    """
    check_model_holdout(held_out)
    return best(result.tallies, grid.deployable_settings(), subjects=subjects, held_out=held_out)
