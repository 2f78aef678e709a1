# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The training report's nested-selection sections: sequence-wise and online, outer folds."""

from __future__ import annotations

from desk_ros.study.choice import EDIT_FLOOR, Grid, Tally
from desk_ros.study.selection import NestedResult
from desk_ros.study.sequence_selection import SequenceNested

__all__ = ['nested_lines', 'sequence_nested_lines']


def sequence_nested_lines(result: SequenceNested) -> list[str]:
    """Markdown lines: sequence-wise nested selection's outer folds and its candidates."""
    lines = [
        '',
        '## Sequence-wise nested selection',
        '',
        'Whole annotated segments. For each held-out subject every candidate is scored by '
        'leave-one-subject-out among the other subjects (each fit calibrated on its own '
        'training trials); the one with the best pooled inner accuracy is refit on all the '
        'other subjects and scored once on the held-out one. `decoded`: the same labels, each '
        "trial's segments then decoded in order by the task model of the other subjects "
        "(MiniRocket's probabilities are a softmax of ridge scores, not calibrated).",
        '',
        '| held-out subject | chosen on the other subjects | inner accuracy % | accuracy % '
        '| decoded % | segments |',
        '|---|---|---|---|---|---|',
    ]
    for f in result.folds:
        lines.append(
            f'| {f.subject} | {f.chosen.name} | {100 * f.inner:.1f} | {100 * f.accuracy:.1f} '
            f'| {100 * f.decoded:.1f} | {f.rows} |'
        )
    lines += [
        f'| **pooled** | | | **{100 * result.pooled():.1f}** | {100 * result.pooled(True):.1f} '
        f'| {sum(f.rows for f in result.folds)} |',
        '',
        'Each candidate by plain leave-one-subject-out (choosing among these on the same folds '
        'would report the best of them: optimistic):',
        '',
        '| candidate | accuracy % | decoded % |',
        '|---|---|---|',
    ]
    lines += [
        f'| {c.name} | {100 * raw:.1f} | {100 * decoded:.1f} |'
        for c, (raw, decoded) in result.per_candidate.items()
    ]
    lines += ['', f'Sequence-wise nested run: {result.seconds:.0f} s.']
    return lines


def nested_lines(result: NestedResult, grid: Grid) -> list[str]:
    """Markdown lines: nested selection's outer folds, families side by side, timings."""
    return (
        _fold_lines(result, grid)
        + _guard_lines(result)
        + _family_lines(result)
        + [
            '',
            f'Nested run: {result.seconds:.0f} s wall clock; fit and predict seconds are summed '
            "over fits (an ensemble reuses its members' fits).",
        ]
    )


def _fold_lines(result: NestedResult, grid: Grid) -> list[str]:
    """Markdown lines: how nested selection chooses, and each outer fold's choice and scores."""
    pooled, raw = result.pooled(), result.pooled('raw')
    features = dict.fromkeys(c.features for c in grid.candidates())
    lines = [
        '',
        '## Nested selection: what a new operator gets (headline)',
        '',
        'For each held-out subject, every setting below is scored by leave-one-subject-out '
        'among the other subjects only (inner folds; classifier, calibration and task model '
        'learned without the inner and the outer subject); the setting ranked first there is '
        'refit on all the other subjects and scored once on the held-out one. Eligible: the '
        'settings whose decoder cost no inner subject frame accuracy (against the same '
        'classifier alone, which always is). Ranking among them: frame accuracy among the '
        f'settings whose edit score reaches {EDIT_FLOOR:g}, else edit score. Grid: features '
        f'{", ".join(features)}; families '
        f'{", ".join(grid.families)}'
        + (' and the mean of each two' if grid.ensembles else '')
        + f'; decoder exponent w {", ".join(f"{w:g}" for w in grid.weights)}; expected '
        f'durations x {", ".join(f"{d:g}" for d in grid.duration_scales)} of the annotated '
        'means; blend (share of the decoded probabilities in the published ones, 0 = the '
        'classifier alone) '
        f'{", ".join(f"{b:g}" for b in grid.blends)}. `raw` is the chosen classifier alone.',
        '',
        '| held-out subject | chosen on the other subjects | inner frame accuracy % / edit '
        '| raw % | decoded % | decoded - raw | edit score |',
        '|---|---|---|---|---|---|---|',
    ]
    for f in result.folds:
        lines.append(
            f'| {f.subject} | {f.chosen.name} | {f.inner.accuracy:.1f} / {f.inner.edit:.1f} '
            f'| {f.raw.accuracy:.1f} | {f.decoded.accuracy:.1f} '
            f'| {f.decoded.accuracy - f.raw.accuracy:+.1f} | {f.decoded.edit:.1f} |'
        )
    lines.append(
        f'| **pooled** | | | {raw.accuracy:.1f} | **{pooled.accuracy:.1f}** '
        f'| {pooled.accuracy - raw.accuracy:+.1f} | {pooled.edit:.1f} |'
    )
    without = [f for f in result.folds if f.subject != 'S6']
    if len(without) < len(result.folds):
        total = sum((f.decoded for f in without), Tally())
        lines += [
            '',
            f'S6 stays in the pool; without it the pooled decoded frame accuracy is '
            f"{total.accuracy:.1f} %. S6 annotates another way (the README's online-study "
            'remarks: longer gaps between segments, surgemes starting earlier).',
        ]
    return lines


def _guard_lines(result: NestedResult) -> list[str]:
    """Markdown lines: the choice without the eligibility guard, and on the reporting folds."""
    unguarded = result.unguarded
    decoded_u, raw_u = (
        sum((getattr(f, k) for f in unguarded), Tally()) for k in ('decoded', 'raw')
    )
    lines = [
        '',
        'Without the eligibility guard (the ranking alone, on the same tallies): frame accuracy '
        f'{decoded_u.accuracy:.1f} % decoded, {raw_u.accuracy:.1f} % raw, edit score '
        f'{decoded_u.edit:.1f}; decoded >= raw on '
        f'{sum(f.decoded.accuracy >= f.raw.accuracy for f in unguarded)} of {len(unguarded)} '
        'subjects.',
    ]
    best = result.optimistic_tally
    lines += [
        '',
        f'Chosen on the reporting folds instead (the best setting on the held-out subjects '
        f'themselves, optimistic by construction): {result.optimistic.name}, frame accuracy '
        f'{best.accuracy:.1f} %, edit score {best.edit:.1f}.',
    ]
    return lines


def _family_lines(result: NestedResult) -> list[str]:
    """Markdown lines: each family under the same nested procedure, restricted to its own."""
    lines = [
        '',
        'Families side by side, each under the same nested procedure with the choice '
        'restricted to its settings:',
        '',
        '| family | decoded % | edit score | raw % | decoded >= raw on | fit and predict, s |',
        '|---|---|---|---|---|---|',
    ]
    for families, folds in result.by_family.items():
        decoded = sum((f.decoded for f in folds), Tally())
        raw = sum((f.raw for f in folds), Tally())
        wins = sum(f.decoded.accuracy >= f.raw.accuracy for f in folds)
        seconds = sum(result.fit_seconds[name] for name in families)
        lines.append(
            f'| {" + ".join(families)} | {decoded.accuracy:.1f} | {decoded.edit:.1f} '
            f'| {raw.accuracy:.1f} '
            f'| {wins} of {len(folds)} subjects | {seconds:.0f} |'
        )
    return lines
