# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS-free online recognizer: push samples in, get surgeme labels out.

The live node and bag replay both drive this class; its features come from
:func:`desk_ros.core.features.causal_series_features`, the same function that
builds the online training rows, so training and inference cannot drift.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
import math
from typing import Literal, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike

from desk_ros.core.arm_buffer import ArmBuffer
from desk_ros.core.envelope import EnvelopeMonitor
from desk_ros.core.errors import CoreError
from desk_ros.core.features import causal_series_features
from desk_ros.core.frames import angle_near, opening_from_reading, rpy_from_quaternion
from desk_ros.core.gaps import GapDetector
from desk_ros.core.labelling import Labeller, Recognition, SegmentSource
from desk_ros.core.model import RecognitionModel
from desk_ros.core.outage import OutageWatch
from desk_ros.core.readiness import window_problem
from desk_ros.core.recognizer_status import (
    INPUT_KINDS,
    NO_INPUT_YET,
    NOT_READY_LEVEL,
    Health,
    InputKind,
    RecognizerStatus,
    time_jump_text,
)
from desk_ros.core.timeline import JUMP_LIMIT_S, Timeline, Verdict
from desk_ros.core.trial import ARMS

__all__ = [
    'GRIPPER_TOLERANCE',
    'MAX_BUFFER_SAMPLES',
    'OnlineRecognizer',
    'POSITION_LIMIT_M',
    'QUATERNION_TOLERANCE',
    'TRIGGERS',
    'Trigger',
]

# a tool further than this from the robot's origin on any axis is implausible
POSITION_LIMIT_M = 10.0
QUATERNION_TOLERANCE = 0.1  # a quaternion whose norm is off 1 by more than this is refused
# a reading this share of the range beyond closed/open is clipped (and counted)
GRIPPER_TOLERANCE = 0.1
# the most samples an arm's buffer grows to when input outruns max_rate_hz (32 MB per arm)
MAX_BUFFER_SAMPLES = 1 << 18


# when a window is classified: at every reference-arm pose, or the newest window at a rate
Trigger = Literal['reference', 'rate']
TRIGGERS: tuple[Trigger, ...] = ('reference', 'rate')


class OnlineRecognizer:
    """Causal windows over both arms, classified by a recognition model.

    ``push_pose`` and ``push_gripper`` take header stamps in seconds; the
    gripper takes its raw reading, mapped through ``gripper_range``
    (closed, open) to an opening in [0, 1]. A pose of the reference arm
    triggers classification when ``trigger='reference'``; otherwise call
    :meth:`classify`. Every sample is checked in this order, and a refused
    one is counted under ``rejected_<why>_<arm>_<kind>`` and changes nothing:

    1. finite values; a position within :data:`POSITION_LIMIT_M`; a unit
       quaternion (within :data:`QUATERNION_TOLERANCE`); a gripper reading
       within its range (readings up to :data:`GRIPPER_TOLERANCE` of the
       range beyond it are clipped and counted as ``clipped_*``);
    2. its stamp, by the rule of :mod:`desk_ros.core.timeline` (unset stamps and
       outliers refused; a confirmed jump resets the window, ``time_jumps``);
    3. poses in order per arm (``out_of_order``).

    A window is classified only when every input is alive: each arm's pose
    and gripper have a sample no older than ``staleness_limit_s`` before the
    window's end. Otherwise the recognizer stays silent and says why
    (:meth:`status`). Gaps in each input's stamps are counted (``gaps_*``)
    with the samples estimated missing in them (``missing_*``); messages
    the transport reports lost are passed as ``lost`` (``lost_*``).
    """

    def __init__(
        self,
        model: RecognitionModel,
        *,
        staleness_limit_s: float = 0.5,
        trigger: Trigger = 'reference',
        max_rate_hz: float = 1000.0,
        decode: Optional[bool] = None,
        gripper_range: tuple[float, float] = (0.0, 1.0),
        jump_limit_s: float = JUMP_LIMIT_S,
        gate: bool = False,
        lag_s: float = 0.0,
        segments_from: SegmentSource = 'causal',
    ):
        self.labels = Labeller(
            model, decode=decode, lag_s=lag_s, gate=gate, segments_from=segments_from
        )
        if model.spec.window_seconds is None:
            raise CoreError('the model is not an online model (it has no window length)')
        if trigger not in TRIGGERS:
            raise CoreError(f"trigger must be 'reference' or 'rate', not {trigger!r}")
        self.model = model
        self.spec = model.spec
        self.reference_arm = model.reference_arm
        self.trigger = trigger
        self.max_rate_hz = max_rate_hz
        self.timeline = Timeline(jump_limit_s)
        self.monitor = EnvelopeMonitor(
            model.manifest.envelope,
            self.spec.angle_centres,
            arms=ARMS,
            reference_arm=self.reference_arm,
        )
        self.opening = dict.fromkeys(ARMS)
        self.gripper_stamp = dict.fromkeys(ARMS, -np.inf)
        self.gap_detectors = {(arm, kind): GapDetector() for arm in ARMS for kind in INPUT_KINDS}
        self.counts = Counter()
        self.refused_in_a_row = Counter()  # (arm, kind) -> refusals since its last accepted sample
        smoother, spacing = self.labels.smoother, model.manifest.envelope.spacing
        self.outage = OutageWatch(
            tuple(self.gap_detectors),
            self.spec.history_seconds,
            self.labels.decoder,
            lag_s=0.0 if smoother is None else smoother.lag_s,
            pause_held_s=np.inf if spacing is None else max(spacing.longest_step_s),
        )
        self.condition = (Health.WARN, NO_INPUT_YET)
        self.last_classified = -np.inf
        self.sparse_since = math.inf  # first stamp of the windows sparser than training, in a row
        self.last_time_jump_s = 0.0
        self.set_gripper_range(*gripper_range)
        self.buffers = {}
        self.set_staleness_limit(staleness_limit_s)

    @property
    def last_reason(self) -> str:
        """Why the newest window was or was not classified."""
        return self.condition[1]

    def set_gripper_range(self, closed: float, open_: float) -> None:
        """Set the raw gripper readings of a closed and an open gripper (they must differ)."""
        if not (np.isfinite(closed) and np.isfinite(open_)) or closed == open_:
            raise CoreError(
                f'gripper_closed ({closed}) and gripper_open ({open_}) must be finite and differ'
            )
        self.gripper_range = (float(closed), float(open_))
        self.monitor.reset_gripper_statistics()

    def set_staleness_limit(self, seconds: float) -> None:
        """Set how old an input's newest sample may be; buffers too small for it restart empty."""
        if not seconds > 0:
            raise CoreError(f'staleness limit must be positive, not {seconds}')
        self.staleness_limit_s = float(seconds)
        for detector in self.gap_detectors.values():  # a longer step is a silence
            detector.silence_s = self.staleness_limit_s
        capacity = int(np.ceil((self.spec.history_seconds + seconds) * self.max_rate_hz)) + 16
        capacity = min(capacity, MAX_BUFFER_SAMPLES)
        if self.buffers and all(b.capacity >= capacity for b in self.buffers.values()):
            return
        resized = bool(self.buffers)
        limits = self.model.manifest.envelope.spacing
        long_step = np.inf if limits is None else min(limits.tolerated_step_s)
        self.buffers = {arm: ArmBuffer(capacity, long_step) for arm in ARMS}
        if resized:
            self.reset(
                f'staleness limit raised to {seconds:g} s: buffers resized, window refilling',
                self.timeline.base or -np.inf,
            )

    def reset(self, reason: str, stamp: float) -> None:
        """Forget all pose samples from ``stamp`` on; the newest gripper readings stay.

        Labels until the windows have refilled are labelled over an outage (core/outage).
        """
        for arm in ARMS:
            self.buffers[arm].clear()
        self.labels.reset()  # frames waiting to be confirmed are dropped, not confirmed
        self.outage.restarted(reason, stamp)
        self.last_classified = -np.inf
        self.counts['resets'] += 1
        self.condition = (Health.WARN, reason)

    def status(self) -> RecognizerStatus:
        """Return a snapshot for diagnostics; the envelope's range checks start a new period."""
        newest = max([b.last for b in self.buffers.values()] + list(self.gripper_stamp.values()))
        return RecognizerStatus(
            self.condition[0],
            self.condition[1],
            dict(self.counts),
            {arm: self.buffers[arm].last for arm in ARMS},
            dict(self.gripper_stamp),
            self.monitor.warnings(newest if np.isfinite(newest) else None),
            self.staleness_limit_s,
            self.reference_arm,
            {'model_backend': self.model.backend, **self.labels.settings()},
            self.last_time_jump_s,
            self.refused_for_s(),
        )

    def reject(self, arm: str, kind: InputKind, why: str) -> None:
        """Count a refused sample of one input (also for the caller's checks: an empty message)."""
        self.counts[f'rejected_{why}_{arm}_{kind}'] += 1
        self.refused_in_a_row[arm, kind] += 1
        self.outage.refused((arm, kind), why)

    def refused_for_s(self) -> dict[str, float]:
        """Return how long each input has sent only refused samples (``<arm>_<kind>`` -> s).

        The refusals since its last accepted sample, at its usual step; only inputs refusing now.
        """
        return {
            f'{arm}_{kind}': run * (self.gap_detectors[arm, kind].step or 0.0)
            for (arm, kind), run in self.refused_in_a_row.items()
            if run
        }

    @property
    def refusing_too_long(self) -> bool:
        """Whether some input has sent only refused samples for the staleness limit or longer."""
        return bool(self.refused_in_a_row) and any(
            seconds >= self.staleness_limit_s for seconds in self.refused_for_s().values()
        )

    def push(
        self, arm: str, kind: InputKind, stamp: float, values: Sequence[float], *, lost: int = 0
    ) -> Optional[Recognition]:
        """Push one input message: a pose's seven values, or a gripper's reading (none: empty).

        Returns the recognition it triggers, if any.
        """
        if kind == 'pose':
            return self.push_pose(arm, stamp, values[:3], values[3:], lost=lost)
        if len(values):
            self.push_gripper(arm, stamp, values[0], lost=lost)
        else:
            self.reject(arm, 'gripper', 'empty')
        return None

    def push_gripper(self, arm: str, stamp: float, reading: float, *, lost: int = 0) -> bool:
        """Record an arm's raw gripper reading; False if rejected."""
        reading = float(reading)
        if not self._received(
            arm, 'gripper', lost=lost, finite=math.isfinite(reading) and math.isfinite(stamp)
        ):
            return False
        opening = opening_from_reading(reading, *self.gripper_range)
        if not -GRIPPER_TOLERANCE <= opening <= 1 + GRIPPER_TOLERANCE:
            self.reject(arm, 'gripper', 'out_of_range')
            return False
        if not self._accept_time(arm, 'gripper', stamp):
            return False
        if not 0.0 <= opening <= 1.0:
            self.counts[f'clipped_{arm}_gripper'] += 1
            opening = min(max(opening, 0.0), 1.0)
        if stamp <= self.buffers[arm].last:
            # the pose of this stamp (or a later one) already used the previous opening
            self.counts[f'late_{arm}_gripper'] += 1
        self._count_gap(arm, 'gripper', stamp=stamp, lost=lost)
        self.opening[arm] = opening
        self.gripper_stamp[arm] = max(self.gripper_stamp[arm], stamp)
        self.monitor.push_gripper(arm, stamp, opening)
        return True

    def push_pose(
        self,
        arm: str,
        stamp: float,
        position: ArrayLike,
        quaternion_xyzw: ArrayLike,
        *,
        lost: int = 0,
    ) -> Optional[Recognition]:
        """Record a pose; returns a recognition when this pose triggers one."""
        # plain floats: numpy on one 7-value row costs more than the rest of the sample's work
        x, y, z = (float(v) for v in position)
        qx, qy, qz, qw = (float(v) for v in quaternion_xyzw)
        if not self._received(
            arm,
            'pose',
            lost=lost,
            finite=all(map(math.isfinite, (x, y, z, qx, qy, qz, qw, stamp))),
        ):
            return None
        if max(abs(x), abs(y), abs(z)) > POSITION_LIMIT_M:
            self.reject(arm, 'pose', 'implausible_position')
            return None
        if abs(math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw) - 1.0) > QUATERNION_TOLERANCE:
            self.reject(arm, 'pose', 'non_unit_quaternion')
            return None
        if not self._accept_time(arm, 'pose', stamp):
            return None
        if self.opening[arm] is None:
            self.counts[f'waiting_gripper_{arm}'] += 1
            self.condition = (Health.WARN, f'no gripper reading yet for the {arm} arm')
            return None
        buffer = self.buffers[arm]
        if stamp <= buffer.last:
            self.reject(arm, 'pose', 'out_of_order')
            return None
        if stamp <= self.last_classified:
            # a window ending at a later stamp was classified without this sample
            self.counts[f'late_{arm}_pose'] += 1
        self._count_gap(arm, 'pose', stamp=stamp, lost=lost)
        if len(buffer) == buffer.capacity and buffer.first > stamp - self.history_needed_s:
            buffer = self._grow(arm)
        rpy = rpy_from_quaternion(qx, qy, qz, qw)
        if len(buffer):
            # unwrap the orientation against the previous sample, as the readers do
            previous = buffer.newest_frame[3:6].tolist()
            rpy = tuple(angle_near(a, b) for a, b in zip(rpy, previous, strict=True))
        frame = np.array((x, y, z, *rpy, self.opening[arm]))
        buffer.push(stamp, frame)
        self.monitor.push_frame(arm, stamp, frame)
        if self.trigger == 'reference' and arm == self.reference_arm:
            return self.classify(stamp)
        return None

    @property
    def history_needed_s(self) -> float:
        """Seconds of samples a buffer must hold: the longest window and the staleness limit."""
        return self.spec.history_seconds + self.staleness_limit_s

    def _grow(self, arm: str) -> ArmBuffer:
        """Double a full buffer whose samples span less than the history needed.

        Input faster than ``max_rate_hz`` would otherwise push out samples the window still
        holds, and the labels would come from a shorter history than the model was trained on.
        """
        buffer = self.buffers[arm]
        if buffer.capacity < MAX_BUFFER_SAMPLES:
            buffer = buffer.grown(min(2 * buffer.capacity, MAX_BUFFER_SAMPLES))
            self.buffers[arm] = buffer
            self.counts[f'buffer_grown_{arm}'] += 1
        else:
            self.counts[f'buffer_full_{arm}'] += 1
        return buffer

    def _received(self, arm: str, kind: InputKind, *, lost: int, finite: bool) -> bool:
        self.counts[f'received_{arm}_{kind}'] += 1
        if lost:
            self.counts[f'lost_{arm}_{kind}'] += lost
        if not finite:
            self.reject(arm, kind, 'nonfinite')
        return bool(finite)

    def _accept_time(self, arm: str, kind: InputKind, stamp: float) -> bool:
        verdict = self.timeline.check((arm, kind), stamp)
        if verdict is Verdict.ACCEPT:
            return True
        if verdict is Verdict.REBASE:
            self.counts['time_jumps'] += 1
            self.last_time_jump_s = self.timeline.last_jump_s
            for detector in self.gap_detectors.values():
                detector.restart()
            # readings of the old timeline say nothing of the new
            self.gripper_stamp = dict.fromkeys(ARMS, -np.inf)
            self.monitor.reset_gripper_statistics()
            self.reset(f'{time_jump_text(self.last_time_jump_s)}: window reset', stamp)
            return True
        self.reject(arm, kind, verdict.value)
        return False

    def _count_gap(self, arm: str, kind: InputKind, *, stamp: float, lost: int) -> None:
        """Count an accepted sample's gap or silence; it ends a run of the input's refusals."""
        self.refused_in_a_row.pop((arm, kind), None)
        detector = self.gap_detectors[arm, kind]
        silences, previous = detector.silences, detector.last
        missing = detector.push(stamp, lost)
        silent = detector.silences > silences
        if silent:  # reported while it lasted: no samples missing
            self.counts[f'silences_{arm}_{kind}'] += 1
        elif missing:
            self.counts[f'gaps_{arm}_{kind}'] += 1
            self.counts[f'missing_{arm}_{kind}'] += missing
        self.outage.accepted(
            (arm, kind),
            stamp,
            lost=lost,
            silence_s=stamp - previous if silent else None,
            staleness_limit_s=self.staleness_limit_s,
        )

    def why_not_ready(self, stamp: float) -> Optional[tuple[str, str]]:
        """Return (counter, reason) of what stops a window ending at ``stamp``; None if nothing."""
        return window_problem(
            self.buffers,
            self.gripper_stamp,
            stamp,
            spec=self.spec,
            staleness_limit_s=self.staleness_limit_s,
            reference_arm=self.reference_arm,
            spacing=self.model.manifest.envelope.spacing,
        )

    def classify(self, stamp: Optional[float] = None) -> Optional[Recognition]:
        """Classify the window ending at ``stamp`` (default: the newest reference stamp)."""
        stamp = self.buffers[self.reference_arm].last if stamp is None else stamp
        if stamp <= self.last_classified:
            # nothing new since the last label: the same window again would repeat it under an old
            # stamp and make the decoder count the same evidence twice
            self.counts['skipped_no_new_input'] += 1
            return None
        not_ready = self.why_not_ready(stamp)
        if not_ready is not None:
            counter, reason = not_ready
            self.counts[counter] += 1
            self.condition = (self._not_ready_level(counter, stamp), reason)
            return None
        self.sparse_since = math.inf
        features = causal_series_features(
            [self.buffers[a].view() for a in ARMS], np.array([stamp]), self.spec
        )
        raw = self.model.predict_proba(features)[0]
        published, index, confirmed = self.labels.label(stamp, raw, features)
        if self.labels.smoother is not None:
            self.counts['confirmed'] += len(confirmed)
        self.counts['classified'] += 1
        self.last_classified = stamp
        held = self.outage.holds(stamp, raw)
        if held is None:
            self.condition = (Health.OK, 'classifying')
        else:
            self.counts['labelled_over_outage'] += 1
            self.condition = (Health.WARN, held)
        recognition = Recognition(
            stamp,
            self.model.classes[index],
            index,
            published,
            int(raw.argmax()),
            raw,
            np.array([self.buffers[a].frame_at(stamp) for a in ARMS]),
            confirmed,
        )
        events = self.labels.segment_events(recognition)
        if not events:
            return recognition
        self.counts['segments_ended'] += sum(e.kind == 'end' for e in events)
        return replace(recognition, events=tuple(events))

    def _not_ready_level(self, counter: str, stamp: float) -> Health:
        """Return the level of a window left unlabelled for ``counter``'s reason.

        An arm sampled sparser than in training is an error once its windows have been for the
        staleness limit, a warning before: a recording's own few slow steps (0.5 % of the
        Taurus's windows, by the limit's definition) withhold labels, but no input is wrong.
        """
        if counter != 'skipped_sparse_input':
            self.sparse_since = math.inf
            return NOT_READY_LEVEL[counter]
        self.sparse_since = min(self.sparse_since, stamp)
        if stamp - self.sparse_since >= self.staleness_limit_s:
            return Health.ERROR
        return Health.WARN
