# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Is the live input like the training data? Checks against a model's input envelope.

A model's manifest carries its training data's envelope
(:class:`desk_ros.core.manifest.InputEnvelope`), which :func:`input_envelope` learns from the
training trials when the model is written. :class:`EnvelopeMonitor` watches
the common frames the recognizer builds and says, in plain words, what
looks unlike that data:

- **range**: a channel with more than :data:`OUTSIDE_SHARE` of a period's
  samples outside the training range (0.1 to 99.9 percentile) widened by
  :data:`RANGE_MARGIN` of its span on each side: another robot's frame,
  other units, a different workspace;
- **inverted grippers**: both grippers read closed on a larger share of the
  input than any training trial showed, closer to what inverted grippers
  (1 = closed) would show; judged after :data:`GRIPPER_EVIDENCE_S` of
  input, since a shorter stretch of a real trial can look like anything
  (the training statistics are per whole trial, 129 to 308 s in the YuMi
  files; with 2 min of evidence one clean held-out operator was flagged,
  with 4 min none, while inverted grippers were flagged on every held-out
  subject from the fourth minute on);
- **stuck gripper**: a gripper reading unchanged for :data:`STUCK_FACTOR`
  times longer than any training trial held one.

These are warnings: the labels go on, flagged (a value that is physically
impossible is rejected before it gets here, see the recognizer).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from desk_ros.core.features import ANGLE_FEATURE_COLUMNS, FeatureSpec
from desk_ros.core.frames import ANGLE_COLUMNS, FEATURE_CHANNELS, wrap_near
from desk_ros.core.manifest import InputEnvelope
from desk_ros.core.spacing import SpacingLimits, training_limits
from desk_ros.core.trial import ARMS, REFERENCE_ARM, Trial

__all__ = [
    'CLOSED_BELOW',
    'EnvelopeMonitor',
    'GRIPPER_EVIDENCE_S',
    'LONGEST_STEP_S',
    'OUTSIDE_SHARE',
    'RANGE_BATCH',
    'RANGE_MARGIN',
    'STUCK_FACTOR',
    'gripper_shares',
    'input_envelope',
    'longest_hold',
    'training_spacing',
]

RANGE_MARGIN = 0.5  # the training range is widened by this share of its span on each side
OUTSIDE_SHARE = 0.2  # more than this share of a period's samples outside warns
CLOSED_BELOW = 0.5  # an opening below this is a closed gripper
# seconds of reference-arm input before the inverted-gripper check speaks
GRIPPER_EVIDENCE_S = 240.0
LONGEST_STEP_S = 1.0  # a longer step between reference samples counts as this long
STUCK_FACTOR = 1.5
RANGE_BATCH = 256  # frames of one arm checked against the range at once
_ANGLES = slice(ANGLE_COLUMNS[0], ANGLE_COLUMNS[-1] + 1)
assert ANGLE_COLUMNS == tuple(range(_ANGLES.start, _ANGLES.stop)), (
    'the angles are contiguous in a frame'
)


def gripper_shares(reference: np.ndarray, other: np.ndarray) -> tuple[float, float]:
    """(share with both grippers closed, share with both open) of paired openings."""
    closed = (np.asarray(reference) < CLOSED_BELOW) & (np.asarray(other) < CLOSED_BELOW)
    opened = (np.asarray(reference) >= CLOSED_BELOW) & (np.asarray(other) >= CLOSED_BELOW)
    return float(np.mean(closed)), float(np.mean(opened))


def longest_hold(time: np.ndarray, opening: np.ndarray) -> float:
    """Longest time (s) a gripper reading stayed unchanged in one series."""
    changes = np.flatnonzero(np.diff(opening) != 0) + 1
    edges = np.concatenate([[time[0]], time[changes], [time[-1]]])
    return float(np.max(np.diff(edges))) if len(edges) > 1 else 0.0


def input_envelope(
    trials: list[Trial], spec: FeatureSpec, reference_arm: str = REFERENCE_ARM
) -> InputEnvelope:
    """Per-channel statistics of every common frame of ``trials`` (left arm's channels first).

    Angles are wrapped into centre +- pi around ``spec``'s angle centres, as the features see them.
    The gripper statistics pair each reference-arm sample with the other
    arm's newest reading, as the live recognizer sees them.
    """
    columns = [
        np.concatenate([t.arms[arm].frame[:, c] for t in trials]) for arm in ARMS for c in range(7)
    ]
    for i, column in enumerate(ANGLE_FEATURE_COLUMNS):
        columns[column] = wrap_near(columns[column], spec.angle_centres[i])
    stat = lambda f: tuple(float(f(c)) for c in columns)  # noqa: E731
    return InputEnvelope(
        FEATURE_CHANNELS,
        minimum=stat(np.min),
        maximum=stat(np.max),
        low=stat(lambda c: np.percentile(c, 0.1)),
        high=stat(lambda c: np.percentile(c, 99.9)),
        mean=stat(np.mean),
        std=stat(np.std),
        samples=int(min(len(c) for c in columns)),
        **_gripper_statistics(trials, reference_arm),
        spacing=training_spacing(trials, spec, reference_arm),
    )


def training_spacing(
    trials: list[Trial], spec: FeatureSpec, reference_arm: str = REFERENCE_ARM
) -> Optional[SpacingLimits]:
    """Return what the windows of ``spec`` held in ``trials`` (None for a model without any)."""
    if spec.window_seconds is None:
        return None
    return training_limits(
        [[t.arms[a].time for a in ARMS] for t in trials],
        [t.arms[reference_arm].time for t in trials],
        spec.window_lengths,
    )


def _gripper_statistics(trials: list[Trial], reference_arm: str) -> dict[str, float]:
    shares, holds = [], []
    for trial in trials:
        reference = trial.arms[reference_arm]
        (other,) = [trial.arms[a] for a in ARMS if a != reference_arm]
        newest = np.searchsorted(other.time, reference.time, side='right') - 1
        paired = newest >= 0
        shares.append(gripper_shares(reference.frame[paired, 6], other.frame[newest[paired], 6]))
        holds += [longest_hold(trial.arms[a].time, trial.arms[a].frame[:, 6]) for a in ARMS]
    return {
        'gripper_both_closed_max': max(s[0] for s in shares),
        'gripper_both_open_min': min(s[1] for s in shares),
        'gripper_hold_max_s': max(holds),
    }


class EnvelopeMonitor:
    """Accumulates live frames and reports what is unlike the training data.

    ``envelope`` is the model's :class:`~desk_ros.core.model.InputEnvelope`,
    ``angle_centres`` the feature spec's (the envelope's angles are wrapped
    round them), ``arms`` the arms in channel order, reference arm named.
    """

    def __init__(
        self,
        envelope: InputEnvelope,
        angle_centres: tuple[float, ...],
        *,
        arms: tuple[str, ...],
        reference_arm: str,
    ):
        self.envelope = envelope
        self.arms = arms
        self.reference_arm = reference_arm
        self._index = {arm: i for i, arm in enumerate(arms)}
        low, high = np.asarray(envelope.low), np.asarray(envelope.high)
        margin = RANGE_MARGIN * (high - low)
        self.lower, self.upper = low - margin, high + margin
        self.centres = np.asarray(angle_centres, dtype=float).reshape(
            len(arms), len(ANGLE_COLUMNS)
        )
        self.inverted_above = (
            envelope.gripper_both_closed_max + envelope.gripper_both_open_min
        ) / 2
        self._outside = np.zeros(len(self.lower))
        self._seen = np.zeros(len(self.lower))
        self._sum = np.zeros(len(self.lower))
        self._pending: dict[str, list[np.ndarray]] = {arm: [] for arm in arms}
        self.reset_gripper_statistics()

    def reset_gripper_statistics(self) -> None:
        """Start the gripper checks over (the gripper's meaning changed)."""
        self._paired_s = 0.0
        self._both_closed_s = 0.0
        self._previous: Optional[float] = None  # stamp of the previous reference sample
        self._held = dict.fromkeys(self.arms)  # (opening, stamp it was first read)

    def push_frame(self, arm: str, stamp: float, frame: np.ndarray) -> None:
        """One accepted pose sample's common frame (7 values) of ``arm``.

        The range check runs on batches of :data:`RANGE_BATCH` frames (and on what is pending
        when :meth:`warnings` is called): numpy on one 7-value row would cost more than the
        check. ``frame`` is held until then, not copied: the caller must not change it.
        """
        pending = self._pending[arm]
        pending.append(frame)
        if len(pending) >= RANGE_BATCH:
            self._check_ranges(arm)
        if arm == self.reference_arm:
            openings = [self._held[a][0] for a in self.arms if self._held[a] is not None]
            previous, self._previous = self._previous, stamp
            if len(openings) == len(self.arms) and previous is not None and stamp > previous:
                step = min(stamp - previous, LONGEST_STEP_S)
                self._paired_s += step
                self._both_closed_s += step * all(o < CLOSED_BELOW for o in openings)

    def _check_ranges(self, arm: str) -> None:
        """Count the pending frames of ``arm`` inside and outside the training range."""
        pending = self._pending[arm]
        if not pending:
            return
        index = self._index[arm]
        values = np.array(pending, dtype=float)
        pending.clear()
        values[:, _ANGLES] = wrap_near(values[:, _ANGLES], self.centres[index])
        columns = slice(7 * index, 7 * index + 7)
        self._seen[columns] += len(values)
        self._sum[columns] += values.sum(axis=0)
        self._outside[columns] += np.count_nonzero(
            (values < self.lower[columns]) | (values > self.upper[columns]), axis=0
        )

    def push_gripper(self, arm: str, stamp: float, opening: float) -> None:
        """One accepted gripper reading (opening in [0, 1])."""
        held = self._held[arm]
        if held is None or held[0] != opening or stamp < held[1]:
            self._held[arm] = (opening, stamp)

    def warnings(self, newest_stamp: Optional[float]) -> list[str]:
        """Name what looks unlike training since the last call (range) or overall (grippers)."""
        for arm in self.arms:
            self._check_ranges(arm)
        found = []
        for i in np.flatnonzero(self._seen > 0):
            share = self._outside[i] / self._seen[i]
            if share > OUTSIDE_SHARE:
                found.append(
                    f'{self.envelope.channels[i]}: {100 * share:.0f} % of {int(self._seen[i])} '
                    'samples outside the training range '
                    f'{self.envelope.low[i]:.3g}..{self.envelope.high[i]:.3g} (mean '
                    f"{self._sum[i] / self._seen[i]:.3g}; another robot's frame or other units?)"
                )
        self._outside[:], self._seen[:], self._sum[:] = 0, 0, 0
        if self._paired_s >= GRIPPER_EVIDENCE_S:
            share = self._both_closed_s / self._paired_s
            if share > self.inverted_above:
                found.append(
                    f'grippers: both read closed {100 * share:.0f} % of the last '
                    f'{self._paired_s:.0f} s, at most '
                    f'{100 * self.envelope.gripper_both_closed_max:.0f} % in any training trial '
                    '(inverted grippers would show '
                    f'{100 * self.envelope.gripper_both_open_min:.0f} % or more): are '
                    'gripper_open and gripper_closed swapped?'
                )
        limit = STUCK_FACTOR * self.envelope.gripper_hold_max_s
        for arm in self.arms:
            held = self._held[arm]
            if (
                held is not None
                and newest_stamp is not None
                and limit > 0
                and newest_stamp - held[1] > limit
            ):
                found.append(
                    f'{arm}_gripper: reading {held[0]:.2f} unchanged for '
                    f'{newest_stamp - held[1]:.0f} s, at most '
                    f'{self.envelope.gripper_hold_max_s:.0f} s in training: stuck?'
                )
        return found
