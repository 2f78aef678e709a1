# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What a held-out fold is: an operator (leave-one-subject-out), or a trial when there is one.

Every experiment of the study groups its folds by ``Trial.subject``. With one operator there is
no operator to hold out, so :func:`fold_groups` gives each trial a group of its own (its
``subject`` becomes ``<subject>_<trial>``): leave-one-trial-out, which flatters a new operator
(the same person's other trials trained the model), and the report says so.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

from desk_ros.core.trial import Trial
from desk_ros.study.errors import StudyError

__all__ = ['FOLD_CHOICES', 'FoldUnit', 'Folds', 'fold_groups']

FoldUnit = Literal['auto', 'subject', 'trial']
FOLD_CHOICES: tuple[FoldUnit, ...] = ('auto', 'subject', 'trial')


@dataclass(frozen=True)
class Folds:
    """The trials as the study groups them, and what one held-out group is."""

    trials: list[Trial]
    unit: Literal['subject', 'trial']
    note: str  # what the folds are, in a sentence for the report ('' for operators)

    @property
    def subjects(self) -> list[str]:
        """The held-out groups, sorted (none when there is one: nothing to hold out)."""
        subjects = sorted({t.subject for t in self.trials})
        return subjects if len(subjects) > 1 else []

    @property
    def held_out(self) -> str:
        """Who a held-out figure stands for."""
        return 'a new operator' if self.unit == 'subject' else 'a new trial of the same operator'


def fold_groups(trials: list[Trial], unit: FoldUnit = 'auto') -> Folds:
    """Return ``trials`` grouped by operator or by trial (``auto``: by trial if one operator)."""
    if unit not in FOLD_CHOICES:
        raise StudyError(f'unknown fold unit {unit!r}; known: {", ".join(FOLD_CHOICES)}')
    subjects = sorted({t.subject for t in trials})
    by_trial = unit == 'trial' or (unit == 'auto' and len(subjects) == 1 and len(trials) > 1)
    if not by_trial:
        return Folds(list(trials), 'subject', '')
    note = (
        f'folds: {"one operator" if len(subjects) == 1 else "operators"} '
        f'({", ".join(subjects)}), so each fold holds one trial out (leave-one-trial-out; a '
        '"subject" of this report is `<operator>_<trial>`): the same operator\'s other trials '
        'trained the model, which flatters a new operator'
    )
    grouped = [replace(t, subject=f'{t.subject}_{t.trial}') for t in trials]
    return Folds(grouped, 'trial', note)
