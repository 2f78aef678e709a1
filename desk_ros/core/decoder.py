# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Causal task-aware decoding: a forward filter over surgeme states.

A peg transfer runs its surgemes in a known order, with failed attempts
retried, and each surgeme lasts a typical time. :class:`TaskModel` learns
both from training annotations: segment-to-segment transition
probabilities (a retry is a transition back into the same surgeme) and
durations, each surgeme modelled as a chain of ``stages`` sub-states so its
duration follows an Erlang law with the observed mean and spread.
:class:`TaskDecoder` combines that with the classifier's per-frame
probabilities by forward filtering: it uses the past only.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise
from typing import Optional

import numpy as np

from desk_ros.core.compiled import _task_filter, c_array
from desk_ros.core.errors import CoreError
from desk_ros.core.trial import Trial, classes_of

__all__ = [
    'FORGOTTEN_SHARE',
    'Forgetting',
    'MAX_STAGES',
    'PROBABILITY_FLOOR',
    'RESTART_GAP_S',
    'TaskDecoder',
    'TaskModel',
    'blend',
    'decode',
    'decode_segments',
    'decoded_probabilities',
    'held_out_task_models',
    'learn_task_model',
]

MAX_STAGES = 8
PROBABILITY_FLOOR = 1e-3  # a forest's 0 is "no tree voted for it", not "impossible"
RESTART_GAP_S = 10.0  # a pause longer than this starts the belief over
# a decoder has forgotten where it started once decoders started in every surgeme publish
# probabilities within this share of its own (total variation)
FORGOTTEN_SHARE = 0.02


@dataclass(frozen=True)
class TaskModel:
    """Surgeme order and durations learned from annotated trials."""

    transitions: np.ndarray  # (k, k): P(next segment is j | segment i ends)
    mean_duration: np.ndarray  # (k,) seconds
    stages: np.ndarray  # (k,) sub-states per surgeme
    # (k,) share of annotated time: the belief of a decoder that knows nothing yet
    occupancy: np.ndarray
    weight: float = 1.0  # exponent on the classifier's probabilities
    segments: int = 0
    # share of the decoded probabilities in the published ones, the rest the classifier's own
    blend: float = 1.0
    # the decoder expects each surgeme to last this share of its annotated mean (below 1: it
    # follows a change sooner)
    duration_scale: float = 1.0

    def describe(self, classes: tuple[str, ...]) -> list[str]:
        """Lines for a model card."""
        lines = [
            f'- learned from {self.segments} annotated segments; exponent on the classifier '
            f'probabilities {self.weight:g}; published: {self.blend:g} of the decoded '
            f"probabilities, {1 - self.blend:g} of the classifier's; durations expected at "
            f'{self.duration_scale:g} of the annotated means below'
        ]
        for i, c in enumerate(classes):
            nxt = ', '.join(
                f'{classes[j]} {p:.2f}' for j, p in enumerate(self.transitions[i]) if p >= 0.05
            )
            lines.append(
                f'- {c}: mean {self.mean_duration[i]:.2f} s, {int(self.stages[i])} stages; next: '
                f'{nxt}'
            )
        return lines


def learn_task_model(
    trials: list[Trial],
    *,
    weight: float = 1.0,
    smoothing: float = 0.1,
    blend: float = 1.0,
    duration_scale: float = 1.0,
) -> TaskModel:
    """Transitions, durations and occupancy from the annotated segments of ``trials``.

    The model has a stage chain for every class of the trials' vocabulary, annotated or not.

    The classifier's probabilities serve as emission scores as they are:
    dividing them by the training class shares (the textbook scaled
    likelihood) cost about four points of frame accuracy on unseen YuMi
    operators, without gaining edit score.
    """
    n_classes = len(classes_of(trials))
    counts = np.full((n_classes, n_classes), smoothing)
    durations = [[] for _ in range(n_classes)]
    for trial in trials:
        ordered = trial.segments_in_order
        for seg in ordered:
            durations[seg.label].append(seg.end - seg.start)
        for a, b in pairwise(ordered):
            counts[a.label, b.label] += 1
    if not any(durations):
        raise CoreError('no annotated segments to learn a task model from')
    overall = np.concatenate([d for d in durations if d])
    mean = np.array([np.mean(d) if d else overall.mean() for d in durations])
    var = np.array([np.var(d) if len(d) > 1 else mean[i] ** 2 for i, d in enumerate(durations)])
    stages = np.clip(np.round(mean**2 / np.maximum(var, 1e-6)), 1, MAX_STAGES).astype(int)
    total = np.array([np.sum(d) for d in durations]) + 1e-9
    return TaskModel(
        counts / counts.sum(axis=1, keepdims=True),
        mean,
        stages,
        total / total.sum(),
        float(weight),
        int(sum(map(len, durations))),
        float(blend),
        float(duration_scale),
    )


def held_out_task_models(trials: list[Trial], weight: float = 1.0) -> dict[str, TaskModel]:
    """Map each subject to the task model learned from every other subject's trials."""
    subjects = sorted({t.subject for t in trials if t.segments})
    return {
        s: learn_task_model([t for t in trials if t.subject != s], weight=weight) for s in subjects
    }


class TaskDecoder:
    """Forward filter: push a frame's class probabilities, get decoded surgeme probabilities."""

    def __init__(self, model: TaskModel):
        self.model = model
        stages = model.stages
        self.owner = np.repeat(np.arange(len(stages)), stages)
        self.first = np.concatenate([[0], np.cumsum(stages)[:-1]])
        self.last = self.first + stages - 1
        self.rate = (stages / (model.mean_duration * model.duration_scale))[self.owner]
        # stages followed by a stage
        self.inner = np.setdiff1d(np.arange(len(self.owner)), self.last)
        self.inner_next = self.inner + 1
        start = model.occupancy[self.owner] / stages[self.owner]
        self.start = start / start.sum()
        # what the compiled filter (_task_filter.c) is handed at every frame, in its order
        self.chain = (
            c_array(self.rate),
            *(c_array(a, dtype=np.int64) for a in (self.inner, self.inner_next)),
            *(c_array(a, dtype=np.int64) for a in (self.first, self.last)),
            c_array(model.transitions),
        )
        self.owner = c_array(self.owner, dtype=np.int64)
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next frame starts from the occupancy prior."""
        self.belief: Optional[np.ndarray] = None
        self.stamp = -np.inf

    def predict(self, dt: float) -> np.ndarray:
        """Return the belief ``dt`` seconds later, before seeing a frame."""
        moved = np.empty(len(self.owner))
        _task_filter.predict(self.belief, float(dt), *self.chain, moved)
        return moved

    def leaving(self, dt: float, out: np.ndarray) -> np.ndarray:
        """Write into ``out`` the chance that each sub-state is left within ``dt``; return it."""
        np.multiply(self.rate, -dt, out=out)
        np.expm1(out, out=out)
        return np.negative(out, out=out)

    def smoothed(self, forward: np.ndarray, leave: np.ndarray, emission: np.ndarray) -> np.ndarray:
        """Return a frame's surgeme probabilities given the frames after it (forward-backward).

        ``forward``: its forward belief; ``leave`` and ``emission`` (frames, sub-states): each
        later frame's :meth:`leaving` over its time step and :meth:`likelihood` scores, oldest
        first. With no later frames, the forward belief's own surgeme probabilities.
        """
        surgemes = np.empty(len(self.model.stages))
        later = (c_array(a) for a in (forward, leave, emission))
        _task_filter.smooth(*later, *self.chain, self.owner, surgemes)
        return surgemes

    def restarts(self, stamp: float) -> bool:
        """Whether a frame stamped ``stamp`` starts the belief over (first frame, long gap)."""
        dt = stamp - self.stamp
        return self.belief is None or dt > RESTART_GAP_S or dt < 0

    def likelihood(self, probabilities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Return (emission score per sub-state, probabilities summing to 1) of a frame.

        Probabilities that are not finite or sum to nothing say nothing: uniform.
        """
        probabilities = c_array(probabilities)
        emission, normalised = np.empty(len(self.owner)), np.empty(len(probabilities))
        _task_filter.likelihood(
            probabilities,
            PROBABILITY_FLOOR,
            float(self.model.weight),
            self.owner,
            emission,
            normalised,
        )
        return emission, normalised

    def step(self, stamp: float, probabilities: np.ndarray) -> np.ndarray:
        """Return the decoded surgeme probabilities after a frame stamped ``stamp``."""
        return self.update(stamp, *self.likelihood(probabilities))

    def update(self, stamp: float, emission: np.ndarray, raw: np.ndarray) -> np.ndarray:
        """Return what :meth:`step` does, from the frame's :meth:`likelihood` already taken."""
        belief, surgemes = np.empty(len(self.owner)), np.empty(len(self.model.stages))
        restart = self.restarts(stamp)
        _task_filter.update(
            None if restart else self.belief,
            self.start,
            0.0 if restart else stamp - self.stamp,
            *self.chain,
            self.owner,
            c_array(emission),
            belief,
            surgemes,
        )
        self.belief = belief
        self.stamp = stamp
        return blend(surgemes, raw, self.model.blend)

    def surgemes(self, belief: np.ndarray) -> np.ndarray:
        """Return the surgeme probabilities of a sub-state belief."""
        return np.bincount(self.owner, weights=belief, minlength=len(self.model.stages))


class Forgetting:
    """Whether a decoder's belief still depends on the state it was in at one frame.

    Made after the decoder's step at that frame: one decoder starts there in each sub-state
    (a surgeme's stage) and is fed the frames the decoder is fed. The forward filter is linear
    before it normalises, so whatever belief the decoder might have held at that frame gives a
    mixture of those starts' beliefs: once each of them is within :data:`FORGOTTEN_SHARE` of
    the decoder's (total variation over the sub-states) and picks its surgeme, what it held no
    longer matters.
    """

    def __init__(self, decoder: TaskDecoder):
        self.decoder = decoder
        self.starts = []
        for state in range(len(decoder.owner)):
            start = TaskDecoder(decoder.model)
            start.belief = np.zeros(len(decoder.owner))
            start.belief[state], start.stamp = 1.0, decoder.stamp
            self.starts.append(start)

    def step(self, stamp: float, probabilities: np.ndarray) -> float:
        """Feed every start the frame the decoder has just stepped over.

        Return how far the starts are from the decoder: the largest total variation, or 1 when
        one of them picks another surgeme.
        """
        decoder = self.decoder
        emission, raw = decoder.likelihood(probabilities)
        label = int(np.argmax(decoder.surgemes(decoder.belief)))
        apart = 0.0
        for start in self.starts:
            start.update(stamp, emission, raw)
            if int(np.argmax(start.surgemes(start.belief))) != label:
                return 1.0
            apart = max(apart, 0.5 * float(np.abs(start.belief - decoder.belief).sum()))
        return apart


def blend(decoded: np.ndarray, raw: np.ndarray, share: float) -> np.ndarray:
    """Return the published probabilities: ``share`` of the decoded ones, the rest ``raw``.

    With ``share`` 1 the decoded probabilities come back unchanged (to the bit).
    """
    if share == 1.0:
        return decoded
    return share * decoded + (1.0 - share) * raw


def decoded_probabilities(
    model: TaskModel, stamps: np.ndarray, probabilities: np.ndarray
) -> np.ndarray:
    """Decode one trial's frames in order: the published probabilities (n, k) of each."""
    decoder = TaskDecoder(model)
    return np.array([decoder.step(s, p) for s, p in zip(stamps, probabilities, strict=True)])


def decode(model: TaskModel, stamps: np.ndarray, probabilities: np.ndarray) -> np.ndarray:
    """Decode one trial's frames in order: class indices as the recognizer would publish them."""
    return decoded_probabilities(model, stamps, probabilities).argmax(axis=1).astype(np.int64)


def decode_segments(model: TaskModel, probabilities: np.ndarray) -> np.ndarray:
    """Label one trial's segments in time order, each from its probabilities and those before it.

    The sequence-wise counterpart of :class:`TaskDecoder`: segment boundaries
    are given, so only the segment-to-segment transitions matter (a causal
    forward filter over segments, no durations).
    """
    labels = np.empty(len(probabilities), dtype=np.int64)
    belief = None
    for i, p in enumerate(np.asarray(probabilities, dtype=float)):
        prior = model.occupancy if belief is None else belief @ model.transitions
        belief = prior * (p + PROBABILITY_FLOOR) ** model.weight
        belief /= belief.sum()
        labels[i] = int(np.argmax(belief))
    return labels
