# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Header stamps: seconds as the core computes with them, nanoseconds as messages carry them.

A ``builtin_interfaces/Time`` (of rclpy or of rosbags, alike) is ``sec`` and ``nanosec``; the
core works in float seconds and names a frame by its stamp's integer nanoseconds, so that a
label and the pose that triggered it match exactly however often they cross the wire.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

__all__ = [
    'NANOSECONDS',
    'Stamp',
    'as_stamped',
    'sec_nanosec',
    'seconds',
    'stamp_key',
    'stamp_seconds',
    'time_key',
]

NANOSECONDS = 1_000_000_000


class Stamp(Protocol):
    """A ``builtin_interfaces/Time``, whichever library made it."""

    sec: int
    nanosec: int


def seconds(sec: int, nanosec: int) -> float:
    """Return the seconds of a stamp's ``sec`` and ``nanosec`` fields."""
    return sec + nanosec * 1e-9


def stamp_seconds(stamp: Stamp) -> float:
    """Return the seconds of a ``builtin_interfaces/Time`` (rclpy or rosbags message)."""
    return seconds(stamp.sec, stamp.nanosec)


def stamp_key(seconds: float) -> int:
    """Return the integer nanoseconds of a stamp in seconds: how a label names its pose."""
    sec, nanosec = sec_nanosec(seconds)
    return sec * NANOSECONDS + nanosec


def time_key(stamp: Stamp) -> int:
    """Return the integer nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def sec_nanosec(seconds: float) -> tuple[int, int]:
    """Return the (sec, nanosec) fields of a ``builtin_interfaces/Time`` for ``seconds``.

    The fraction is taken apart from the whole seconds (exact in floating point), so that the
    seconds of the fields (:func:`seconds`) give these fields back: a time that went through
    a stamp once is the same float however often it crosses the wire or a bag again.
    """
    sec = math.floor(seconds)
    nanosec = round((seconds - sec) * NANOSECONDS)
    if nanosec == NANOSECONDS:
        return sec + 1, 0
    return sec, nanosec


def as_stamped(times: np.ndarray) -> np.ndarray:
    """Return ``times`` (s) as header stamps hold them: :func:`seconds` of :func:`sec_nanosec`.

    For readers of other clocks' files (DESK text files), so that their times are the floats a
    bag of the same recording gives, to the bit.
    """
    times = np.asarray(times, dtype=float)
    sec = np.floor(times)
    nanosec = np.round((times - sec) * NANOSECONDS)
    carry = nanosec == NANOSECONDS
    return np.where(carry, sec + 1, sec) + np.where(carry, 0.0, nanosec) * 1e-9
