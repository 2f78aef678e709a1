# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The replay evaluation's report: tables, timelines, confusion pictures and a JSON record.

:func:`evaluation_lines` turns a list of :class:`~desk_ros.io.evaluation.BagEvaluation` into
markdown, :func:`write_evaluation` writes it with the pictures (figures only when matplotlib
is there) and ``evaluation.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal, Optional

import numpy as np

from desk_ros.core.scoring import (
    FrameScores,
    JudgedAttempt,
    SegmentTally,
    auroc,
    judged_attempts,
)
from desk_ros.core.trial import label_at
from desk_ros.io.errors import output_folder
from desk_ros.io.evaluation import Agreement, BagEvaluation
from desk_ros.io.plots import plot_confusion_matrix

__all__ = [
    'SILENT_STEPS',
    'evaluation_lines',
    'segment_event_lines',
    'silent_spans',
    'timeline_lines',
    'write_evaluation',
]


def _row(name: str, scores: FrameScores) -> str:
    return (
        f'| {name} | {scores.frames_scored} | {100 * scores.frame_accuracy:.1f} | '
        f'{100 * scores.macro_f1:.1f} | {scores.edit_score:.1f} | {scores.f1[10]:.1f} | '
        f'{scores.f1[25]:.1f} | {scores.f1[50]:.1f} |'
    )


def evaluation_lines(results: list[BagEvaluation]) -> list[str]:
    """Return the report's markdown after its title: scores, runs, segment events."""
    lines = [
        '| bag / mode | frames scored | frame accuracy % | macro F1 % | edit score | F1@10 | '
        'F1@25 | F1@50 |',
        '|---|---|---|---|---|---|---|---|',
    ]
    for r in results:
        if r.offline is not None:
            decoded = r.offline.raw_scores is not None
            if decoded:
                lines.append(_row(f'{r.bag.name} offline, raw classifier', r.offline.raw_scores))
            lines.append(
                _row(f'{r.bag.name} offline' + (', decoded' if decoded else ''), r.offline.scores)
            )
            if r.offline.confirmed_scores is not None:
                lines.append(
                    _row(
                        f'{r.bag.name} offline, confirmed {r.lag_s:g} s back',
                        r.offline.confirmed_scores,
                    )
                )
        if r.live is not None:
            lines.append(_row(f'{r.bag.name} live', r.live.scores))
            if r.live.confirmed_scores is not None:
                lines.append(_row(f'{r.bag.name} live, confirmed', r.live.confirmed_scores))
    lines += ['']
    for r in results:
        line = f'- `{r.bag.name}`: {r.duration_s:.1f} s of recording'
        if r.offline is not None:
            line += (
                f', offline replay {r.duration_s / max(r.offline.seconds, 1e-9):.0f}x real time; '
                f'skipped/rejected offline: {r.offline.skipped or "none"}; input missing (gaps '
                f"in the bag's stamps): {r.offline.missing or 'none'}"
            )
        lines.append(line)
        if r.live is not None:
            lat = r.live.latency_ms
            lines.append(
                f'  - live: {len(r.live.result.stamps)} labels; latency p50 {lat["p50"]:.2f} ms, '
                f'p95 {lat["p95"]:.2f} ms, p99 {lat["p99"]:.2f} ms; input dropped '
                f'{r.live.dropped}; input missing per the node {r.live.missing or "none"}; '
                f'node exit code {r.live.result.returncode}'
            )
        if r.agreement is not None:
            a = r.agreement
            lines.append(
                f'  - offline and live agree on {a.agreeing}/{a.compared} frames '
                f'({100 * a.share:.2f} %); late, out-of-order or dropped input: '
                f'{a.input_anomalies or "none"}'
            )
        if r.confirmed_agreement is not None:
            c = r.confirmed_agreement
            lines.append(
                f'  - confirmed labels: offline and live agree on {c.agreeing}/{c.compared} '
                f'frames ({100 * c.share:.2f} %)'
            )
    return lines + segment_event_lines(results)


def write_evaluation(
    results: list[BagEvaluation],
    out: Path,
    *,
    model: Path,
    speed: float,
    failed: Optional[dict[str, str]] = None,
) -> Path:
    """Write evaluation.md, evaluation.json and confusion PNGs (pooled over bags) in ``out``.

    ``failed`` maps each bag that could not be evaluated to the reason.
    """
    failed = failed or {}
    output_folder(out)
    lines = [
        '# desk_ros replay evaluation',
        '',
        f'- model: `{model}`',
        f'- live speed: {speed:g}x real time',
        '',
        *evaluation_lines(results),
    ]
    for mode in ('offline', 'live'):
        pairs = [_truth_and_prediction(r, mode) for r in results if getattr(r, mode) is not None]
        if pairs:
            truth = np.concatenate([t for t, _ in pairs])
            predicted = np.concatenate([p for _, p in pairs])
            try:
                plot_confusion_matrix(
                    truth,
                    predicted,
                    classes=results[0].classes,
                    title=f'replay ({mode}), {len(pairs)} bags',
                    path=out / f'confusion_{mode}.png',
                )
                lines.append(f'\n![{mode} confusion](confusion_{mode}.png)')
            except ImportError as exc:  # matplotlib is optional at run time
                lines.append(
                    f'\n(no {mode} confusion figure: {exc}; the matrix is in evaluation.json)'
                )
    figures = timeline_lines(results, out)
    if figures:
        lines += ['', '## Timelines', '', *figures]
    if failed:
        lines += ['', f'## Bags not evaluated ({len(failed)})', '']
        lines += [f'- `{bag}`: {reason}' for bag, reason in failed.items()]
    record = [_record(r) for r in results]
    record += [{'bag': str(bag), 'failed': reason} for bag, reason in failed.items()]
    (out / 'evaluation.json').write_text(json.dumps(record, indent=2), encoding='utf-8')
    path = out / 'evaluation.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


# frames further apart than this many typical frame steps leave a span without labels
SILENT_STEPS = 3.0


def silent_spans(stamps: np.ndarray) -> list[tuple[float, float]]:
    """Return the (from, to) spans between labelled frames much further apart than usual."""
    if len(stamps) < 3:
        return []
    steps = np.diff(stamps)
    wide = np.flatnonzero(steps > SILENT_STEPS * np.median(steps))
    return [(float(stamps[i]), float(stamps[i + 1])) for i in wide]


def timeline_lines(results: list[BagEvaluation], out: Path) -> list[str]:
    """Draw each bag's timeline (annotated, raw, decoded, confirmed, live labels) by the report."""
    from desk_ros.io.plots import plot_timeline

    lines = []
    for r in results:
        runs = [(mode, getattr(r, mode)) for mode in ('offline', 'live') if getattr(r, mode)]
        if not runs:
            continue
        frames = r.offline.frames if r.offline is not None else None
        stamps = frames.stamps if frames is not None else r.live.result.stamps
        ribbons = [('annotated', stamps, label_at(r.segments, np.asarray(stamps, dtype=float)))]
        if frames is not None:
            ribbons += [('raw (offline)', frames.stamps, frames.raw_labels)]
            ribbons += [('published (offline)', frames.stamps, frames.labels)]
            if len(frames.confirmed_stamps):
                ribbons += [
                    (
                        f'confirmed {r.lag_s:g} s (offline)',
                        frames.confirmed_stamps,
                        frames.confirmed_labels,
                    )
                ]
        if r.live is not None:
            ribbons += [('published (live)', r.live.result.stamps, r.live.result.labels)]
        events = frames.events if frames is not None else r.live.result.events
        name = f'timeline_{r.bag.name}.png'
        try:
            plot_timeline(
                r.classes,
                ribbons,
                title=f'{r.bag.name}: annotated and recognised labels over time',
                path=out / name,
                confidence=(frames.stamps, frames.confidence)
                if frames is not None and len(frames.confidence)
                else None,
                starts=[e.stamp for e in events if e.kind == 'start'],
                ends=[e.stamp for e in events if e.kind == 'end'],
                alarms=[e.stamp for e in events if e.kind == 'outcome' and e.failed],
                silent=silent_spans(np.asarray(stamps, dtype=float)),
            )
        except ImportError as exc:  # matplotlib is optional at run time
            lines.append(f'(no timeline of {r.bag.name}: {exc})')
            continue
        lines.append(f'![timeline of {r.bag.name}]({name})')
    return lines


def _agreement_record(a: Agreement) -> dict[str, object]:
    return {
        'compared': a.compared,
        'agreeing': a.agreeing,
        'share': a.share,
        'live_only': a.live_only,
        'input_anomalies': a.input_anomalies,
    }


def _record(r: BagEvaluation) -> dict[str, object]:
    """Return one bag's evaluation as JSON values."""
    entry = {'bag': str(r.bag), 'duration_s': r.duration_s}
    if r.offline is not None:
        entry['offline'] = {
            **r.offline.scores.to_json(),
            'skipped': r.offline.skipped,
            'missing': r.offline.missing,
        }
        entry['offline_raw'] = r.offline.raw_scores.to_json() if r.offline.raw_scores else {}
        entry['offline_real_time_factor'] = r.duration_s / max(r.offline.seconds, 1e-9)
        entry['offline_segments'] = _segment_record(r.offline.segments)
    if r.live is not None:
        entry['live'] = {
            **r.live.scores.to_json(),
            'latency_ms': r.live.latency_ms,
            'dropped': r.live.dropped,
            'missing': r.live.missing,
            'labels': len(r.live.result.stamps),
            'returncode': r.live.result.returncode,
        }
        entry['live_segments'] = _segment_record(r.live.segments)
    if r.agreement is not None:
        entry['agreement'] = _agreement_record(r.agreement)
    if r.offline is not None and r.offline.confirmed_scores is not None:
        entry['offline_confirmed'] = {
            **r.offline.confirmed_scores.to_json(),
            'lag_s': r.lag_s,
        }
    if r.live is not None and r.live.confirmed_scores is not None:
        entry['live_confirmed'] = r.live.confirmed_scores.to_json()
    if r.confirmed_agreement is not None:
        entry['confirmed_agreement'] = _agreement_record(r.confirmed_agreement)
    if r.event_agreement is not None:
        entry['event_agreement'] = {
            'offline_events': r.event_agreement.offline,
            'identical_live': r.event_agreement.identical,
        }
    return entry


def segment_event_lines(results: list[BagEvaluation]) -> list[str]:
    """Return markdown lines: each bag's segment events against its annotations, by mode."""
    lines = [
        '',
        '## Segment events',
        '',
        'End events of `~/segment_events` against the annotated segments (IoU on the annotated '
        'time; the segment still open when a replay ends has no end event and is not scored); '
        'errors (absolute) and delay = end event issued - annotated end: medians over the '
        'matches at IoU 50 %. '
        'Outcome: the outcome events of the recognised segments matched to an annotated '
        'attempt.',
        '',
        '| bag / mode | end events | F1@10 | F1@25 | F1@50 | precision / recall @50 '
        '| start, end error, s | delay, s | matched attempts / failed | failed and alarmed '
        '| outcome AUROC |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for mode in ('offline', 'live'):
        pooled, total, bags = [], SegmentTally(), 0
        for r in results:
            run = getattr(r, mode)
            if run is None:
                continue
            events = run.frames.events if mode == 'offline' else run.result.events
            judged = [a for a in judged_attempts(events, r.segments) if a.outcome is not None]
            pooled += judged
            total += run.segments
            bags += 1
            lines.append(_segment_row(f'{r.bag.name} {mode}', run.segments, judged))
        if bags > 1:
            lines.append(_segment_row(f'all bags {mode}', total, pooled))
    for r in results:
        if r.event_agreement is not None:
            e = r.event_agreement
            lines.append(
                f'- `{r.bag.name}`: {e.identical} of {e.offline} offline segment events published '
                f'identically live ({e.live} received live)'
            )
    return lines


def _segment_row(name: str, tally: SegmentTally, judged: list[JudgedAttempt]) -> str:
    failed = [a for a in judged if a.failed]
    alarmed = sum(bool(a.outcome.failed) for a in failed)
    value = auroc([a.failed for a in judged], [a.outcome.failure_probability for a in judged])
    area = 'n/a' if value != value else f'{value:.2f}'
    return (
        f'| {name} | {tally.wall_predicted} | {tally.f1(0.1):.1f} | {tally.f1(0.25):.1f} '
        f'| {tally.f1():.1f} | {tally.precision():.1f} / {tally.recall():.1f} '
        f'| {tally.median(tally.start_errors, True):.2f}, '
        f'{tally.median(tally.end_errors, True):.2f} | {tally.median(tally.delays):.2f} '
        f'| {len(judged)} / {len(failed)} | {alarmed} | {area} |'
    )


def _segment_record(tally: SegmentTally) -> dict[str, object]:
    return {
        'end_events': tally.wall_predicted,
        'annotated': tally.annotated,
        **{f'f1@{round(100 * k)}': tally.f1(k) for k in tally.hits},
        'precision@50': tally.precision(),
        'recall@50': tally.recall(),
        'median_start_error_s': tally.median(tally.start_errors, True),
        'median_end_error_s': tally.median(tally.end_errors, True),
        'median_delay_s': tally.median(tally.delays),
    }


def _truth_and_prediction(
    result: BagEvaluation, mode: Literal['offline', 'live']
) -> tuple[np.ndarray, np.ndarray]:
    if mode == 'offline':
        stamps, labels = result.offline.frames.stamps, result.offline.frames.labels
    else:
        stamps, labels = result.live.result.stamps, result.live.result.labels
    truth = label_at(result.segments, np.asarray(stamps, dtype=float))
    keep = truth >= 0
    return truth[keep], np.asarray(labels)[keep]
