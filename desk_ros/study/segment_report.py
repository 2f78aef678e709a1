# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The training report's segment-event section: events, confidence gate, failure prediction."""

from __future__ import annotations

from desk_ros.core.scoring import RETRY_WITHIN, SegmentTally
from desk_ros.core.segments import LOOK_AHEAD_S
from desk_ros.study.segment_study import (
    CATCH_SECONDS,
    GATE_ACCURACY_MARGIN,
    GATE_LEVELS,
    OutcomeRecord,
    SegmentStudy,
    outcome_auroc,
)

__all__ = ['segment_lines']


def segment_lines(study: SegmentStudy) -> list[str]:
    """Markdown lines: segment events, the confidence gate and failure prediction, by subject."""
    return (
        _event_lines(study)
        + _gate_lines(study)
        + _outcome_lines(study)
        + _catch_lines([r for r in study.events if r.failed])
    )


def _event_lines(study: SegmentStudy) -> list[str]:
    """Markdown lines: the pooled segment scores, ungated and gated, and how they are measured."""
    lines = [
        '',
        '## Segment events and their outcome, on unseen operators',
        '',
        "On the outer folds of nested selection: each held-out subject's frames are published "
        'in the setting its inner folds chose, by the fits without it, and turned into segment '
        "events as the node does. The confidence gate's per-class thresholds are chosen on "
        f'the inner folds (coordinate ascent over {", ".join(f"{v:g}" for v in GATE_LEVELS)} on '
        'the pooled segment F1@50, among thresholds keeping inner frame accuracy within '
        f'{GATE_ACCURACY_MARGIN:g} point of the ungated labels). Segment F1@k: a recognised '
        'segment is a hit when its IoU with an unmatched annotated segment of the same surgeme '
        'reaches k %, IoU measured on the annotated time (as frame scores leave out frames no '
        'segment covers); `F1@50, all time` counts unannotated stretches too. Errors and delays '
        'are medians over the matches at 50 %; delay = end event issued - annotated end.',
        '',
        '| labels | frame accuracy % | edit | F1@10 | F1@25 | F1@50 | F1@50, all time '
        '| precision / recall @50 | start error, s | end error, s | end-event delay, s |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for gate in ('ungated', 'gated'):
        f, s = study.pooled_frames(gate), study.pooled_segments(gate)
        lines.append(
            f'| {gate} | {f.accuracy:.1f} | {f.edit:.1f} | {s.f1(0.1):.1f} | {s.f1(0.25):.1f} '
            f'| **{s.f1():.1f}** | {s.wall_f1():.1f} | {s.precision():.1f} / {s.recall():.1f} '
            f'| {s.median(s.start_errors, True):.2f} | {s.median(s.end_errors, True):.2f} '
            f'| {s.median(s.delays):.2f} |'
        )
    return lines


def _gate_lines(study: SegmentStudy) -> list[str]:
    """Markdown lines: each held-out subject's gate thresholds and what the gate changes."""
    lines = [
        '',
        '| held-out subject | gate thresholds (S1..S7) | frame accuracy %, ungated -> gated '
        '| F1@50, ungated -> gated | failure alarm threshold |',
        '|---|---|---|---|---|',
    ]
    for s in study.subjects:
        lines.append(
            f'| {s.subject} | {" ".join(f"{t:g}" for t in s.thresholds)} '
            f'| {s.frames["ungated"].accuracy:.1f} -> {s.frames["gated"].accuracy:.1f} '
            f'| {s.segments["ungated"].f1():.1f} -> {s.segments["gated"].f1():.1f} '
            f'| {s.outcome_threshold:.2f} |'
        )
    others = [s for s in study.subjects if s.subject != 'S6']
    if len(others) < len(study.subjects):
        total = sum((s.segments['ungated'] for s in others), SegmentTally())
        lines += ['', f'Without S6 (its annotation convention), ungated F1@50 {total.f1():.1f}.']
    return lines


def _outcome_lines(study: SegmentStudy) -> list[str]:
    """Markdown lines: failure prediction per surgeme, the outcome model against the retry rule."""
    lines = [
        '',
        'Failure prediction: a logistic model over the kinematics of the attempt and of the '
        f'{LOOK_AHEAD_S:g} s after it (features standardised per surgeme; alarm threshold '
        'chosen by leave-one-subject-out among the training subjects), learned without the '
        "held-out subject. `annotated`: scored on the held-out subject's annotated attempts "
        '(true boundaries); `recognised`: on its recognised segments matched to an annotated '
        'attempt at IoU 50 % (ungated labels), with the outcome event\'s time. Baseline: "a '
        f'retry of the same surgeme follows" within the next {RETRY_WITHIN} segments '
        '(annotated: known from the annotations, an upper bound; recognised: from the '
        'recognised segments, known when the retry starts).',
        '',
        '| surgeme | attempts / failed (annotated) | AUROC learned | AUROC baseline '
        '| recognised / failed | AUROC learned | AUROC baseline | learned precision / recall '
        '| failures caught within 2 s: learned, baseline |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for k, name in enumerate(study.classes):
        a = [r for r in study.annotated if r.kind == k]
        e = [r for r in study.events if r.kind == k]
        if not a:
            continue
        lines.append(
            f'| {name} | {len(a)} / {sum(r.failed for r in a)} | {_auc(a, "probability")} '
            f'| {_auc(a, "retry")} | {len(e)} / {sum(r.failed for r in e)} '
            f'| {_auc(e, "probability")} | {_auc(e, "retry")} | {_alarms(e)} '
            f'| {_caught(e, 2.0)} |'
        )
    a, e = study.annotated, study.events
    lines.append(
        f'| all | {len(a)} / {sum(r.failed for r in a)} | {_auc(a, "probability")} '
        f'| {_auc(a, "retry")} | {len(e)} / {sum(r.failed for r in e)} '
        f'| {_auc(e, "probability")} | {_auc(e, "retry")} | {_alarms(e)} '
        f'| {_caught(e, 2.0)} |'
    )
    return lines


def _catch_lines(failed: list[OutcomeRecord]) -> list[str]:
    """Markdown lines: the recognised failed attempts each alarm catches, by time after the end."""
    lines = [
        '',
        'Recognised failed attempts caught by time after the annotated end (learned: outcome '
        'event at or above the threshold; baseline: recognised retry started; either: the '
        'first of the two):',
        '',
        '| within | ' + ' | '.join(f'{t:g} s' for t in CATCH_SECONDS) + ' |',
        '|---|' + '---|' * len(CATCH_SECONDS),
    ]
    for name, caught in (
        ('learned', lambda r, t: r.alarm and r.delay <= t),
        ('baseline', lambda r, t: r.retry_delay <= t),
        ('either', lambda r, t: (r.alarm and r.delay <= t) or r.retry_delay <= t),
    ):
        lines.append(
            f'| {name} | '
            + ' | '.join(
                f'{sum(caught(r, t) for r in failed)} of {len(failed)}' for t in CATCH_SECONDS
            )
            + ' |'
        )
    return lines


def _auc(records: list[OutcomeRecord], score: str) -> str:
    value = outcome_auroc(records, lambda r: float(getattr(r, score)))
    return 'n/a' if value != value else f'{value:.2f}'


def _alarms(records: list[OutcomeRecord]) -> str:
    alarms = [r.alarm for r in records]
    hits = sum(a and r.failed for a, r in zip(alarms, records, strict=True))
    failed = sum(r.failed for r in records)
    precision = f'{100 * hits / sum(alarms):.0f}' if any(alarms) else 'n/a'
    recall = f'{100 * hits / failed:.0f}' if failed else 'n/a'
    return f'{precision} / {recall} %'


def _caught(records: list[OutcomeRecord], seconds: float) -> str:
    failed = [r for r in records if r.failed]
    if not failed:
        return 'n/a'
    learned = sum(r.alarm and r.delay <= seconds for r in failed)
    baseline = sum(r.retry_delay <= seconds for r in failed)
    return f'{learned}, {baseline} of {len(failed)}'
