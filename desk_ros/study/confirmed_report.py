# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The training report's section on confirmed labels: the accuracy-latency table."""

from __future__ import annotations

from desk_ros.study.confirmed_selection import CONFIRMED_BLENDS, ConfirmedStudy

__all__ = ['confirmed_lines']


def confirmed_lines(study: ConfirmedStudy) -> list[str]:
    """Markdown lines: each lag's outer folds, pooled and per subject, and what each chose."""
    subjects = [f.subject for f in study.folds[0.0]]
    lines = [
        '',
        '## Confirmed labels: accuracy against waiting (nested)',
        '',
        'A confirmed label is the label of the frame `lag` seconds back. On each outer fold of '
        'nested selection it builds on the causal setting that fold chose: the same classifier '
        'trained on the label `lag` back (the lagged classifier), the fixed-lag smoother over '
        'the task model starting from the causal or the lagged classifier, and its blend with '
        "that classifier's own probabilities (smoothed share "
        f'{", ".join(f"{b:g}" for b in CONFIRMED_BLENDS)}); source and blend are chosen on '
        'the inner folds by the causal rules (never worse than the source classifier alone on '
        'an inner fold, frame accuracy among those reaching the edit floor) and scored once on '
        'the held-out subject. Lag 0 is the causal stream itself. Frames of the last `lag` '
        'seconds of a trial are confirmed by no frame and left out at that lag. Cells: decoded '
        '(the chosen setting) / raw (its source classifier alone) frame accuracy, %; edit and '
        'segment F1@50 of the decoded labels, means over trials; end-event delay: from an '
        "annotated end to the publication of the next segment's first frame (a confirmed frame "
        'is published `lag` after its stamp), median over segments matched at 50 % IoU.',
        '',
        '| lag, s | pooled | '
        + ' | '.join(subjects)
        + ' | edit | F1@50 | end-event delay, s | chosen (source, smoothed share) |',
        '|---' * (len(subjects) + 6) + '|',
    ]
    for lag in study.lags:
        folds = study.folds[lag]
        decoded, raw = study.pooled(lag), study.pooled(lag, 'raw')
        cells = ' | '.join(f'{f.decoded.accuracy:.1f} / {f.raw.accuracy:.1f}' for f in folds)
        chosen = ', '.join(f'{f.subject} {f.chosen.source} {f.chosen.blend:g}' for f in folds)
        lines.append(
            f'| {lag:g} | {decoded.accuracy:.1f} / {raw.accuracy:.1f} | {cells} | '
            f'{decoded.edit:.1f} | {decoded.f1:.1f} | {decoded.delay:.2f} | {chosen} |'
        )
    worse = [
        f'{f.subject} at {lag:g} s'
        for lag in study.lags
        for f in study.folds[lag]
        if f.decoded.accuracy < f.raw.accuracy
    ]
    lines += [
        '',
        'Decoded below raw on: ' + (', '.join(worse) if worse else 'no subject at any lag') + '.',
    ]
    lines += _fixed_choice_lines(study)
    if study.model_setting is not None:
        lines += [
            '',
            f'The model confirms {study.model_setting.describe()} (chosen by '
            'leave-one-subject-out on its training subjects).',
        ]
    lines += ['', f'Confirmed-label runs: {study.seconds:.0f} s.']
    return lines


def _fixed_choice_lines(study: ConfirmedStudy) -> list[str]:
    """Markdown lines: the best fixed choice per lag, read off the reporting folds."""
    lines = []
    if study.per_choice:
        lines += [
            '',
            'Chosen on the reporting folds instead (one fixed source and share for every outer '
            'fold, the best pooled there; optimistic by construction: roughly what choosing '
            'better could give this family):',
            '',
        ]
        for lag, choices in study.per_choice.items():
            (source, share), tally = max(choices.items(), key=lambda item: item[1].accuracy)
            lines.append(
                f'- {lag:g} s: {source} {share:g}: {tally.accuracy:.1f} %, edit '
                f'{tally.edit:.1f}, F1@50 {tally.f1:.1f}'
            )
    return lines
