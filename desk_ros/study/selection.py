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
subject. Fits and decodings run through joblib (``n_jobs``, ``backend``: loky here, dask or
ray where a lab has a cluster); every fit is seeded and single-threaded, so the result does
not depend on how the work is scheduled.

Calibration (angle centres, position centres and scales) comes from each fit's training
trials, as a shipped model's does; every candidate is scored at the same frames (those with
a full window of the grid's longest main window).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import itertools
import time
from typing import Callable, Literal, Optional

from joblib import Parallel, delayed, parallel_config
import numpy as np

from desk_ros.core.decoder import blend, decoded_probabilities, learn_task_model
from desk_ros.core.features import FeatureSpec, causal_features, domain_calibration
from desk_ros.core.graph_session import class_probabilities
from desk_ros.core.scoring import edit_score
from desk_ros.core.trial import Trial, classes_of, label_at
from desk_ros.study.augment import Augmentation, augmented
from desk_ros.study.classifiers import takes_series
from desk_ros.study.dataset import build, trigger_times
from desk_ros.study.errors import StudyError
from desk_ros.study.experiments import fit

__all__ = [
    'BACKENDS',
    'Backend',
    'Candidate',
    'EDIT_FLOOR',
    'Grid',
    'NestedResult',
    'OuterFold',
    'Published',
    'Setting',
    'Tally',
    'TallyKey',
    'best',
    'choose',
    'fit_job',
    'fit_predict',
    'held_out_sets',
    'loso',
    'member_mean',
    'model_setting',
    'nested_loso',
    'nested_subjects',
    'never_worse',
    'preference',
    'prepare_backend',
    'published_probabilities',
    'scored_times',
]

# joblib backends: its own, or a cluster's registered by prepare_backend
Backend = Literal['loky', 'threading', 'multiprocessing', 'dask', 'ray']
BACKENDS: tuple[Backend, ...] = ('loky', 'threading', 'multiprocessing', 'dask', 'ray')
# the edit score a setting must reach on the inner folds to be chosen for its frame accuracy:
# below it the published labels fragment (raw classifier labels score 45-60)
EDIT_FLOOR = 85.0


@dataclass(frozen=True)
class Candidate:
    """What one fit needs: a named feature choice and a classifier family."""

    features: str
    family: str

    @property
    def name(self) -> str:
        return f'{self.family}, {self.features}'


@dataclass(frozen=True)
class Setting:
    """One point of the grid: the mean probabilities of ``members``, decoded and blended.

    ``blend`` is the share of the decoded probabilities in the published ones (0: the
    classifier alone, 1: the decoder alone); ``weight`` the decoder's exponent on the
    classifier's probabilities; ``duration_scale`` the share of its annotated mean the decoder
    expects a surgeme to last.
    """

    members: tuple[Candidate, ...]
    weight: float
    blend: float
    duration_scale: float = 1.0

    @property
    def family(self) -> str:
        """The members' classifier families, as a model's manifest names them."""
        return ' + '.join(m.family for m in self.members)

    @property
    def features(self) -> str:
        """The members' feature choices (one, or one per member where they differ)."""
        return ' / '.join(dict.fromkeys(m.features for m in self.members))

    @property
    def name(self) -> str:
        return (
            f'{self.family}, {self.features}, w={self.weight:g}, '
            f'durations x{self.duration_scale:g}, blend={self.blend:g}'
        )


@dataclass(frozen=True)
class Grid:
    """The settings nested selection chooses among."""

    # name -> FeatureSpec keyword arguments without calibration; a family is fitted on each
    # choice of its kind: series classifiers on raw windows, the others on FFT features
    features: dict[str, dict]
    families: tuple[str, ...]
    # also the mean of every two candidates of different families: on the same features, or a
    # series classifier's beside another's
    ensembles: bool = True
    weights: tuple[float, ...] = (0.5, 1.0, 2.0)
    blends: tuple[float, ...] = (0.0, 0.25, 0.5, 0.75, 1.0)
    duration_scales: tuple[float, ...] = (1.0,)
    augmentation: Optional[Augmentation] = None  # added to every fit's training trials
    # the families a model may be written with (the node's budget); the others are compared
    deployable: Optional[tuple[str, ...]] = None
    # history every scored frame has, s (None: the longest main window of the candidates)
    lead: Optional[float] = None

    def __post_init__(self):
        if 0.0 not in self.blends:
            raise StudyError('the blends must include 0 (the classifier alone): the raw figures')

    def candidates(self) -> list[Candidate]:
        """Every family on every feature choice of its kind, feature choices first."""
        return [
            Candidate(f, c)
            for f, spec in self.features.items()
            for c in self.families
            if takes_series(c) == (spec.get('variant') == 'raw')
        ]

    def member_sets(self) -> list[tuple[Candidate, ...]]:
        candidates = self.candidates()
        sets = [(c,) for c in candidates]
        if self.ensembles:
            sets += [
                (a, b)
                for a, b in itertools.combinations(candidates, 2)
                if a.family != b.family
                and (a.features == b.features or takes_series(a.family) != takes_series(b.family))
            ]
        return sets

    def settings(self) -> list[Setting]:
        return [
            Setting(members, w, b, d)
            for members in self.member_sets()
            for w in self.weights
            for d in self.duration_scales
            for b in self.blends
        ]

    def jobs(self, subjects: list[str]) -> tuple[list, list]:
        """Return the fits (held out, candidate) and the scorings (held out, side, members).

        Every subject and every pair of subjects is held out once; a side is a held-out
        subject, scored by the fit without it (and without the other one of a pair).
        """
        held_outs = held_out_sets(subjects)
        fits = [(h, c) for c in self.candidates() for h in held_outs]
        sides = [(h, s) for h in held_outs for s in sorted(h)]
        return fits, [(h, s, m) for m in self.member_sets() for h, s in sides]

    def steps(self, subjects: list[str]) -> int:
        """How many jobs :func:`nested_loso` runs for ``subjects`` (for progress)."""
        fits, scorings = self.jobs(subjects)
        return len(fits) + len(scorings)

    def deployable_settings(self) -> list[Setting]:
        """Return the settings of deployable families only: what selection picks among."""
        allowed = set(self.deployable or self.families)
        return [s for s in self.settings() if all(m.family in allowed for m in s.members)]

    def lead_seconds(self) -> float:
        """Return the history every candidate is scored after (see ``lead``)."""
        if self.lead is not None:
            return self.lead
        used = {c.features for c in self.candidates()}
        return max(self.features[f].get('window_seconds') or 0.0 for f in used)


@dataclass
class Tally:
    """Frame accuracy pooled over frames and edit score averaged over trials."""

    frames: int = 0
    correct: int = 0
    edits: list[float] = field(default_factory=list)

    @classmethod
    def of(cls, truth: np.ndarray, predicted: np.ndarray) -> 'Tally':
        """Return the tally of one trial's scored frames: annotated and predicted labels."""
        return cls(len(truth), int(np.sum(predicted == truth)), [edit_score(truth, predicted)])

    def __add__(self, other: 'Tally') -> 'Tally':
        return Tally(
            self.frames + other.frames, self.correct + other.correct, [*self.edits, *other.edits]
        )

    @property
    def accuracy(self) -> float:
        return 100.0 * self.correct / max(self.frames, 1)

    @property
    def edit(self) -> float:
        return float(np.mean(self.edits)) if self.edits else float('nan')


# (held-out subjects of the fit, scored subject, setting): what a Tally in NestedResult scored
TallyKey = tuple[frozenset, str, Setting]
# a trial's scored frame stamps and the probabilities published at them
Published = tuple[np.ndarray, np.ndarray]


def held_out_sets(subjects: list[str]) -> list[frozenset]:
    """Return every subject and every pair of subjects: what nested selection fits without.

    A fit without {a, b} serves two inner folds (outer a with inner b, outer b with inner a);
    a fit without {a} scores the outer fold of a.
    """
    return [frozenset([s]) for s in subjects] + [
        frozenset(p) for p in itertools.combinations(subjects, 2)
    ]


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
class OuterFold:
    """One held-out subject: the setting its inner folds chose and what it scored."""

    subject: str
    chosen: Setting
    inner: Tally  # the chosen setting on the inner folds
    decoded: Tally  # the chosen setting on the held-out subject
    raw: Tally  # the chosen members without the decoder (blend 0) on the held-out subject


@dataclass
class NestedResult:
    """Outer folds of nested selection, the reporting-fold choice beside them, and timings."""

    folds: list[OuterFold]
    optimistic: Setting  # the setting best on the outer folds themselves
    optimistic_tally: Tally
    per_setting: dict[Setting, Tally]  # pooled over the outer folds (what a fixed choice gives)
    fit_seconds: dict[str, float]  # family -> seconds of fitting and predicting, summed
    seconds: float
    tallies: dict[TallyKey, Tally] = field(default_factory=dict)
    # (held out, Candidate) -> {trial name: class probabilities at its scored frames}
    predictions: dict[tuple[frozenset, Candidate], dict[str, np.ndarray]] = field(
        default_factory=dict
    )
    lead: float = 0.0  # the grid's longest main window: the scored frames have it

    def pooled(self, kind: Literal['decoded', 'raw'] = 'decoded') -> Tally:
        return sum((getattr(fold, kind) for fold in self.folds), Tally())


def prepare_backend(name: Backend) -> None:
    """Make a cluster backend ready for joblib; its own (loky, threading, ...) need nothing.

    ``dask`` uses the running distributed client, else starts one (``DASK_SCHEDULER_ADDRESS``
    names a cluster's scheduler, without it a local cluster); ``ray`` registers Ray's backend.
    """
    if name == 'dask':
        from distributed import Client, get_client

        try:
            get_client()
        except ValueError:
            Client()
    elif name == 'ray':
        from ray.util.joblib import register_ray

        register_ray()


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
    stride: int,
    seed: int,
    augmentation: Optional[Augmentation],
    lag: float = 0.0,
) -> tuple[dict, float]:
    """Train on the trials outside ``held_out``; return held-out trials' probabilities.

    ``lag``: train a confirmed label's lagged classifier (at its size) on the label ``lag``
    seconds before each window's end.
    """
    started = time.monotonic()
    train = [t for t in trials if t.subject not in held_out]
    spec = FeatureSpec(**features, **domain_calibration(train))
    if augmentation is not None:
        train = augmented(train, augmentation, seed)
    rows = build(train, 'online', spec, stride, lag=lag)
    model, _ = fit(family, rows, seed, n_jobs=1, lagged=lag > 0)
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
    held_out: frozenset,
    candidate: Candidate,
    *,
    lead: float,
    stride: int,
    seed: int,
    lag: float = 0.0,
):
    """Return the joblib job of :func:`fit_predict` for ``candidate`` of ``grid``."""
    return delayed(fit_predict)(
        trials,
        held_out,
        features=grid.features[candidate.features],
        family=candidate.family,
        lead=lead,
        stride=stride,
        seed=seed,
        augmentation=grid.augmentation,
        lag=lag,
    )


def _score_side(
    trials: list[Trial],
    held_out: frozenset,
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
        (w, d): learn_task_model(train, len(classes_of(trials)), weight=w, duration_scale=d)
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
    trials: list[Trial], result: 'NestedResult', setting: Setting, held_out: frozenset, side: str
) -> dict[str, Published]:
    """Map each trial of ``side`` to (frame stamps, published probabilities) under ``setting``.

    The classifiers are the nested run's fits without ``held_out``, the task model is learned
    from the trials outside it: what a model trained without ``held_out`` publishes.
    """
    train = [t for t in trials if t.subject not in held_out and t.segments]
    task = learn_task_model(
        train,
        len(classes_of(trials)),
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
    stride: int = 4,
    seed: int = 0,
    n_jobs: int = 1,
    backend: Backend = 'loky',
    tick: Optional[Callable[[str], None]] = None,
) -> NestedResult:
    """Run nested leave-one-subject-out selection over ``grid`` (see the module docstring)."""
    started = time.monotonic()
    trials, subjects = nested_subjects(trials, 'nested leave-one-subject-out')
    lead = grid.lead_seconds()
    fits, scored = grid.jobs(subjects)
    predictions, fit_seconds, tallies = {}, dict.fromkeys(grid.families, 0.0), {}
    prepare_backend(backend)
    with parallel_config(backend=backend, n_jobs=n_jobs):
        parallel = Parallel(return_as='generator')
        # a fit: one candidate trained without a set of held-out subjects
        jobs = (
            fit_job(grid, trials, held_out, candidate, lead=lead, stride=stride, seed=seed)
            for held_out, candidate in fits
        )
        for (held_out, candidate), (probabilities, seconds) in zip(fits, parallel(jobs)):
            predictions[held_out, candidate] = probabilities
            fit_seconds[candidate.family] += seconds
            if tick:
                tick(f'fit {candidate.name} without {"+".join(sorted(held_out))}')
        # a side: one held-out subject scored with the fits of one set of members
        jobs = (
            delayed(_score_side)(
                trials,
                held_out,
                side,
                [predictions[held_out, member] for member in members],
                grid.weights,
                grid.duration_scales,
                grid.blends,
                lead,
            )
            for held_out, side, members in scored
        )
        for (held_out, side, members), side_tallies in zip(scored, parallel(jobs)):
            for (weight, duration_scale, blend), tally in side_tallies.items():
                tallies[held_out, side, Setting(members, weight, blend, duration_scale)] = tally
            if tick:
                tick(f'decode {side} without {"+".join(sorted(held_out))}')
    per_setting = loso(tallies, grid.settings(), subjects, frozenset())
    settings = grid.deployable_settings()
    # the outer folds themselves (subjects held out of nothing but their own fit)
    optimistic = best(tallies, settings, subjects=subjects, held_out=frozenset())
    return NestedResult(
        choose(tallies, settings, subjects),
        optimistic,
        per_setting[optimistic],
        per_setting,
        fit_seconds,
        time.monotonic() - started,
        tallies,
        predictions,
        lead,
    )


def preference(tally: Tally) -> tuple[float, float]:
    """Rank a setting: frame accuracy if its edit score reaches EDIT_FLOOR, else edit score."""
    meets = tally.edit >= EDIT_FLOOR
    return (meets, tally.accuracy if meets else tally.edit)


def never_worse(
    tallies: dict[TallyKey, Tally], setting: Setting, subjects: list[str], held_out: frozenset
) -> bool:
    """Return whether ``setting``'s decoder costs no subject outside ``held_out`` frame accuracy.

    Each subject's fold (the fit without ``held_out`` and it) is compared with the same
    members' classifier alone (blend 0).
    """
    raw = replace(setting, blend=0.0)
    return all(
        tallies[held_out | {u}, u, setting].accuracy >= tallies[held_out | {u}, u, raw].accuracy
        for u in subjects
        if u not in held_out
    )


def best(
    tallies: dict[TallyKey, Tally],
    settings: list[Setting],
    *,
    subjects: list[str],
    held_out: frozenset,
    guarded: bool = True,
) -> Setting:
    """Return the setting ranked first on the leave-one-subject-out folds outside ``held_out``.

    ``guarded``: among the settings whose decoder cost no such fold frame accuracy
    (:func:`never_worse`; the classifier alone, blend 0, always qualifies); the first of
    equals in grid order.
    """
    pooled = loso(tallies, settings, subjects, held_out)
    if guarded:
        settings = [s for s in settings if never_worse(tallies, s, subjects, held_out)]
    return max(settings, key=lambda s: preference(pooled[s]))


def choose(
    tallies: dict[TallyKey, Tally],
    settings: list[Setting],
    subjects: list[str],
    guarded: bool = True,
) -> list[OuterFold]:
    """For each outer subject, the setting its inner folds rank first (:func:`best`), scored."""
    folds = []
    for outer in subjects:
        alone = frozenset([outer])
        chosen = best(tallies, settings, subjects=subjects, held_out=alone, guarded=guarded)
        folds.append(
            OuterFold(
                outer,
                chosen,
                loso(tallies, [chosen], subjects, alone)[chosen],
                tallies[alone, outer, chosen],
                tallies[alone, outer, replace(chosen, blend=0.0)],
            )
        )
    return folds


def model_setting(
    result: NestedResult, grid: Grid, subjects: list[str], held_out: frozenset
) -> Setting:
    """Choose a written model's setting: leave-one-subject-out among its training subjects.

    The model is trained on ``subjects`` outside ``held_out`` (at most one subject, whose pair
    fits the nested run has); the setting is ranked as inner folds rank them.
    """
    if len(held_out) > 1:
        raise StudyError(
            f'a model chosen by nested selection can leave out one subject, not {len(held_out)}'
        )
    return best(result.tallies, grid.deployable_settings(), subjects=subjects, held_out=held_out)


def loso(
    tallies: dict[TallyKey, Tally],
    settings: list[Setting],
    subjects: list[str],
    held_out: frozenset,
) -> dict[Setting, Tally]:
    """Pool each setting's leave-one-subject-out folds over the subjects outside ``held_out``.

    The fold of subject ``u`` is the fit without ``held_out`` and ``u``, scored on ``u``.
    """
    return {
        setting: sum(
            (tallies[held_out | {u}, u, setting] for u in subjects if u not in held_out),
            Tally(),
        )
        for setting in settings
    }
