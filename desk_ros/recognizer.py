"""The ROS-free online recognizer: push samples in, get surgeme labels out.

The live node and bag replay both drive this class; its features come from
:func:`desk_ros.features.causal_series_features`, the same function that
builds the online training rows, so training and inference cannot drift.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Optional

import numpy as np

from desk_ros.decoder import TaskDecoder
from desk_ros.features import causal_series_features
from desk_ros.frames import matrix_from_quaternion, rpy_from_matrix, wrap_near
from desk_ros.gaps import GapDetector
from desk_ros.model import RecognitionModel
from desk_ros.trial import ARMS


class ArmBuffer:
    """A preallocated ring of (stamp, 7-value frame) samples.

    Every sample is written twice, ``capacity`` apart, so the newest
    ``len(self)`` samples are always one contiguous view: no copy per frame.
    """

    def __init__(self, capacity: int):
        self.capacity = capacity
        self._time = np.empty(2 * capacity)
        self._frame = np.empty((2 * capacity, 7))
        self.clear()

    def clear(self) -> None:
        """Forget every sample."""
        self._head = 0
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def push(self, stamp: float, frame: np.ndarray) -> None:
        """Append one sample (the oldest falls out when full)."""
        for index in (self._head, self._head + self.capacity):
            self._time[index] = stamp
            self._frame[index] = frame
        self._head = (self._head + 1) % self.capacity
        self._count = min(self._count + 1, self.capacity)

    def view(self) -> tuple[np.ndarray, np.ndarray]:
        """The held samples, oldest first, as (time, frame) views."""
        end = self._head + self.capacity
        return self._time[end - self._count:end], self._frame[end - self._count:end]

    @property
    def first(self) -> float:
        return float(self._time[self._head + self.capacity - self._count]) if self._count else np.inf

    @property
    def last(self) -> float:
        return float(self._time[self._head + self.capacity - 1]) if self._count else -np.inf

    @property
    def newest_frame(self) -> np.ndarray:
        return self._frame[self._head + self.capacity - 1]


INPUT_KINDS = ('pose', 'gripper')


def per_topic(counts: dict, prefix: str) -> dict:
    """The per-input counters ``<prefix>_<arm>_<kind>`` of :class:`OnlineRecognizer` keyed by ``<arm>/<kind>``."""
    return {f'{arm}/{kind}': int(counts.get(f'{prefix}_{arm}_{kind}', 0)) for arm in ARMS for kind in INPUT_KINDS}


def stamp_seconds(stamp) -> float:
    """Seconds of a ``builtin_interfaces/Time`` (rclpy or rosbags message)."""
    return stamp.sec + stamp.nanosec * 1e-9


def stamp_key(seconds: float) -> int:
    """Integer nanoseconds of a stamp in seconds: how a label names its triggering pose."""
    return int(round(seconds * 1e9))


@dataclass(frozen=True)
class Recognition:
    """One classified frame: the published surgeme (decoded when decoding is on) and the classifier's own."""

    stamp: float
    label: str
    index: int
    probabilities: np.ndarray
    raw_index: int
    raw_probabilities: np.ndarray


def pose_frame(position, quaternion_xyzw, opening: float) -> np.ndarray:
    """The 7-value common frame of one pose and gripper opening."""
    rpy = rpy_from_matrix(matrix_from_quaternion(np.asarray(quaternion_xyzw, dtype=float)[None]))[0]
    return np.concatenate([np.asarray(position, dtype=float), rpy, [opening]])


class OnlineRecognizer:
    """Causal windows over both arms, classified by a model (:class:`~desk_ros.model.RecognitionModel`).

    ``push_pose`` and ``push_gripper`` take header stamps in seconds. A
    pose of the reference arm triggers classification when
    ``trigger='reference'``; otherwise call :meth:`classify`. A stamp more
    than ``jump_back_s`` older than an arm's newest one (a looping bag)
    resets every buffer; a smaller step back is rejected as out of order.
    Gaps in each input's stamps are counted (``gaps_<arm>_<kind>``) with
    the samples estimated missing in them (``missing_<arm>_<kind>``): input
    lost on the way or never sent.
    """

    def __init__(self, model: RecognitionModel, staleness_limit_s: float = 0.5, trigger: str = 'reference',
                 max_rate_hz: float = 1000.0, jump_back_s: float = 0.5, decode: Optional[bool] = None):
        if decode is None:
            decode = model.task_model is not None
        if decode and model.task_model is None:
            raise ValueError('decoding asked for, but the model carries no task model (retrain it)')
        self.decoder = TaskDecoder(model.task_model) if decode else None
        if model.spec.window_seconds is None:
            raise ValueError('the model is not an online model (it has no window length)')
        if trigger not in ('reference', 'rate'):
            raise ValueError(f"trigger must be 'reference' or 'rate', not {trigger!r}")
        self.model = model
        self.spec = model.spec
        self.reference_arm = model.reference_arm
        self.staleness_limit_s = staleness_limit_s
        self.trigger = trigger
        self.jump_back_s = jump_back_s
        capacity = int(np.ceil((self.spec.history_seconds + staleness_limit_s) * max_rate_hz)) + 16
        self.buffers = {arm: ArmBuffer(capacity) for arm in ARMS}
        self.opening = {arm: None for arm in ARMS}
        self.gap_detectors = {(arm, kind): GapDetector(jump_back_s) for arm in ARMS for kind in INPUT_KINDS}
        self.counts = Counter()
        self.last_reason = 'no input yet'
        self.last_classified = -np.inf

    def reset(self) -> None:
        """Forget all pose samples; the newest gripper readings stay the arms' state."""
        for arm in ARMS:
            self.buffers[arm].clear()
        if self.decoder is not None:
            self.decoder.reset()
        self.last_classified = -np.inf
        self.counts['resets'] += 1

    def push_gripper(self, arm: str, stamp: float, opening: float) -> bool:
        """Record an arm's gripper opening in [0, 1]; False if rejected."""
        self.counts[f'received_{arm}_gripper'] += 1
        if not np.isfinite(opening) or not np.isfinite(stamp):
            self.counts[f'rejected_nonfinite_{arm}_gripper'] += 1
            return False
        if self.buffers[arm].last - self.jump_back_s <= stamp <= self.buffers[arm].last:
            # the pose of this stamp (or a later one) already used the previous opening
            self.counts[f'late_{arm}_gripper'] += 1
        self._count_gap(arm, 'gripper', stamp)
        self.opening[arm] = float(min(max(opening, 0.0), 1.0))
        return True

    def push_pose(self, arm: str, stamp: float, position, quaternion_xyzw) -> Optional[Recognition]:
        """Record a pose; returns a recognition when this pose triggers one."""
        self.counts[f'received_{arm}_pose'] += 1
        values = np.concatenate([np.asarray(position, dtype=float), np.asarray(quaternion_xyzw, dtype=float)])
        if not (np.all(np.isfinite(values)) and np.isfinite(stamp)):
            self.counts[f'rejected_nonfinite_{arm}_pose'] += 1
            return None
        if np.linalg.norm(values[3:]) < 1e-6:
            self.counts[f'rejected_zero_quaternion_{arm}_pose'] += 1
            return None
        if self.opening[arm] is None:
            self.counts[f'waiting_gripper_{arm}'] += 1
            self.last_reason = f'no gripper reading yet for the {arm} arm'
            return None
        buffer = self.buffers[arm]
        if stamp <= buffer.last:
            if stamp >= buffer.last - self.jump_back_s:
                self.counts[f'rejected_out_of_order_{arm}_pose'] += 1
                return None
            self.reset()
            self.last_reason = f'time jumped back on the {arm} arm: window reset'
        if stamp <= self.last_classified:
            # a window ending at a later stamp was classified without this sample
            self.counts[f'late_{arm}_pose'] += 1
        self._count_gap(arm, 'pose', stamp)
        frame = pose_frame(values[:3], values[3:], self.opening[arm])
        if len(buffer):
            # unwrap the orientation against the previous sample, as the readers do
            frame[3:6] = wrap_near(frame[3:6], buffer.newest_frame[3:6])
        buffer.push(stamp, frame)
        if self.trigger == 'reference' and arm == self.reference_arm:
            return self.classify(stamp)
        return None

    def _count_gap(self, arm: str, kind: str, stamp: float) -> None:
        missing = self.gap_detectors[arm, kind].push(stamp)
        if missing:
            self.counts[f'gaps_{arm}_{kind}'] += 1
            self.counts[f'missing_{arm}_{kind}'] += missing

    def ready(self, stamp: float) -> Optional[tuple[str, str]]:
        """None when a window ending at ``stamp`` can be classified, else (counter name, why not)."""
        for arm in ARMS:
            buffer = self.buffers[arm]
            if len(buffer) == 0 or buffer.first > stamp - self.spec.window_seconds:
                return ('skipped_window_not_full',
                        f'window not full: the {arm} arm has less than {self.spec.window_seconds:g} s of samples')
            if buffer.last < stamp - self.staleness_limit_s:
                return 'skipped_stale', f'the {arm} arm is stale: newest sample {stamp - buffer.last:.3f} s old'
        return None

    def classify(self, stamp: Optional[float] = None) -> Optional[Recognition]:
        """Classify the window ending at ``stamp`` (default: the newest reference stamp)."""
        stamp = self.buffers[self.reference_arm].last if stamp is None else stamp
        if stamp <= self.last_classified:
            # nothing new since the last label: the same window again would repeat it under an old
            # stamp and make the decoder count the same evidence twice
            self.counts['skipped_no_new_input'] += 1
            return None
        not_ready = self.ready(stamp)
        if not_ready is not None:
            counter, self.last_reason = not_ready
            self.counts[counter] += 1
            return None
        features = causal_series_features([self.buffers[a].view() for a in ARMS], np.array([stamp]), self.spec)
        raw = self.model.predict_proba(features)[0]
        published = raw if self.decoder is None else self.decoder.step(stamp, raw)
        index = int(np.argmax(published))
        self.counts['classified'] += 1
        self.last_classified = stamp
        self.last_reason = 'classifying'
        return Recognition(stamp, self.model.classes[index], index, published, int(np.argmax(raw)), raw)
