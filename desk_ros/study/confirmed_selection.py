# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Confirmed labels chosen by nested selection, and what each lag buys.

A confirmed label is the label of the frame ``lag`` seconds back
(:mod:`desk_ros.core.confirmed`). For each lag and each outer (held-out) subject of a nested
run (:mod:`desk_ros.study.selection`), the confirmed stream builds on the causal setting that
subject's inner folds chose (its classifier members, the task model's exponent and expected
durations): the same members trained on the label ``lag`` back (the lagged classifier), the
fixed-lag smoother starting from the causal or the lagged classifier (the ``source``), and its
blend with that classifier's own probabilities. Source and blend are chosen on the same inner
folds by the causal rules (never worse than the source classifier alone on any inner fold;
frame accuracy among the settings reaching the edit floor) and scored once on the outer
subject. Lag 0 is the causal stream itself, the nested run's outer folds.

Scored frames are the nested run's, less the last ``lag`` seconds of each trial (no later frame
confirms them); at one lag every stream is scored on the same frames. Beside frame accuracy
and edit score: segment F1@50 and the end-event delay, the time from an annotated end to the
publication of the first frame of another label (the confirmed stream publishes a frame
``lag`` after its stamp), median over the segments matched at 50 % IoU.

A written model's confirmed setting is chosen the same way on leave-one-subject-out among its
training subjects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Callable, Optional

from joblib import delayed
import numpy as np

from desk_ros.core.confirmed import SOURCES, ConfirmedSetting, confirmed_frames
from desk_ros.core.decoder import TaskDecoder, blend, learn_task_model
from desk_ros.core.scoring import MATCH_OVERLAP, Span, edit_score, f1_at, runs, segment_tally
from desk_ros.core.trial import Segment, Trial, label_at
from desk_ros.io.engine import parallel_work
from desk_ros.study.choice import Candidate, Grid, Setting, Tally, inner_folds, preference
from desk_ros.study.config import FitSettings
from desk_ros.study.names import CONFIRMED_LAGS
from desk_ros.study.selection import (
    NestedResult,
    fit_job,
    member_mean,
    nested_subjects,
    published_probabilities,
    scored_times,
)

# the share of the smoothed probabilities in the confirmed ones (0: the source classifier alone)
CONFIRMED_BLENDS = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass
class StreamTally(Tally):
    """A :class:`Tally` with each trial's segment F1@50 and the end-event delays, s."""

    f1s: list[float] = field(default_factory=list)
    delays: list[float] = field(default_factory=list)

    @classmethod
    def of_stream(
        cls,
        truth: np.ndarray,
        predicted: np.ndarray,
        *,
        stamps: np.ndarray,
        published: np.ndarray,
        segments: list[Segment],
    ) -> 'StreamTally':
        """Tally one trial's scored frames against its annotated ``segments``.

        ``truth``, ``predicted``: labels; ``stamps``: the frames'; ``published``: when each was.
        """
        spans, issued = [], []
        for label, first, end in runs(predicted):
            spans.append(Span(label, float(stamps[first]), float(stamps[end - 1])))
            issued.append(float(published[min(end, len(published) - 1)]))
        events = segment_tally(spans, issued, segments)
        return cls(
            len(truth),
            int(np.sum(predicted == truth)),
            [edit_score(truth, predicted)],
            [f1_at(truth, predicted, MATCH_OVERLAP)],
            events.delays,
        )

    def __add__(self, other: 'Tally') -> 'StreamTally':
        return StreamTally(
            self.frames + other.frames,
            self.correct + other.correct,
            [*self.edits, *other.edits],
            [*self.f1s, *getattr(other, 'f1s', [])],
            [*self.delays, *getattr(other, 'delays', [])],
        )

    @property
    def f1(self) -> float:
        return float(np.mean(self.f1s)) if self.f1s else float('nan')

    @property
    def delay(self) -> float:
        return float(np.median(self.delays)) if self.delays else float('nan')


@dataclass(frozen=True)
class ConfirmedFold:
    """One outer subject at one lag: the confirmed setting its inner folds chose, scored."""

    subject: str
    base: Setting  # the causal setting the confirmed stream builds on
    chosen: ConfirmedSetting
    decoded: StreamTally  # the chosen setting on the held-out subject
    raw: StreamTally  # its source classifier alone (blend 0) on the same frames


@dataclass
class ConfirmedStudy:
    """The accuracy-latency table's outer folds (lag 0: the causal stream), and timings."""

    lags: tuple[float, ...]  # with 0 first
    folds: dict[float, list[ConfirmedFold]]
    seconds: float
    # the setting a model trained on the run's subjects confirms with, at ``model_lag``
    model_setting: Optional[ConfirmedSetting] = None
    model_lag: Optional[float] = None
    # lag -> (source, blend) -> pooled over the outer folds: what one fixed choice gives there
    # (choosing by it would be choosing on the reporting folds)
    per_choice: dict[float, SideTallies] = field(default_factory=dict)

    def pooled(self, lag: float, kind: str = 'decoded') -> StreamTally:
        return sum((getattr(f, kind) for f in self.folds[lag]), StreamTally())


# (held-out subjects of the fit, scored subject, causal setting, lag): one scoring job
SideKey = tuple[frozenset, str, Setting, float]
# (source, blend) -> what it scored on one side
SideTallies = dict[tuple[str, float], StreamTally]


def score_side(
    trials: list[Trial],
    held_out: frozenset,
    *,
    side: str,
    base: Setting,
    lag: float,
    causal: list[dict[str, np.ndarray]],
    lagged: list[dict[str, np.ndarray]],
    lead: float,
    blends: tuple[float, ...] = CONFIRMED_BLENDS,
) -> SideTallies:
    """Tally every (source, blend) at ``lag`` on ``side``'s trials.

    ``causal`` and ``lagged``: the members' probabilities (fits without ``held_out``) at every
    scored frame, by trial name; the task model learns from the trials outside ``held_out``.
    """
    train = [t for t in trials if t.subject not in held_out]
    task = learn_task_model(train, weight=base.weight, duration_scale=base.duration_scale)
    tallies = {(s, b): StreamTally() for s in SOURCES for b in blends}
    for trial in (t for t in trials if t.subject == side):
        times = scored_times(trial, lead)
        raw = {
            'causal': member_mean(causal, trial.name),
            'lagged': member_mean(lagged, trial.name),
        }
        truth = label_at(trial.segments, times)
        for source in SOURCES:
            smoothed, by = confirmed_frames(
                TaskDecoder(task),
                times,
                probabilities=raw['causal'],
                lag_s=lag,
                lagged=raw['lagged'] if source == 'lagged' else None,
            )
            scored = (truth >= 0) & (by >= 0)
            own = raw['causal'][scored] if source == 'causal' else raw['lagged'][by[scored]]
            for b in blends:
                predicted = blend(smoothed[scored], own, b).argmax(axis=1)
                tallies[source, b] += StreamTally.of_stream(
                    truth[scored],
                    predicted,
                    stamps=times[scored],
                    published=times[by[scored]],
                    segments=trial.segments,
                )
    return tallies


def causal_fold(trials: list[Trial], nested: NestedResult, subject: str) -> ConfirmedFold:
    """Return the nested run's outer fold of ``subject`` as the table's lag-0 row."""
    fold = next(f for f in nested.folds if f.subject == subject)
    alone = frozenset([subject])
    published = published_probabilities(
        trials, nested, setting=fold.chosen, held_out=alone, side=subject
    )
    members = [nested.predictions[alone, c] for c in fold.chosen.members]
    tallies = {'decoded': StreamTally(), 'raw': StreamTally()}
    for trial in (t for t in trials if t.subject == subject and t.segments):
        times, probabilities = published[trial.name]
        truth = label_at(trial.segments, times)
        scored = truth >= 0
        labels = {
            'decoded': probabilities.argmax(axis=1),
            'raw': member_mean(members, trial.name).argmax(axis=1),
        }
        for kind, predicted in labels.items():
            tallies[kind] += StreamTally.of_stream(
                truth[scored],
                predicted[scored],
                stamps=times[scored],
                published=times[scored],
                segments=trial.segments,
            )
    decoded, raw = tallies['decoded'], tallies['raw']
    return ConfirmedFold(
        subject, fold.chosen, ConfirmedSetting(0.0, 'causal', fold.chosen.blend), decoded, raw
    )


def _never_worse(sides: dict[str, SideTallies], choice: tuple[str, float]) -> bool:
    """Whether ``choice`` costs no side frame accuracy against its source classifier alone."""
    alone = (choice[0], 0.0)
    return all(t[choice].accuracy >= t[alone].accuracy for t in sides.values())


def choose_confirmed(sides: dict[str, SideTallies], lag: float) -> ConfirmedSetting:
    """Return the (source, blend) ranked first over ``sides`` (inner folds), as settings rank.

    Among the choices never worse than their source classifier alone on any side (blend 0
    always is); the first of equals in (source, blend) order.
    """
    choices = list(next(iter(sides.values())))
    pooled = {c: sum((t[c] for t in sides.values()), StreamTally()) for c in choices}
    eligible = [c for c in choices if _never_worse(sides, c)]
    source, share = max(eligible, key=lambda c: preference(pooled[c]))
    return ConfirmedSetting(lag, source, share)


def confirmed_study(
    trials: list[Trial],
    nested: NestedResult,
    *,
    grid: Grid,
    lags: tuple[float, ...] = CONFIRMED_LAGS,
    settings: FitSettings = FitSettings(),
    model_base: Optional[Setting] = None,
    model_held_out: frozenset = frozenset(),
    model_lag: Optional[float] = None,
    tick: Optional[Callable[[str], None]] = None,
) -> ConfirmedStudy:
    """Choose and score the confirmed stream at every lag (see the module docstring).

    ``model_base``: a written model's causal setting, trained without ``model_held_out``;
    its confirmed setting at ``model_lag`` is chosen on leave-one-subject-out among its
    training subjects, and ``model_lag`` joins the table's lags (its nested figure is the
    model's).
    """
    started = time.monotonic()
    trials, subjects = nested_subjects(trials, 'confirmed-label selection')
    lags = table_lags(lags, model_lag if model_base is not None else None)
    chosen = {f.subject: f.chosen for f in nested.folds}
    model = (
        None
        if model_base is None or model_lag is None
        else (model_held_out, model_base, model_lag)
    )
    scorings = _scorings(subjects, chosen, lags=lags, model=model)
    sides = _score_sides(
        trials,
        nested,
        grid=grid,
        scorings=scorings,
        settings=settings,
        tick=tick,
    )
    folds, per_choice = _outer_folds(trials, nested, subjects=subjects, sides=sides, lags=lags)
    model_setting = None
    if model is not None:
        model_setting = choose_confirmed(
            {
                u: sides[without, u, model_base, model_lag]
                for without, u in inner_folds(subjects, model_held_out)
            },
            model_lag,
        )
    return ConfirmedStudy(
        (0.0, *lags), folds, time.monotonic() - started, model_setting, model_lag, per_choice
    )


def _scorings(
    subjects: list[str],
    chosen: dict[str, Setting],
    *,
    lags: tuple[float, ...],
    model: Optional[tuple[frozenset, Setting, float]],
) -> list[SideKey]:
    """Return every side to score, once each.

    Each outer subject at each lag and its inner subjects, then (``model``: held out, causal
    setting, lag) the written model's folds.
    """
    scorings: list[SideKey] = []
    for lag in lags:
        for outer in subjects:
            alone = frozenset([outer])
            scorings.append((alone, outer, chosen[outer], lag))
            scorings += [
                (without, u, chosen[outer], lag) for without, u in inner_folds(subjects, alone)
            ]
    if model is not None:
        held_out, base, lag = model
        scorings += [(without, u, base, lag) for without, u in inner_folds(subjects, held_out)]
    return list(dict.fromkeys(scorings))


def _score_sides(
    trials: list[Trial],
    nested: NestedResult,
    *,
    grid: Grid,
    scorings: list[SideKey],
    settings: FitSettings,
    tick: Optional[Callable[[str], None]],
) -> dict[SideKey, SideTallies]:
    """Fit the lagged classifiers the ``scorings`` need (each once), then score every side."""
    fits = list(dict.fromkeys((h, c, lag) for h, _, base, lag in scorings for c in base.members))
    lagged: dict[tuple[frozenset, Candidate, float], dict] = {}
    sides: dict[SideKey, SideTallies] = {}
    with parallel_work(jobs=settings.jobs, backend=settings.backend) as parallel:
        jobs = (
            fit_job(
                grid,
                trials,
                held_out=h,
                candidate=c,
                lead=nested.lead,
                settings=settings,
                lag=lag,
            )
            for h, c, lag in fits
        )
        for key, (probabilities, _) in zip(fits, parallel(jobs), strict=True):
            lagged[key] = probabilities
            if tick:
                tick(f'fit lagged {key[1].name} ({key[2]:g} s) without {"+".join(sorted(key[0]))}')
        jobs = (
            delayed(score_side)(
                trials,
                h,
                side=s,
                base=base,
                lag=lag,
                causal=[nested.predictions[h, c] for c in base.members],
                lagged=[lagged[h, c, lag] for c in base.members],
                lead=nested.lead,
            )
            for h, s, base, lag in scorings
        )
        for key, tallies in zip(scorings, parallel(jobs), strict=True):
            sides[key] = tallies
            if tick:
                tick(f'confirm {key[1]} at {key[3]:g} s without {"+".join(sorted(key[0]))}')
    return sides


def _outer_folds(
    trials: list[Trial],
    nested: NestedResult,
    *,
    subjects: list[str],
    sides: dict[SideKey, SideTallies],
    lags: tuple[float, ...],
) -> tuple[dict[float, list[ConfirmedFold]], dict[float, SideTallies]]:
    """Choose each outer subject's setting on its inner sides and score it on its own.

    Returns the folds by lag (lag 0: the causal stream) and every choice's tally pooled over
    the outer subjects, by lag (what a fixed choice would have scored: optimistic).
    """
    chosen = {f.subject: f.chosen for f in nested.folds}
    folds = {0.0: [causal_fold(trials, nested, s) for s in subjects]}
    per_choice: dict[float, SideTallies] = {}
    for lag in lags:
        folds[lag], per_choice[lag] = [], {}
        for outer in subjects:
            base = chosen[outer]
            alone = frozenset([outer])
            inner = {
                u: sides[without, u, base, lag] for without, u in inner_folds(subjects, alone)
            }
            setting = choose_confirmed(inner, lag)
            outer_side = sides[alone, outer, base, lag]
            folds[lag].append(
                ConfirmedFold(
                    outer,
                    base,
                    setting,
                    outer_side[setting.source, setting.blend],
                    outer_side[setting.source, 0.0],
                )
            )
            for choice, tally in outer_side.items():
                per_choice[lag][choice] = per_choice[lag].get(choice, StreamTally()) + tally
    return folds, per_choice


def table_lags(lags: tuple[float, ...], model_lag: Optional[float]) -> tuple[float, ...]:
    """Return the lags the table scores besides 0, in order: ``lags`` and the model's."""
    return tuple(sorted((set(lags) | {model_lag}) - {0.0, None}))


def study_steps(subjects: int, lags: tuple[float, ...], model_lag: Optional[float]) -> int:
    """Return how many jobs :func:`confirmed_study` runs at most (for progress).

    Fewer fits run where outer folds share a choice.
    """
    sides = subjects * subjects * len(table_lags(lags, model_lag))
    return 2 * (sides + (subjects if model_lag is not None else 0))


__all__ = [
    'CONFIRMED_BLENDS',
    'ConfirmedFold',
    'ConfirmedStudy',
    'StreamTally',
    'causal_fold',
    'choose_confirmed',
    'confirmed_study',
    'score_side',
    'study_steps',
    'table_lags',
]
