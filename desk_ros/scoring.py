# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Frame-by-frame scores of recognised surgemes against annotations."""

from __future__ import annotations

import numpy as np

from desk_ros.trial import SURGEMES, label_at


def edit_score(truth: np.ndarray, predicted: np.ndarray) -> float:
    """Segmental edit score (0-100): 100 (1 - Levenshtein / longer length) of the run sequences."""
    a, b = [r[0] for r in runs(truth)], [r[0] for r in runs(predicted)]
    if not a and not b:
        return 100.0
    dist = np.arange(len(b) + 1, dtype=float)
    for i, x in enumerate(a, start=1):
        prev, dist[0] = dist.copy(), i
        for j, y in enumerate(b, start=1):
            dist[j] = min(prev[j] + 1, dist[j - 1] + 1, prev[j - 1] + (x != y))
    return float(100.0 * (1.0 - dist[-1] / max(len(a), len(b))))


def score(stamps: np.ndarray, predicted: np.ndarray, segments: list) -> dict:
    """Scores of predictions at ``stamps``; frames no segment covers are not scored."""
    truth = label_at(segments, np.asarray(stamps, dtype=float))
    scored = truth >= 0
    t, p = truth[scored], np.asarray(predicted)[scored]
    confusion = confusion_matrix(t, p, len(SURGEMES))
    per_class = f1_per_class(confusion)
    return {
        'frames_scored': int(scored.sum()),
        'frames_unlabelled': int((~scored).sum()),
        'frame_accuracy': float(np.mean(t == p)) if len(t) else float('nan'),
        'macro_f1': float(np.mean(per_class)),
        'per_class_f1': {SURGEMES[i]: float(v) for i, v in enumerate(per_class)},
        'edit_score': edit_score(t, p),
        **{f'f1@{k}': f1_at(t, p, k / 100) for k in (10, 25, 50)},
        'confusion': confusion,
    }


def confusion_matrix(truth: np.ndarray, predicted: np.ndarray, n_classes: int) -> np.ndarray:
    """Count (n_classes, n_classes): row = annotated class index, column = predicted."""
    truth, predicted = np.asarray(truth, dtype=int), np.asarray(predicted, dtype=int)
    return np.bincount(truth * n_classes + predicted, minlength=n_classes**2).reshape(
        n_classes, n_classes
    )


def f1_per_class(confusion: np.ndarray) -> np.ndarray:
    """F1 of each class from a confusion matrix; 0 for a class neither annotated nor predicted."""
    hits = np.diag(confusion).astype(float)
    denominator = confusion.sum(axis=0) + confusion.sum(axis=1)
    return np.divide(2 * hits, denominator, out=np.zeros_like(hits), where=denominator > 0)


def runs(labels: np.ndarray) -> list:
    """(label, first index, last index + 1) of each run of equal labels."""
    labels = np.asarray(labels)
    if len(labels) == 0:
        return []
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.concatenate([[0], edges])
    ends = np.concatenate([edges, [len(labels)]])
    return [(int(labels[s]), int(s), int(e)) for s, e in zip(starts, ends)]


def f1_at(truth: np.ndarray, predicted: np.ndarray, overlap: float) -> float:
    """Segmental F1@overlap (0-100, Lea et al. 2017) of predicted runs against annotated runs.

    A predicted run is a hit when its IoU with an unmatched annotated run of the same label
    reaches ``overlap``.
    """
    true_runs, pred_runs = runs(truth), runs(predicted)
    used = np.zeros(len(true_runs), dtype=bool)
    hits = 0
    for label, start, end in pred_runs:
        best, best_iou = -1, 0.0
        for j, (t_label, t_start, t_end) in enumerate(true_runs):
            if t_label != label or t_end <= start or t_start >= end:
                continue
            iou = (min(end, t_end) - max(start, t_start)) / (max(end, t_end) - min(start, t_start))
            if iou > best_iou:
                best, best_iou = j, iou
        if best >= 0 and best_iou >= overlap and not used[best]:
            used[best] = True
            hits += 1
    precision = hits / len(pred_runs) if pred_runs else 0.0
    recall = hits / len(true_runs) if true_runs else 0.0
    return float(100 * 2 * precision * recall / (precision + recall)) if hits else 0.0
