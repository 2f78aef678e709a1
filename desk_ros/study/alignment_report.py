# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The report's section on training labels aligned to the gripper: per operator and pooled."""

from __future__ import annotations

from desk_ros.study.alignment_study import (
    ALIGNED,
    ANNOTATED,
    NESTED_SCHEMES,
    SCHEMES,
    AlignmentStudy,
)
from desk_ros.study.experiments import FoldResult, pooled_accuracy

__all__ = ['COLUMNS', 'alignment_lines', 'nested_lines']

# the table's columns, in reading order: the baseline, then what aligning the training does
COLUMNS = (
    (ANNOTATED, ANNOTATED),
    (ALIGNED, ANNOTATED),
    (ANNOTATED, ALIGNED),
    (ALIGNED, ALIGNED),
)


def _pooled(results: list[FoldResult]) -> str:
    if not results:
        return '–'
    return f'{100 * pooled_accuracy(results):.1f}'


def alignment_lines(results: list[FoldResult], study: AlignmentStudy) -> list[str]:
    """Markdown lines: each classifier's table, operators down, the four schemes across; nested."""
    lines = [
        '',
        '## Training labels aligned to the gripper (alignment)',
        '',
        'Leave-one-subject-out (a fold holds out an operator, or a trial where the data has '
        'one operator), online rows. For each held-out operator the markers (annotated '
        'ends a gripper event marks) are learned from the training operators alone; every '
        "trial's offset is the median over its marked ends of gripper event − annotated end, "
        'from its own annotations and kinematics, never from a prediction. `trained aligned`: '
        "the training operators' segments moved by their trials' offsets; `scored as "
        "annotated`: the held-out operator's labels as drawn (what a new operator's annotated "
        'data measures); `scored aligned`: moved to its own gripper events. Accuracy (%), '
        "pooled over the held-out frames; the offset is the held-out operator's median trial "
        'offset (s).',
        '',
    ]
    by_subject = {f.subject: f for f in study.folds}
    for classifier in sorted({r.classifier for r in results}):
        mine = [r for r in results if r.classifier == classifier]
        lines += [
            f'{classifier}:',
            '',
            '| held out | offset s | markers | '
            + ' | '.join(f'trained {t}, scored {s}' for t, s in COLUMNS)
            + ' |',
            '|---|---|---|' + '---|' * len(COLUMNS),
        ]
        for subject in sorted({str(r.fold) for r in mine}):
            fold = by_subject[subject]
            offset = fold.held_out_offset
            cells = [
                _pooled([r for r in mine if str(r.fold) == subject and r.scheme == SCHEMES[c]])
                for c in COLUMNS
            ]
            lines.append(
                f'| {subject} | {"n/a" if offset is None else f"{offset:+.2f}"} | '
                f'{", ".join(map(str, fold.markers)) or "none"} | ' + ' | '.join(cells) + ' |'
            )
        pooled = [_pooled([r for r in mine if r.scheme == SCHEMES[c]]) for c in COLUMNS]
        lines += ['| pooled | | | ' + ' | '.join(pooled) + ' |', '']
    return lines + nested_lines(results, study)


def nested_lines(results: list[FoldResult], study: AlignmentStudy) -> list[str]:
    """Markdown lines: per outer operator, the inner figures, the choice and its outer scores."""
    nested = [r for r in results if r.scheme in NESTED_SCHEMES.values()]
    lines = [
        f'Nested ({study.nested_classifier}): for each held-out operator, whether to align is '
        'chosen by leave-one-subject-out among its training operators, scored as annotated '
        "(each inner fold's markers learned without its held-out operator; a tie keeps the "
        'labels as annotated); the choice is then scored on the held-out operator.',
        '',
        '| held out | inner, trained as annotated | inner, trained aligned | chosen | '
        'scored as annotated | scored aligned |',
        '|---|---|---|---|---|---|',
    ]
    for fold in study.folds:
        subject = fold.subject
        inner = [f'{100 * study.inner[subject, t]:.1f}' for t in (ANNOTATED, ALIGNED)]
        mine = [r for r in nested if str(r.fold) == subject]
        outer = [
            _pooled([r for r in mine if r.scheme == NESTED_SCHEMES[s]])
            for s in (ANNOTATED, ALIGNED)
        ]
        lines.append(
            f'| {subject} | '
            + ' | '.join(inner)
            + f' | {study.chosen[subject]} | '
            + ' | '.join(outer)
            + ' |'
        )
    pooled = [
        _pooled([r for r in nested if r.scheme == NESTED_SCHEMES[s]]) for s in (ANNOTATED, ALIGNED)
    ]
    return lines + ['| pooled | | | | ' + ' | '.join(pooled) + ' |', '']
