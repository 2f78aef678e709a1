"""Frame-by-frame scores of recognised surgemes against annotations."""
from __future__ import annotations

import numpy as np
from sklearn.metrics import confusion_matrix, f1_score

from desk_ros.trial import SURGEMES, label_at


def segments_of(labels: np.ndarray) -> list:
    """The run-length sequence of labels: [a, a, b, a] -> [a, b, a]."""
    labels = np.asarray(labels)
    if len(labels) == 0:
        return []
    keep = np.concatenate([[True], labels[1:] != labels[:-1]])
    return labels[keep].tolist()


def edit_score(truth: np.ndarray, predicted: np.ndarray) -> float:
    """Segmental edit score (0-100): 100 (1 - Levenshtein / longer length) of the run sequences."""
    a, b = segments_of(truth), segments_of(predicted)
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
    labels = list(range(len(SURGEMES)))
    per_class = f1_score(t, p, labels=labels, average=None, zero_division=0)
    return {'frames_scored': int(scored.sum()), 'frames_unlabelled': int((~scored).sum()),
            'frame_accuracy': float(np.mean(t == p)) if len(t) else float('nan'),
            'macro_f1': float(np.mean(per_class)),
            'per_class_f1': {SURGEMES[i]: float(v) for i, v in enumerate(per_class)},
            'edit_score': edit_score(t, p),
            'confusion': confusion_matrix(t, p, labels=labels)}
