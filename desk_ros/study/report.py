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

from desk_ros.core.scoring import RETRY_WITHIN, SegmentTally  # noqa: E402
from desk_ros.core.segments import LOOK_AHEAD_S  # noqa: E402
from desk_ros.io.plots import plot_confusion_matrix  # noqa: E402
from desk_ros.study.confirmed_report import confirmed_lines
from desk_ros.study.confirmed_selection import ConfirmedStudy
from desk_ros.study.experiments import CALIBRATIONS, FoldResult, summarise  # noqa: E402
from desk_ros.study.online_study import StudyResult, study_table  # noqa: E402
from desk_ros.study.segment_study import (  # noqa: E402
    CATCH_SECONDS,
    GATE_ACCURACY_MARGIN,
    GATE_LEVELS,
    OutcomeRecord,
    SegmentStudy,
    outcome_auroc,
)
from desk_ros.study.selection import EDIT_FLOOR, Grid, NestedResult, Tally, choose  # noqa: E402
from desk_ros.study.sequence_selection import SequenceNested  # noqa: E402

SCHEME_TITLES = {
    'random': 'random 80/20 (mean ± std over splits)',
    'loso': 'leave-one-subject-out (pooled over held-out rows)',
}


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
                    r.protocol,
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
    columns = sorted({(p, s) for p, _, s in table if not is_transfer(s)})
    classifiers = sorted({c for _, c, _ in table})
    lines = [
        '| classifier | ' + ' | '.join(f'{p}, {s}' for p, s in columns) + ' |',
        '|---|' + '---|' * len(columns),
    ]
    for clf in classifiers:
        cells = []
        for protocol, scheme in columns:
            entry = table.get((protocol, clf, scheme))
            if entry is None:
                cells.append('–')
            elif scheme == 'random':
                cells.append(f'{100 * entry["mean"]:.1f} ± {100 * entry["std"]:.1f}')
            else:
                cells.append(
                    f'{100 * entry["pooled"]:.1f} (per subject {100 * entry["mean"]:.1f} ± '
                    f'{100 * entry["std"]:.1f})'
                )
        lines.append(f'| {clf} | ' + ' | '.join(cells) + ' |')
    return lines


def plot_confusion(
    result_group: list[FoldResult], classes: tuple[str, ...], title: str, path: Path
) -> None:
    """Row-normalised confusion matrix pooled over folds."""
    plot_confusion_matrix(
        np.concatenate([r.y_true for r in result_group]),
        np.concatenate([r.y_pred for r in result_group]),
        classes,
        title,
        path,
    )


def is_transfer(scheme: str) -> bool:
    """Whether ``scheme`` is one of the sim-to-real sweep's."""
    return scheme in CALIBRATIONS.values()


def transfer_curves(
    results: list[FoldResult],
) -> dict[tuple[str, str, str], list[tuple[float, float, float]]]:
    """(protocol, classifier, scheme) -> [(ratio, mean accuracy, std over splits)] by ratio."""
    curves = {}
    for key in sorted({(r.protocol, r.classifier, r.scheme) for r in results}):
        group = [r for r in results if (r.protocol, r.classifier, r.scheme) == key]
        ratios = sorted({r.fold.real_share for r in group})
        accs = [np.array([r.accuracy for r in group if r.fold.real_share == x]) for x in ratios]
        curves[key] = [(x, float(a.mean()), float(a.std())) for x, a in zip(ratios, accs)]
    return curves


def plot_transfer(
    curves: dict[tuple[str, str, str], list[tuple[float, float, float]]], title: str, path: Path
) -> None:
    """Held-out real accuracy against the share of real training data added (mean over splits)."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for (protocol, clf, scheme), rows in curves.items():
        ax.errorbar(
            [x for x, _, _ in rows],
            [100 * m for _, m, _ in rows],
            [100 * s for _, _, s in rows],
            marker='o' if protocol == 'sequence' else 's',
            capsize=2,
            linestyle='-' if scheme == CALIBRATIONS['per-domain'] else ':',
            label=f'{protocol}, {clf}'
            + ('' if scheme == CALIBRATIONS['per-domain'] else ', shared calib.'),
        )
    ax.set_xlabel('share of the real training trials added to the simulated ones')
    ax.set_ylabel('accuracy on held-out real trials (%)')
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


def headline_lines(results: list[FoldResult], context: ReportContext) -> list[str]:
    """Return the report's opening: the figure for a new operator and what the model is."""
    lines = ['## Headline', '']
    if context.nested is not None:
        decoded, raw = context.nested.pooled(), context.nested.pooled('raw')
        lines.append(
            f'- a new operator (nested leave-one-subject-out, every setting chosen inside the '
            f'training subjects): **{decoded.accuracy:.1f} %** frame accuracy decoded '
            f'({raw.accuracy:.1f} % the classifier alone), edit score {decoded.edit:.1f}'
        )
    online = summarise([r for r in results if r.protocol == 'online' and r.scheme == 'loso'])
    for (_, classifier, _), row in sorted(online.items()):
        lines.append(
            f'- a new operator (online leave-one-subject-out, {classifier}, the frames '
            f'classified on their own): {100 * row["pooled"]:.1f} % frame accuracy'
        )
    if len(lines) == 2:
        lines.append('- no figure for a new operator: the data has too few subjects (below)')
    lines.append(f'- model written: {context.model}' if context.model else '- no model written')
    return lines + ['']


def feature_lines(specs: dict[str, dict]) -> list[str]:
    """Return the feature choices as a short table (calibration lives in the model manifest)."""
    lines = [
        '| rows | variant | frames | window | coefficients | extra windows (s: coefficients) |',
        '|---|---|---|---|---|---|',
    ]
    for protocol, spec in specs.items():
        window = spec.get('window_seconds')
        span = f'{window:g} s' if window else ('one frame' if spec['frames'] == 1 else 'segment')
        extra = ', '.join(f'{w:g}: {c}' for w, c in spec.get('extra_windows') or ()) or '—'
        lines.append(
            f'| {protocol} | {spec["variant"]}'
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
    for protocol in sorted({r.protocol for r in results if r.scheme == 'loso'}):
        table = summarise([r for r in results if r.protocol == protocol and r.scheme == 'loso'])
        best = max(table, key=lambda k: table[k]['pooled'])
        group = [r for r in results if (r.protocol, r.classifier, r.scheme) == best]
        name = f'confusion_{protocol}_{best[1]}_loso.png'
        plot_confusion(
            group,
            context.classes,
            f'{label}: {protocol}, {best[1]}, leave-one-subject-out',
            folder / name,
        )
        lines += ['', f'![{protocol} confusion]({name})']
        per_subject = ', '.join(f'{r.fold} {100 * r.accuracy:.1f}' for r in group)
        lines += ['', f'{protocol}, {best[1]} per held-out subject: {per_subject}']
    if context.decoding:
        lines += [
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
    if context.sequence_nested is not None:
        lines += sequence_nested_lines(context.sequence_nested)
    if context.nested is not None:
        lines += nested_lines(context.nested, context.nested_grid)
    if context.confirmed is not None:
        lines += confirmed_lines(context.confirmed)
    if context.segment_study is not None:
        lines += segment_lines(context.segment_study)
    curves = transfer_curves([r for r in results if is_transfer(r.scheme)])
    if curves:
        plot_transfer(curves, f'{context.transfer_title}', folder / 'transfer_sweep.png')
        ratios = sorted({x for rows in curves.values() for x, _, _ in rows})
        lines += [
            '',
            '## Domain transfer',
            '',
            context.transfer_note,
            '',
            '| protocol, classifier, scheme | ' + ' | '.join(f'{x:g}' for x in ratios) + ' |',
            '|---|' + '---|' * len(ratios),
        ]
        for (protocol, clf, scheme), rows in curves.items():
            lines.append(
                f'| {protocol}, {clf}, {scheme} | '
                + ' | '.join(f'{100 * m:.1f} ± {100 * s:.1f}' for _, m, s in rows)
                + ' |'
            )
        lines += ['', '![transfer sweep](transfer_sweep.png)']
    if context.model:
        lines += ['', '## Model written', '', context.model]
    path = folder / 'report.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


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
    subjects = [f.subject for f in result.folds]
    unguarded = choose(result.tallies, grid.deployable_settings(), subjects, guarded=False)
    decoded_u, raw_u = (
        sum((getattr(f, k) for f in unguarded), Tally()) for k in ('decoded', 'raw')
    )
    lines += [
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
        '',
        'Families side by side, each under the same nested procedure with the choice '
        'restricted to its settings:',
        '',
        '| family | decoded % | edit score | raw % | decoded >= raw on | fit and predict, s |',
        '|---|---|---|---|---|---|',
    ]
    groups = {}
    for setting in result.per_setting:
        groups.setdefault(tuple(m.family for m in setting.members), []).append(setting)
    for families, settings in groups.items():
        folds = choose(result.tallies, settings, subjects)
        decoded = sum((f.decoded for f in folds), Tally())
        raw = sum((f.raw for f in folds), Tally())
        wins = sum(f.decoded.accuracy >= f.raw.accuracy for f in folds)
        seconds = sum(result.fit_seconds[name] for name in families)
        lines.append(
            f'| {settings[0].family} | {decoded.accuracy:.1f} | {decoded.edit:.1f} '
            f'| {raw.accuracy:.1f} '
            f'| {wins} of {len(folds)} subjects | {seconds:.0f} |'
        )
    lines += [
        '',
        f'Nested run: {result.seconds:.0f} s wall clock; fit and predict seconds are summed over '
        "fits (an ensemble reuses its members' fits).",
    ]
    return lines


def segment_lines(study: SegmentStudy) -> list[str]:
    """Markdown lines: segment events, the confidence gate and failure prediction, by subject."""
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
    lines += [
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
    lines += [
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
    failed = [r for r in e if r.failed]
    lines += [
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
    hits = sum(a and r.failed for a, r in zip(alarms, records))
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
