# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the recognizer says of itself: its health, why a window waits, its status snapshot.

The vocabulary the recognizer, the diagnostics decisions (:mod:`desk_ros.core.diagnosis`)
and the tools that read /diagnostics share.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal, Mapping, Union

from desk_ros.core.trial import ARMS

__all__ = [
    'Health',
    'INPUT_KINDS',
    'InputKind',
    'NOT_READY_LEVEL',
    'NO_INPUT_YET',
    'RecognizerStatus',
    'per_topic',
    'time_jump_text',
]

InputKind = Literal['pose', 'gripper']
INPUT_KINDS: tuple[InputKind, ...] = ('pose', 'gripper')
NO_INPUT_YET = 'no input yet'  # the recognizer's reason before its first window


class Health(IntEnum):
    """How well the recognizer is doing; the values are diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2


# why a window was not classified: counter, and how bad that is
NOT_READY_LEVEL = {
    'skipped_window_not_full': Health.WARN,
    'skipped_stale': Health.ERROR,
    'skipped_gripper_silent': Health.ERROR,
    'skipped_clock_skew': Health.ERROR,
    # an arm slower than training: lasts while the rate does (WARN for its first staleness limit)
    'skipped_sparse_input': Health.ERROR,
    'skipped_window_gap': Health.WARN,  # an outage still in the window: passes
    'waiting_gripper': Health.WARN,
}


@dataclass(frozen=True)
class RecognizerStatus:
    """A snapshot of the recognizer for diagnostics: what it does now, what it counted so far."""

    health: Health
    reason: str
    counts: dict[str, int]
    newest_pose: dict[str, float]  # arm -> newest accepted pose stamp (-inf: none)
    newest_gripper: dict[str, float]  # arm -> newest accepted gripper stamp (-inf: none)
    unlike_training: list[str] = field(default_factory=list)  # the envelope monitor's findings
    staleness_limit_s: float = 0.5
    reference_arm: str = 'left'
    # what runs: model backend, and 'on'/'off' of task decoding, confidence gate, outcome model
    running: dict[str, str] = field(default_factory=dict)
    last_time_jump_s: float = 0.0  # size of the newest time jump (s, signed; 0: none yet)
    # ``<arm>_<kind>`` -> seconds it has sent only refused samples (inputs refusing now)
    refused_for_s: dict[str, float] = field(default_factory=dict)


def time_jump_text(seconds: float) -> str:
    """Say how far time jumped: ``time jumped by +3600.0 s on every input``."""
    return f'time jumped by {seconds:+.1f} s on every input'


def per_topic(counts: Mapping[str, Union[int, str]], prefix: str) -> dict[str, int]:
    """Key the per-input counters ``<prefix>_<arm>_<kind>`` by ``<arm>/<kind>``.

    The counters are numbers, or their text as a /diagnostics message carries them.
    """
    return {
        f'{arm}/{kind}': int(counts.get(f'{prefix}_{arm}_{kind}', 0))
        for arm in ARMS
        for kind in INPUT_KINDS
    }
