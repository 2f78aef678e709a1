# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What nested selection chooses among, what it scores, and the rules by which it chooses.

A :class:`Grid` spans the :class:`Setting` s (members, decoder exponent, blend, expected
durations); a :class:`Tally` is what one setting scored on one fold. The rules: a setting's
decoder must cost no fold frame accuracy (:func:`never_worse`), and among those the ranking is
frame accuracy among the settings reaching :data:`EDIT_FLOOR`, else edit score
(:func:`preference`); :func:`choose` applies them to every outer subject
(:mod:`desk_ros.study.selection` runs the fits).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field, replace
import itertools
from typing import Optional

import numpy as np

from desk_ros.core.features import FeatureSpec
from desk_ros.core.scoring import edit_score
from desk_ros.study.augment import Augmentation
from desk_ros.study.errors import StudyError
from desk_ros.study.names import SERIES_CLASSIFIERS, takes_series

__all__ = [
    'Candidate',
    'EDIT_FLOOR',
    'Grid',
    'OuterFold',
    'SequenceCandidate',
    'SequenceGrid',
    'Setting',
    'Tally',
    'TallyKey',
    'best',
    'check_model_holdout',
    'choose',
    'held_out_sets',
    'inner_folds',
    'loso',
    'never_worse',
    'preference',
]

# the edit score a setting must reach on the inner folds to be chosen for its frame accuracy:
# below it the published labels fragment (raw classifier labels score 45-60)
EDIT_FLOOR = 85.0


@dataclass(frozen=True)
class Candidate:
    """What one fit needs: a named feature choice, a classifier family, its training trials.

    ``mirrored``: the training trials are joined by their mirrored copies (the other transfer
    direction, :func:`desk_ros.study.augment.mirrored`).
    """

    features: str
    family: str
    mirrored: bool = False

    @property
    def name(self) -> str:
        return f'{self.family}, {self.features}' + (', mirrored' if self.mirrored else '')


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
    def mirrored(self) -> bool:
        """Whether the members trained with mirrored copies (they all do, or none)."""
        return self.members[0].mirrored

    @property
    def name(self) -> str:
        return (
            f'{self.family}, {self.features}, '
            + ('mirrored, ' if self.mirrored else '')
            + f'w={self.weight:g}, durations x{self.duration_scale:g}, blend={self.blend:g}'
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
    # each candidate with its training trials as recorded (False) and/or with their mirrored
    # copies (True): (False, True) lets the inner folds choose
    mirrored: tuple[bool, ...] = (False,)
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
            Candidate(f, c, m)
            for m in self.mirrored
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
                and a.mirrored == b.mirrored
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


def held_out_sets(subjects: list[str]) -> list[frozenset]:
    """Return every subject and every pair of subjects: what nested selection fits without.

    A fit without {a, b} serves two inner folds (outer a with inner b, outer b with inner a);
    a fit without {a} scores the outer fold of a.
    """
    return [frozenset([s]) for s in subjects] + [
        frozenset(p) for p in itertools.combinations(subjects, 2)
    ]


def inner_folds(subjects: Iterable[str], held_out: frozenset) -> list[tuple[frozenset, str]]:
    """Return the leave-one-subject-out folds among the subjects outside ``held_out``.

    Each is (the fit's held-out subjects, the subject it scores): the fold of ``u`` is the fit
    without ``held_out`` and ``u``, scored on ``u``.
    """
    return [(held_out | {u}, u) for u in subjects if u not in held_out]


def check_model_holdout(held_out: frozenset) -> None:
    """Refuse a model whose setting nested selection chooses if it leaves out two subjects.

    The setting is ranked on fits without the held-out subject and one more (pairs at most,
    :func:`held_out_sets`), so one subject is the most it can leave out.
    """
    if len(held_out) > 1:
        raise StudyError(
            f'a model chosen by nested selection can leave out one subject, not {len(held_out)}'
        )


@dataclass
class OuterFold:
    """One held-out subject: the setting its inner folds chose and what it scored."""

    subject: str
    chosen: Setting
    inner: Tally  # the chosen setting on the inner folds
    decoded: Tally  # the chosen setting on the held-out subject
    raw: Tally  # the chosen members without the decoder (blend 0) on the held-out subject


def preference(tally: Tally) -> tuple[float, float]:
    """Rank a setting: frame accuracy if its edit score reaches EDIT_FLOOR, else edit score."""
    meets = tally.edit >= EDIT_FLOOR
    return (meets, tally.accuracy if meets else tally.edit)


def never_worse(
    tallies: dict[TallyKey, Tally], setting: Setting, *, subjects: list[str], held_out: frozenset
) -> bool:
    """Return whether ``setting``'s decoder costs no subject outside ``held_out`` frame accuracy.

    Each subject's fold (the fit without ``held_out`` and it) is compared with the same
    members' classifier alone (blend 0).
    """
    raw = replace(setting, blend=0.0)
    return all(
        tallies[without, u, setting].accuracy >= tallies[without, u, raw].accuracy
        for without, u in inner_folds(subjects, held_out)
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
    pooled = loso(tallies, settings, subjects=subjects, held_out=held_out)
    if guarded:
        settings = [
            s for s in settings if never_worse(tallies, s, subjects=subjects, held_out=held_out)
        ]
    return max(settings, key=lambda s: preference(pooled[s]))


def choose(
    tallies: dict[TallyKey, Tally],
    settings: list[Setting],
    *,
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
                loso(tallies, [chosen], subjects=subjects, held_out=alone)[chosen],
                tallies[alone, outer, chosen],
                tallies[alone, outer, replace(chosen, blend=0.0)],
            )
        )
    return folds


def loso(
    tallies: dict[TallyKey, Tally],
    settings: list[Setting],
    *,
    subjects: list[str],
    held_out: frozenset,
) -> dict[Setting, Tally]:
    """Pool each setting's leave-one-subject-out folds over the subjects outside ``held_out``.

    The fold of subject ``u`` is the fit without ``held_out`` and ``u``, scored on ``u``.
    """
    return {
        setting: sum(
            (tallies[without, u, setting] for without, u in inner_folds(subjects, held_out)),
            Tally(),
        )
        for setting in settings
    }


@dataclass(frozen=True)
class SequenceCandidate:
    """A feature choice (a key of the features dict) and the families whose mean is taken."""

    features: str
    families: tuple[str, ...]

    @property
    def name(self) -> str:
        return f'{" + ".join(self.families)}, {self.features}'


@dataclass(frozen=True)
class SequenceGrid:
    """What sequence-wise nested selection chooses among."""

    features: dict[str, dict]  # name -> FeatureSpec keyword arguments without calibration
    candidates: tuple[SequenceCandidate, ...]

    def __post_init__(self):
        for c in self.candidates:
            if c.features not in self.features:
                raise StudyError(f'{c.name}: no feature choice {c.features!r}')
            spec = FeatureSpec(**self.features[c.features])
            if spec.variant != 'raw' or spec.include_duration:
                if any(takes_series(f) for f in c.families):
                    raise StudyError(
                        f'{c.name}: {", ".join(SERIES_CLASSIFIERS)} take raw rows without duration'
                    )

    def members(self) -> list[tuple[str, str]]:
        """Return each (features, family) that some candidate needs a fit of."""
        return sorted({(c.features, f) for c in self.candidates for f in c.families})

    def steps(self, subjects: list[str]) -> int:
        """How many fits :func:`nested_sequence` runs for ``subjects`` (for progress)."""
        return len(held_out_sets(subjects)) * len(self.members())
