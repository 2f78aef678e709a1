# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The training report: markdown, CSV and PNG figures in one folder."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from desk_ros.io.plots import plot_confusion_matrix  # noqa: E402
from desk_ros.study.alignment_report import alignment_lines
from desk_ros.study.alignment_study import AlignmentStudy, is_alignment
from desk_ros.study.choice import Grid
from desk_ros.study.confirmed_report import confirmed_lines
from desk_ros.study.confirmed_selection import ConfirmedStudy
from desk_ros.study.experiments import (  # noqa: E402
    CALIBRATIONS,
    MIRRORED,
    TARGET_ONLY,
    FoldResult,
    pooled_accuracy,
    summarise,
)
from desk_ros.study.nested_report import nested_lines, sequence_nested_lines
from desk_ros.study.online_study import StudyResult, study_table  # noqa: E402
from desk_ros.study.segment_report import segment_lines
from desk_ros.study.segment_study import (  # noqa: E402
    SegmentStudy,
)
from desk_ros.study.selection import NestedResult
from desk_ros.study.sequence_selection import SequenceNested  # noqa: E402

__all__ = [
    'ReportContext',
    'accuracy_table',
    'confusion_lines',
    'decoding_lines',
    'feature_lines',
    'headline_lines',
    'is_transfer',
    'plot_confusion',
    'plot_transfer',
    'transfer_curves',
    'transfer_lines',
    'transfer_verdicts',
    'write_csv',
    'write_report',
]


def write_csv(results: list[FoldResult], path: Path) -> None:
    """One row per fold."""
    with open(path, 'w', newline='', encoding='utf-8') as out:
        writer = csv.writer(out)
        writer.writerow(
            ['protocol', 'classifier', 'scheme', 'fold', 'split', 'accuracy', 'n_train', 'n_test']
        )
        for r in results:
            writer.writerow(
                [
                    r.row_kind,
                    r.classifier,
                    r.scheme,
                    r.fold,
                    r.split,
                    f'{r.accuracy:.4f}',
                    r.n_train,
                    r.n_test,
                ]
            )


def accuracy_table(results: list[FoldResult]) -> list[str]:
    """Markdown lines: classifiers down, protocol and scheme across (the study's Table 1)."""
    table = summarise(results)
    columns = sorted({(p, s) for p, _, s in table if not (is_transfer(s) or is_alignment(s))})
    classifiers = sorted({c for _, c, _ in table})
    lines = [
        '| classifier | ' + ' | '.join(f'{p}, {s}' for p, s in columns) + ' |',
        '|---|' + '---|' * len(columns),
    ]
    for clf in classifiers:
        cells = []
        for row_kind, scheme in columns:
            entry = table.get((row_kind, clf, scheme))
            if entry is None:
                cells.append('–')
            elif scheme.startswith('random'):
                cells.append(f'{100 * entry["mean"]:.1f} ± {100 * entry["std"]:.1f}')
            else:
                cells.append(
                    f'{100 * entry["pooled"]:.1f} (per subject {100 * entry["mean"]:.1f} ± '
                    f'{100 * entry["std"]:.1f})'
                )
        lines.append(f'| {clf} | ' + ' | '.join(cells) + ' |')
    return lines


def plot_confusion(
    result_group: list[FoldResult], classes: tuple[str, ...], *, title: str, path: Path
) -> None:
    """Row-normalised confusion matrix pooled over folds."""
    plot_confusion_matrix(
        np.concatenate([r.y_true for r in result_group]),
        np.concatenate([r.y_pred for r in result_group]),
        classes=classes,
        title=title,
        path=path,
    )


def is_transfer(scheme: str) -> bool:
    """Whether ``scheme`` is one of the transfer sweep's."""
    return scheme in (*CALIBRATIONS.values(), TARGET_ONLY)


def transfer_curves(
    results: list[FoldResult],
) -> dict[tuple[str, str, str], list[tuple[float, float, float]]]:
    """(protocol, classifier, scheme) -> [(share, mean accuracy, std over seeds)] by share.

    Each seed's accuracy is pooled over the held-out target groups' rows.
    """
    curves = {}
    for key in sorted({(r.row_kind, r.classifier, r.scheme) for r in results}):
        group = [r for r in results if (r.row_kind, r.classifier, r.scheme) == key]
        rows = []
        for share in sorted({r.fold.share for r in group}):
            here = [r for r in group if r.fold.share == share]
            pooled = [
                pooled_accuracy(r for r in here if r.fold.seed == seed)
                for seed in sorted({r.fold.seed for r in here})
            ]
            rows.append((share, float(np.mean(pooled)), float(np.std(pooled))))
        curves[key] = rows
    return curves


def plot_transfer(
    curves: dict[tuple[str, str, str], list[tuple[float, float, float]]], title: str, path: Path
) -> None:
    """Held-out target accuracy against the share of target data in training (mean over seeds)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for (row_kind, clf, scheme), rows in curves.items():
        ax.errorbar(
            [x for x, _, _ in rows],
            [100 * m for _, m, _ in rows],
            [100 * s for _, _, s in rows],
            marker='o' if row_kind == 'sequence' else 's',
            capsize=2,
            linestyle={CALIBRATIONS['per-domain']: '-', TARGET_ONLY: '--'}.get(scheme, ':'),
            label=f'{row_kind}, {clf}, {scheme}',
        )
    ax.set_xlabel("share of the target's annotated seconds in training")
    ax.set_ylabel('accuracy on held-out target data (%)')
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@dataclass(frozen=True)
class ReportContext:
    """What a training report says beside the experiments' results."""

    label: str  # 'real data' or 'SYNTHETIC data'
    data: str  # the data folder
    robot: str
    classes: tuple[str, ...]  # the vocabulary, in model order
    trials: int
    segments: int
    fingerprint: str
    command: str  # the command line that reproduces the run
    seconds: float
    machine: str
    load_report: str  # the readers' report, and which protocols could not run
    specs: dict[str, dict]  # protocol -> feature spec
    notes: str
    transfer_title: str = ''
    transfer_note: str = ''
    model: str = ''  # the model written, in a sentence ('' when none)
    decoding: list[StudyResult] = field(default_factory=list)
    decoder_weight: float = 1.0
    nested: Optional[NestedResult] = None
    nested_grid: Optional[Grid] = None
    segment_study: Optional[SegmentStudy] = None
    sequence_nested: Optional[SequenceNested] = None
    confirmed: Optional[ConfirmedStudy] = None
    held_out: str = 'a new operator'  # who a held-out fold stands for
    folds_note: str = ''  # what the folds are, when not operators
    derived_labels: list[str] = field(default_factory=list)  # labels no annotator drew
    alignment: Optional[AlignmentStudy] = None  # the alignment study's folds and choices


def headline_lines(results: list[FoldResult], context: ReportContext) -> list[str]:
    """Return the report's opening: the figure for a new operator and what the model is."""
    lines = ['## Headline', '']
    if context.folds_note:
        lines.append(f'- {context.folds_note}')
    lines += [f'- labels {what}: every figure rests on them' for what in context.derived_labels]
    opening = len(lines)
    if context.nested is not None:
        decoded, raw = context.nested.pooled(), context.nested.pooled('raw')
        lines.append(
            f'- {context.held_out} (nested leave-one-subject-out, every setting chosen inside the '
            f'training subjects): **{decoded.accuracy:.1f} %** frame accuracy decoded '
            f'({raw.accuracy:.1f} % the classifier alone), edit score {decoded.edit:.1f}'
        )
    online = summarise(
        [r for r in results if r.row_kind == 'online' and r.scheme in ('loso', 'loso' + MIRRORED)]
    )
    for (_, classifier, scheme), row in sorted(online.items()):
        lines.append(
            f'- {context.held_out} (online leave-one-subject-out, {classifier}'
            + (', mirrored training copies' if scheme.endswith(MIRRORED) else '')
            + f', the frames classified on their own): {100 * row["pooled"]:.1f} % frame accuracy'
        )
    if len(lines) == opening:
        lines.append('- no figure for a new operator: the data has too few subjects (below)')
    lines.append(f'- model written: {context.model}' if context.model else '- no model written')
    return lines + ['']


def feature_lines(specs: dict[str, dict]) -> list[str]:
    """Return the feature choices as a short table (calibration lives in the model manifest)."""
    lines = [
        '| rows | variant | frames | window | coefficients | extra windows (s: coefficients) |',
        '|---|---|---|---|---|---|',
    ]
    for row_kind, spec in specs.items():
        window = spec.get('window_seconds')
        span = f'{window:g} s' if window else ('one frame' if spec['frames'] == 1 else 'segment')
        extra = ', '.join(f'{w:g}: {c}' for w, c in spec.get('extra_windows') or ()) or '—'
        lines.append(
            f'| {row_kind} | {spec["variant"]}'
            + (' + duration' if spec.get('include_duration') else '')
            + f' | {spec["frames"]} | {span} '
            f'| {spec.get("coefficients") or "all"} | {extra} |'
        )
    return lines + [
        '',
        'Calibration (angle centres, position centres and scales: statistics of the training '
        "kinematics) is in the model's manifest.",
    ]


def write_report(folder: Path, results: list[FoldResult], context: ReportContext) -> Path:
    """Write ``report.md``, ``results.csv`` and figures; returns the markdown path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_csv(results, folder / 'results.csv')
    label = context.label
    lines = [
        f'# desk_ros training report — {label}',
        '',
        f'- data: `{context.data}` ({context.robot}, {context.trials} trials, '
        f'{context.segments} segments, fingerprint `{context.fingerprint}`)',
        f'- classes: {", ".join(context.classes)}',
        f'- command: `{context.command}`',
        f'- run time: {context.seconds:.0f} s on {context.machine}',
        '',
        *headline_lines(results, context),
        '## Reader report',
        '',
        '```',
        context.load_report,
        '```',
        '',
        '## Accuracy (%)',
        '',
        'Protocols: `sequence` = one row per annotated segment resampled to 40 frames; `frame` = '
        "the study's frame-wise rows (14 instantaneous values); `online` = the causal window "
        'ending at each frame, built by the code the live recognizer runs. Random splits split '
        "rows (the study's protocol; neighbouring frames of one trial land on both sides, so "
        'frame-level random figures are optimistic); leave-one-subject-out is the honest figure '
        'for a new operator. `loso, order-decoded`: the same sequence-wise folds, each held-out '
        "trial's segments then decoded in time order with the segment-to-segment transitions "
        'learned from the training subjects (each label from its segment and the '
        'ones before it, never later ones). ' + context.notes,
        '',
    ]
    lines += accuracy_table(results)
    lines += ['', '## Features', '', *feature_lines(context.specs)]
    lines += confusion_lines(results, context, folder)
    if context.decoding:
        lines += decoding_lines(context)
    if context.sequence_nested is not None:
        lines += sequence_nested_lines(context.sequence_nested)
    if context.nested is not None:
        lines += nested_lines(context.nested, context.nested_grid)
    if context.confirmed is not None:
        lines += confirmed_lines(context.confirmed)
    if context.segment_study is not None:
        lines += segment_lines(context.segment_study)
    if context.alignment is not None:
        lines += alignment_lines([r for r in results if is_alignment(r.scheme)], context.alignment)
    lines += transfer_lines(results, context, folder)
    if context.model:
        lines += ['', '## Model written', '', context.model]
    path = folder / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


def confusion_lines(results: list[FoldResult], context: ReportContext, folder: Path) -> list[str]:
    """Draw the best classifier's LOSO confusion per protocol; return the section's lines."""
    label, lines = context.label, []
    for row_kind in sorted({r.row_kind for r in results if r.scheme == 'loso'}):
        table = summarise([r for r in results if r.row_kind == row_kind and r.scheme == 'loso'])
        best = max(table, key=lambda k: table[k]['pooled'])
        group = [r for r in results if (r.row_kind, r.classifier, r.scheme) == best]
        name = f'confusion_{row_kind}_{best[1]}_loso.png'
        plot_confusion(
            group,
            context.classes,
            title=f'{label}: {row_kind}, {best[1]}, leave-one-subject-out',
            path=folder / name,
        )
        lines += ['', f'![{row_kind} confusion]({name})']
        per_subject = ', '.join(f'{r.fold} {100 * r.accuracy:.1f}' for r in group)
        lines += ['', f'{row_kind}, {best[1]} per held-out subject: {per_subject}']
    return lines


def decoding_lines(context: ReportContext) -> list[str]:
    """Return the online feature and task-decoding study's section."""
    lines = [
        '',
        '## Online recognition on unseen operators: features and task decoding',
        '',
        'Leave-one-subject-out: for each held-out subject the classifier and the task model '
        '(surgeme order, retries, durations) are learned from the other subjects only; every '
        'reference-arm frame of the held-out trials is then classified in order with causal '
        'windows and decoded causally, as the live recognizer does. Frame accuracy is pooled '
        'over frames; edit score and F1@k are averaged over trials. `w` is the exponent on '
        'the classifier probabilities in the filter; without nested selection a model is '
        f'written with the plain filter, w = {context.decoder_weight:g}, and the other '
        'weights are shown for information only (choosing among them here would select on '
        "the test subjects). The lengths of the shipped model's windows were chosen from this "
        'table, so these figures are mildly optimistic; nested selection (below, when it '
        'runs) chooses windows and decoder inside the training subjects.',
        '',
    ]
    lines += study_table(context.decoding)
    lines += ['', 'Per held-out subject (frame accuracy %):', '']
    for r in context.decoding:
        per = ', '.join(f'{s} {v["frame_accuracy"]:.1f}' for s, v in r.per_subject.items())
        lines.append(f'- {r.choice}, {r.decoding}: {per}')
    return lines


def transfer_lines(results: list[FoldResult], context: ReportContext, folder: Path) -> list[str]:
    """Draw the transfer sweep's curves and return its section (none without a sweep)."""
    curves = transfer_curves([r for r in results if is_transfer(r.scheme)])
    if not curves:
        return []
    plot_transfer(curves, f'{context.transfer_title}', folder / 'transfer_sweep.png')
    shares = sorted({x for rows in curves.values() for x, _, _ in rows})
    lines = [
        '',
        '## Domain transfer',
        '',
        context.transfer_note,
        '',
        '| protocol, classifier, scheme | ' + ' | '.join(f'{x:g}' for x in shares) + ' |',
        '|---|' + '---|' * len(shares),
    ]
    for (row_kind, clf, scheme), rows in curves.items():
        cells = {x: f'{100 * m:.1f} ± {100 * s:.1f}' for x, m, s in rows}
        lines.append(
            f'| {row_kind}, {clf}, {scheme} | '
            + ' | '.join(cells.get(x, '–') for x in shares)
            + ' |'
        )
    lines += ['', *transfer_verdicts(curves), '', '![transfer sweep](transfer_sweep.png)']
    return lines


def transfer_verdicts(
    curves: dict[tuple[str, str, str], list[tuple[float, float, float]]],
    most: float = 0.25,
) -> list[str]:
    """Say per protocol and classifier whether the source beats the target alone up to ``most``."""
    lines = []
    for (row_kind, clf, scheme), rows in curves.items():
        alone = {x: m for x, m, _ in curves.get((row_kind, clf, TARGET_ONLY), [])}
        if scheme != CALIBRATIONS['per-domain'] or not alone:
            continue
        gains = [(x, 100 * (m - alone[x])) for x, m, _ in rows if 0 < x <= most and x in alone]
        if not gains:
            continue
        wins = sum(g > 0 for _, g in gains)
        verdict = (
            'helps at every share'
            if wins == len(gains)
            else 'helps at no share'
            if not wins
            else 'helps at some shares, not at others,'
        )
        lines.append(
            f'- {row_kind}, {clf}: the source domain {verdict} up to {most:g} against the target '
            'alone (' + ', '.join(f'{x:g}: {g:+.1f}' for x, g in gains) + ' points)'
        )
    return lines
