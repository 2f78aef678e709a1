# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros evaluate``: replay bags through the recognizer and score it.

``--mode offline`` pushes each bag's messages through the OnlineRecognizer
in this process as fast as it goes; ``--mode live`` starts the installed
recognizer node and publishes the bag to it over DDS at ``--speed``;
``--mode both`` does both and reports how far they agree. Scores are
frame accuracy, macro and per-class F1, segmental edit score and confusion
(PNG); the live run adds label latency and input dropped. Both say how
many input samples the recognizer counted as missing: offline, the gaps
of the recording itself; live, those plus whatever the transport lost.
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass, field
import json
from pathlib import Path
import sys
import time
from typing import Optional

import numpy as np

from desk_ros.bag import read_bag
from desk_ros.errors import DONE, NOT_DONE, PARTLY_DONE, DeskError
from desk_ros.live import LiveResult, live_replay
from desk_ros.model import ModelError, default_model_path, load_model
from desk_ros.plots import plot_confusion_matrix
from desk_ros.recognizer import OnlineRecognizer, per_topic, stamp_key
from desk_ros.replay import ReplayResult, replay
from desk_ros.scoring import SegmentTally, Span, auroc, judged_attempts, score, segment_tally
from desk_ros.segments import SegmentEvent
from desk_ros.trial import SURGEMES, label_at

ANOMALY_PREFIXES = ('late_', 'rejected_out_of_order_')


@dataclass
class Agreement:
    """Offline and live labels compared on the frames the live run scored."""

    compared: int
    agreeing: int
    live_only: int  # live labels with no offline label at the same stamp
    # late / out-of-order / dropped input, counted
    input_anomalies: dict = field(default_factory=dict)

    @property
    def share(self) -> float:
        return self.agreeing / self.compared if self.compared else float('nan')

    @property
    def explained(self) -> bool:
        """True when late, out-of-order or dropped input was counted behind each disagreement."""
        return self.agreeing == self.compared or sum(self.input_anomalies.values()) > 0


@dataclass
class BagEvaluation:
    """One bag's scores, offline and (when run) live."""

    bag: Path
    segments: list
    duration_s: float
    offline: dict
    offline_seconds: float
    offline_frames: ReplayResult
    # the classifier's own labels, when the published ones are decoded
    offline_raw: Optional[dict] = None
    live: Optional[dict] = None
    live_result: Optional[LiveResult] = None
    agreement: Optional[Agreement] = None
    # segment events: each mode's end events against the annotations, and the events both gave
    offline_segments: Optional[SegmentTally] = None
    live_segments: Optional[SegmentTally] = None
    event_agreement: Optional[tuple] = None  # (offline events, also live and identical)


def compare(offline: ReplayResult, live: LiveResult) -> Agreement:
    """How often the live node said what the offline replay says at the same stamp."""
    offline = {stamp_key(s): int(label) for s, label in zip(offline.stamps, offline.labels)}
    matched = [
        (offline[stamp_key(s)], int(label))
        for s, label in zip(live.stamps, live.labels)
        if stamp_key(s) in offline
    ]
    anomalies = {
        k: int(v)
        for k, v in live.node_counts.items()
        if k.startswith(ANOMALY_PREFIXES) and int(v) > 0
    }
    anomalies.update({f'dropped_{k}': v for k, v in live.dropped().items() if v > 0})
    return Agreement(
        len(matched), sum(a == b for a, b in matched), len(live.stamps) - len(matched), anomalies
    )


def event_key(event: SegmentEvent) -> tuple:
    """Identify a segment event by everything it says (stamps to the nanosecond)."""
    end = None if event.end is None else stamp_key(event.end)
    failure = None if event.failure_probability is None else round(event.failure_probability, 9)
    return (
        event.kind,
        event.surgeme,
        stamp_key(event.start),
        end,
        stamp_key(event.stamp),
        event.frames,
        failure,
        event.failed,
    )


def compare_events(offline: list, live: list) -> tuple:
    """Return (offline events, how many of them the live node published identically)."""
    live_keys = Counter(event_key(e) for e in live)
    same = 0
    for event in offline:
        key = event_key(event)
        if live_keys[key]:
            live_keys[key] -= 1
            same += 1
    return len(offline), same


def events_tally(events: list, segments: list) -> SegmentTally:
    """Score the end events of one replay against the annotated segments."""
    ends = [e for e in events if e.kind == 'end']
    spans = [Span(SURGEMES.index(e.surgeme), e.start, e.end) for e in ends]
    return segment_tally(spans, [e.stamp for e in ends], segments)


def latency_ms(latencies_s: np.ndarray) -> dict:
    """p50, p95 and p99 of latencies, in milliseconds."""
    if len(latencies_s) == 0:
        return {'p50': float('nan'), 'p95': float('nan'), 'p99': float('nan')}
    return {f'p{q}': float(1e3 * np.percentile(latencies_s, q)) for q in (50, 95, 99)}


def evaluate_bag(
    path: Path, model: Path, mode: str, speed: float = 1.0, domain_id: Optional[int] = None
) -> BagEvaluation:
    """Score one bag in ``mode`` ('offline', 'live' or 'both')."""
    contents = read_bag(path)
    if not contents.segments:
        raise DeskError(f'{path}: the bag has no /desk/annotations messages to score against')
    stamps = [m.stamp for m in contents.messages]
    duration = (max(stamps) - min(stamps)) if stamps else 0.0
    started = time.perf_counter()
    recognizer = OnlineRecognizer(load_model(model, protocol='online'))
    frames = replay(contents, recognizer)
    seconds = time.perf_counter() - started
    result = BagEvaluation(
        Path(path),
        contents.segments,
        duration,
        score(frames.stamps, frames.labels, contents.segments),
        seconds,
        frames,
    )
    if recognizer.decoder is not None:
        result.offline_raw = score(frames.stamps, frames.raw_labels, contents.segments)
    result.offline_segments = events_tally(frames.events, contents.segments)
    result.offline['skipped'] = {
        k: v for k, v in recognizer.counts.items() if k.startswith(('skipped', 'rejected'))
    }
    result.offline['missing'] = _missing(recognizer.counts)
    if mode in ('live', 'both'):
        live = live_replay(contents, model, speed=speed, domain_id=domain_id)
        result.live_result = live
        result.live = score(live.stamps, live.labels, contents.segments)
        result.live.update(
            latency_ms=latency_ms(live.latencies_s),
            dropped=live.dropped(),
            missing=_missing(live.node_counts),
            labels=len(live.stamps),
            returncode=live.returncode,
        )
        result.agreement = compare(frames, live)
        result.live_segments = events_tally(live.events, contents.segments)
        result.event_agreement = compare_events(frames.events, live.events)
    return result


def _missing(counts: dict) -> dict:
    """Return the input samples counted missing (gaps in the stamps) per topic; zeros left out."""
    return {topic: n for topic, n in sorted(per_topic(counts, 'missing').items()) if n}


def _row(name: str, scores: dict) -> str:
    return (
        f'| {name} | {scores["frames_scored"]} | {100 * scores["frame_accuracy"]:.1f} | '
        f'{100 * scores["macro_f1"]:.1f} | {scores["edit_score"]:.1f} | {scores["f1@10"]:.1f} | '
        f'{scores["f1@25"]:.1f} | {scores["f1@50"]:.1f} |'
    )


def write_evaluation(
    results: list, out: Path, model: Path, speed: float, failed: Optional[dict] = None
) -> Path:
    """evaluation.md, evaluation.json and confusion PNGs (pooled over bags) in ``out``.

    ``failed`` maps each bag that could not be evaluated to the reason.
    """
    failed = failed or {}
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        '# desk_ros replay evaluation',
        '',
        f'- model: `{model}`',
        f'- live speed: {speed:g}x real time',
        '',
        '| bag / mode | frames scored | frame accuracy % | macro F1 % | edit score | F1@10 | '
        'F1@25 | F1@50 |',
        '|---|---|---|---|---|---|---|---|',
    ]
    record = []
    for r in results:
        if r.offline_raw is not None:
            lines.append(_row(f'{r.bag.name} offline, raw classifier', r.offline_raw))
        lines.append(
            _row(
                f'{r.bag.name} offline' + (', decoded' if r.offline_raw is not None else ''),
                r.offline,
            )
        )
        entry = {
            'bag': str(r.bag),
            'duration_s': r.duration_s,
            'offline': _plain(r.offline),
            'offline_raw': _plain(r.offline_raw or {}),
            'offline_real_time_factor': r.duration_s / max(r.offline_seconds, 1e-9),
        }
        entry['offline_segments'] = _segment_record(r.offline_segments)
        if r.live is not None:
            lines.append(_row(f'{r.bag.name} live', r.live))
            entry['live_segments'] = _segment_record(r.live_segments)
            entry['event_agreement'] = {
                'offline_events': r.event_agreement[0],
                'identical_live': r.event_agreement[1],
            }
            entry['live'] = _plain(r.live)
            entry['agreement'] = {
                'compared': r.agreement.compared,
                'agreeing': r.agreement.agreeing,
                'share': r.agreement.share,
                'live_only': r.agreement.live_only,
                'input_anomalies': r.agreement.input_anomalies,
            }
        record.append(entry)
    lines += ['']
    for r in results:
        lines.append(
            f'- `{r.bag.name}`: {r.duration_s:.1f} s of recording, offline replay '
            f'{r.duration_s / max(r.offline_seconds, 1e-9):.0f}x real time; skipped/rejected '
            f"offline: {r.offline['skipped'] or 'none'}; input missing (gaps in the bag's "
            f'stamps): {r.offline["missing"] or "none"}'
        )
        if r.live is not None:
            a = r.agreement
            lat = r.live['latency_ms']
            lines.append(
                f'  - live: {r.live["labels"]} labels; latency p50 {lat["p50"]:.2f} ms, p95 '
                f'{lat["p95"]:.2f} ms, p99 {lat["p99"]:.2f} ms; input dropped '
                f'{r.live["dropped"]}; input missing per the node {r.live["missing"] or "none"}; '
                f'node exit code {r.live["returncode"]}'
            )
            lines.append(
                f'  - offline and live agree on {a.agreeing}/{a.compared} frames '
                f'({100 * a.share:.2f} %); late, out-of-order or dropped input: '
                f'{a.input_anomalies or "none"}'
            )
    lines += segment_event_lines(results)
    for mode in ('offline', 'live'):
        pairs = [_truth_and_prediction(r, mode) for r in results if getattr(r, mode) is not None]
        if pairs:
            truth = np.concatenate([t for t, _ in pairs])
            predicted = np.concatenate([p for _, p in pairs])
            try:
                plot_confusion_matrix(
                    truth,
                    predicted,
                    f'replay ({mode}), {len(pairs)} bags',
                    out / f'confusion_{mode}.png',
                )
                lines.append(f'\n![{mode} confusion](confusion_{mode}.png)')
            except ImportError as exc:  # matplotlib is optional at run time
                lines.append(
                    f'\n(no {mode} confusion figure: {exc}; the matrix is in evaluation.json)'
                )
    if failed:
        lines += ['', f'## Bags not evaluated ({len(failed)})', '']
        lines += [f'- `{bag}`: {reason}' for bag, reason in failed.items()]
    record += [{'bag': str(bag), 'failed': reason} for bag, reason in failed.items()]
    (out / 'evaluation.json').write_text(json.dumps(record, indent=2), encoding='utf-8')
    path = out / 'evaluation.md'
    path.write_text('\n'.join(lines) + '\n', encoding='utf-8')
    return path


def segment_event_lines(results: list) -> list:
    """Markdown lines: each bag's segment events against its annotations, offline and live."""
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
        pooled = []
        for r in results:
            tally = getattr(r, f'{mode}_segments')
            if tally is None:
                continue
            events = r.offline_frames.events if mode == 'offline' else r.live_result.events
            judged = [a for a in judged_attempts(events, r.segments) if a.outcome is not None]
            pooled += judged
            lines.append(_segment_row(f'{r.bag.name} {mode}', tally, judged))
        if len(results) > 1 and pooled:
            total = sum(
                (
                    getattr(r, f'{mode}_segments')
                    for r in results
                    if getattr(r, f'{mode}_segments')
                ),
                SegmentTally(),
            )
            lines.append(_segment_row(f'all bags {mode}', total, pooled))
    for r in results:
        if r.event_agreement is not None:
            n, same = r.event_agreement
            lines.append(
                f'- `{r.bag.name}`: {same} of {n} offline segment events published identically '
                f'live ({len(r.live_result.events)} received live)'
            )
    return lines


def _segment_row(name: str, tally: SegmentTally, judged: list) -> str:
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


def _segment_record(tally: Optional[SegmentTally]) -> dict:
    if tally is None:
        return {}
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


def _truth_and_prediction(result: BagEvaluation, mode: str):
    if mode == 'offline':
        stamps, labels = result.offline_frames.stamps, result.offline_frames.labels
    else:
        stamps, labels = result.live_result.stamps, result.live_result.labels
    truth = label_at(result.segments, np.asarray(stamps, dtype=float))
    keep = truth >= 0
    return truth[keep], np.asarray(labels)[keep]


def _plain(scores: dict) -> dict:
    return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in scores.items()}


def main(argv=None) -> int:
    """Evaluate every bag given and write the evaluation report."""
    parser = argparse.ArgumentParser(prog='evaluate', description=__doc__.splitlines()[0])
    parser.add_argument('bags', nargs='+', type=Path, help='rosbag2 folders written by `convert`')
    parser.add_argument(
        '--model',
        type=Path,
        default=None,
        help='online model manifest, .json (default: the shipped one)',
    )
    parser.add_argument('--mode', choices=('offline', 'live', 'both'), default='both')
    parser.add_argument(
        '--speed', type=float, default=1.0, help='live replay speed, 1.0 = real time'
    )
    parser.add_argument('--domain-id', type=int, default=None, help='ROS domain for the live run')
    parser.add_argument('--out', type=Path, default=Path('reports/evaluation'))
    args = parser.parse_args(argv)
    model = args.model or default_model_path()
    try:
        load_model(model, protocol='online')
    except ModelError as exc:
        print(f'evaluate: {exc}', file=sys.stderr)
        return NOT_DONE
    results, failed = [], {}
    for i, bag in enumerate(args.bags, start=1):
        print(f'[{i}/{len(args.bags)}] {bag} ({args.mode})', file=sys.stderr, flush=True)
        try:
            results.append(evaluate_bag(bag, model, args.mode, args.speed, args.domain_id))
        except DeskError as exc:
            failed[bag] = str(exc)
            print(f'evaluate: {exc}', file=sys.stderr)
    path = write_evaluation(results, args.out, model, args.speed, failed)
    print(path.read_text())
    if failed:
        print(
            f'evaluate: {len(failed)} of {len(args.bags)} bags not evaluated (listed in {path})',
            file=sys.stderr,
        )
        return NOT_DONE if not results else PARTLY_DONE
    return DONE


if __name__ == '__main__':
    sys.exit(main())
