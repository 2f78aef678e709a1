# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""From a classified frame's probabilities to its labels and segment events.

The causal label (the task decoder's, or the classifier's own), the confirmed stream (the
fixed-lag smoother, over the lagged classifier where the model has one), the confidence gate,
and the segment tracker with the labels it follows. :class:`~desk_ros.core.recognizer.
OnlineRecognizer` owns one :class:`Labeller` and hands it each window's probabilities.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
import math
from typing import Literal, Optional

import numpy as np

from desk_ros.core.confirmed import Confirmed, ConfirmedSetting, FixedLagSmoother
from desk_ros.core.decoder import TaskDecoder
from desk_ros.core.errors import CoreError
from desk_ros.core.model import RecognitionModel
from desk_ros.core.segments import ConfidenceGate, SegmentEvent, SegmentTracker

__all__ = [
    'Labeller',
    'Recognition',
    'SEGMENT_SOURCES',
    'SegmentSource',
    'confirming_setting',
]

# which labels segment events follow: the causal ones (at once) or the confirmed ones (surer, lag
# seconds later)
SegmentSource = Literal['causal', 'confirmed']
SEGMENT_SOURCES: tuple[SegmentSource, ...] = ('causal', 'confirmed')


@dataclass(frozen=True)
class Recognition:
    """One classified frame: the published surgeme (decoded if decoding is on), the raw one.

    ``index`` is the most probable of ``probabilities`` unless the confidence gate holds the
    previous label; ``arm_frames`` (arms, 7) are the arms' frames at ``stamp``, what
    :meth:`Labeller.segment_events` judges an attempt by.
    """

    stamp: float
    label: str
    index: int
    probabilities: np.ndarray
    raw_index: int
    raw_probabilities: np.ndarray
    arm_frames: np.ndarray
    # the earlier frames this one confirms (``lag_s`` old), oldest first; () without a lag
    confirmed: tuple[Confirmed, ...] = ()
    # the segment events this frame issues (an attempt started or ended), in order
    events: tuple[SegmentEvent, ...] = ()


def confirming_setting(model: RecognitionModel, lag_s: float) -> Optional[ConfirmedSetting]:
    """Return how a recognizer with ``lag_s`` confirms labels under ``model`` (None: it does not).

    At the model's own lag, as the model says (its lagged classifier, its blend); at another,
    or with a model that says nothing, the smoother over the causal classifier, blended as the
    task model blends.
    """
    if lag_s <= 0:
        return None
    own = model.manifest.confirmed
    if own is not None and math.isclose(own.setting.lag_s, lag_s, abs_tol=1e-9):
        return replace(own.setting, lag_s=float(lag_s))
    return ConfirmedSetting(float(lag_s), 'causal', model.task_model.blend)


def _on(running: bool) -> str:
    return 'on' if running else 'off'


class Labeller:
    """Labels classified frames in order: causal at once, confirmed ``lag_s`` later."""

    def __init__(
        self,
        model: RecognitionModel,
        *,
        decode: Optional[bool],
        lag_s: float,
        gate: bool,
        segments_from: SegmentSource,
    ):
        """Set up the decoder, smoother, gate and segment tracker; refuse what ``model`` lacks.

        Raises:
            CoreError: decoding, a gate or confirmed segments asked of a model without them, a
                lag that is not 0 or a positive number, an unknown ``segments_from``.
        """
        if decode is None:
            decode = model.task_model is not None
        if decode and model.task_model is None:
            raise CoreError('decoding asked for, but the model carries no task model (retrain it)')
        if not (math.isfinite(lag_s) and lag_s >= 0):
            raise CoreError(f'lag must be 0 (off) or a positive number of seconds, not {lag_s}')
        self.decoder = TaskDecoder(model.task_model) if decode else None
        # confirmed labels smooth behind the task decoder: without decoding there are none
        self.confirming = confirming_setting(model, lag_s) if self.decoder else None
        self.smoother = (
            FixedLagSmoother(self.decoder, lag_s, self.confirming.blend)
            if self.confirming is not None
            else None
        )
        self.lagged = (
            model.lagged
            if self.confirming is not None and self.confirming.source == 'lagged'
            else None
        )
        if gate and model.manifest.gate_thresholds is None:
            raise CoreError(
                'the confidence gate asked for, but the model carries no thresholds (retrain it)'
            )
        self.gate = ConfidenceGate(model.manifest.gate_thresholds) if gate else None
        if segments_from not in SEGMENT_SOURCES:
            raise CoreError(
                f"segments come from 'causal' or 'confirmed' labels, not {segments_from!r}"
            )
        if segments_from == 'confirmed' and self.smoother is None:
            raise CoreError(
                'segment events from confirmed labels need them: a lag above 0 and decoding'
            )
        self.segments_from = segments_from
        # (stamp, arms' frames) of each labelled frame not yet confirmed, for its segment events
        self.waiting_frames: deque[tuple[float, np.ndarray]] = deque()
        self.segments = SegmentTracker(model.classes, model.manifest.outcome_model)

    def settings(self) -> dict[str, str]:
        """Say what runs, for diagnostics: decoding, confirmed labels, gate, outcome, segments."""
        return {
            'task_decoding': _on(self.decoder is not None),
            'confirmed_labels': 'off' if self.confirming is None else self.confirming.describe(),
            'confidence_gate': _on(self.gate is not None),
            'outcome_model': _on(self.segments.outcome is not None),
            'segment_events_from': f'{self.segments_from} labels',
        }

    def reset(self) -> None:
        """Start over: frames waiting to be confirmed are dropped, an open segment interrupted."""
        if self.smoother is not None:
            self.smoother.reset()
        elif self.decoder is not None:
            self.decoder.reset()
        if self.gate is not None:
            self.gate.reset()
        self.segments.interrupt()
        self.waiting_frames.clear()

    def label(
        self, stamp: float, raw: np.ndarray, features: np.ndarray
    ) -> tuple[np.ndarray, int, tuple[Confirmed, ...]]:
        """Label the frame at ``stamp`` from its classifier's ``raw`` probabilities.

        Returns the published probabilities, the published label's index and the earlier
        frames this one confirms, oldest first. ``features`` (the window's row) feed the lagged
        classifier, where there is one.
        """
        confirmed: tuple[Confirmed, ...] = ()
        if self.smoother is not None:
            lagged = None if self.lagged is None else self.lagged.predict_proba(features)[0]
            published, done = self.smoother.step(stamp, raw, lagged)
            confirmed = tuple(done)
        elif self.decoder is not None:
            published = self.decoder.step(stamp, raw)
        else:
            published = raw
        index = int(published.argmax()) if self.gate is None else self.gate.step(published)
        return published, index, confirmed

    def segment_events(self, recognition: Recognition) -> list[SegmentEvent]:
        """Return the segment events a recognition issues (once per recognition, in order)."""
        if self.segments_from == 'causal':
            return self.segments.push(
                recognition.stamp,
                recognition.index,
                probabilities=recognition.probabilities,
                frames=recognition.arm_frames,
            )
        # segments of the confirmed labels: each confirmed frame, with its arms' frames
        self.waiting_frames.append((recognition.stamp, recognition.arm_frames))
        events = []
        for confirmed in recognition.confirmed:
            while self.waiting_frames[0][0] < confirmed.stamp:
                self.waiting_frames.popleft()
            _, frames = self.waiting_frames.popleft()
            probabilities = confirmed.probabilities
            events += self.segments.push(
                confirmed.stamp,
                int(np.argmax(probabilities)),
                probabilities=probabilities,
                frames=frames,
                issued=confirmed.confirmed_at,
            )
        return events
