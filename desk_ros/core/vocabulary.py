# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The classes a model recognises: DESK's seven surgemes, or whatever labels a lab annotates.

A :class:`Vocabulary` is an ordered tuple of class labels (any strings, two or more) with
optional human names. DESK's readers use :data:`DESK`; every other source takes its classes
from the labels its annotations use (:meth:`Vocabulary.from_labels`), in natural order, so
``S2`` comes before ``S10``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import re
from typing import Iterable, Mapping, Optional

from desk_ros.core.errors import CoreError

__all__ = [
    'DESK',
    'DESK_NAMES',
    'DESK_SURGEMES',
    'MAX_CLASSES',
    'MAX_LABEL_LENGTH',
    'Vocabulary',
    'label_problem',
    'natural_key',
]

DESK_SURGEMES = ('S1', 'S2', 'S3', 'S4', 'S5', 'S6', 'S7')
DESK_NAMES = {
    'S1': 'approach peg',
    'S2': 'align and grasp',
    'S3': 'lift peg',
    'S4': 'get together',
    'S5': 'exchange',
    'S6': 'approach pole',
    'S7': 'align and place',
}
MAX_CLASSES = 64
MAX_LABEL_LENGTH = 200
_DIGITS = re.compile(r'(\d+)')


def label_problem(label: object) -> Optional[str]:
    """Return why ``label`` cannot name a class (None if it can).

    Labels travel in a comma-separated layout label and in CSV files, so they hold no comma,
    quote or line break, and no white space at either end.
    """
    if not isinstance(label, str) or not label:
        return 'a label must be a non-empty string'
    if len(label) > MAX_LABEL_LENGTH:
        return f'a label is at most {MAX_LABEL_LENGTH} characters'
    if label != label.strip():
        return f'label {label!r} has white space at an end'
    bad = sorted({c for c in label if c in ',"\n\r'})
    if bad:
        return f'label {label!r} holds {", ".join(map(repr, bad))}'
    return None


def natural_key(label: str) -> tuple:
    """Sort key that orders the digits in a label by value: S2 before S10."""
    return tuple(int(p) if p.isdigit() else p for p in _DIGITS.split(label))


@dataclass(frozen=True)
class Vocabulary:
    """Class labels in model order, and their human names (a label is its own name if unnamed).

    ``gripper_ends``: labels whose segments end with a gripper event, ``grasp`` or ``release``
    (``annotate check`` times the annotations against them; learned from the data if none).
    """

    classes: tuple[str, ...]
    names: Mapping[str, str] = field(default_factory=dict)
    gripper_ends: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self):
        if not 2 <= len(self.classes) <= MAX_CLASSES:
            raise CoreError(
                f'a vocabulary needs 2 to {MAX_CLASSES} classes, got {len(self.classes)}'
                + (f' ({", ".join(self.classes)})' if self.classes else '')
            )
        for label in self.classes:
            problem = label_problem(label)
            if problem:
                raise CoreError(problem)
        if len(set(self.classes)) != len(self.classes):
            raise CoreError(f'a class is named twice in {list(self.classes)}')
        unknown = sorted(set(self.names) - set(self.classes))
        if unknown:
            raise CoreError(f'names given for labels not in the vocabulary: {unknown}')
        unknown = sorted(set(self.gripper_ends) - set(self.classes))
        if unknown:
            raise CoreError(f'gripper events given for labels not in the vocabulary: {unknown}')
        odd = sorted(set(self.gripper_ends.values()) - {'grasp', 'release'})
        if odd:
            raise CoreError(f'a gripper event is grasp or release, not {", ".join(odd)}')

    @classmethod
    def from_labels(
        cls, labels: Iterable[str], names: Optional[Mapping[str, str]] = None
    ) -> 'Vocabulary':
        """Return the vocabulary of the labels used, in natural order."""
        classes = tuple(sorted(set(labels), key=natural_key))
        return cls(classes, {k: v for k, v in (names or {}).items() if k in classes})

    def __len__(self) -> int:
        return len(self.classes)

    def index(self, label: str) -> int:
        """Return the class index of ``label``; raise CoreError naming the vocabulary."""
        try:
            return self.classes.index(label)
        except ValueError:
            raise CoreError(
                f'unknown label {label!r} (the vocabulary is {", ".join(self.classes)})'
            ) from None

    def name(self, label: str) -> str:
        """Return a label's human name (the label itself when it has none)."""
        return self.names.get(label, label)


DESK = Vocabulary(DESK_SURGEMES, DESK_NAMES)
