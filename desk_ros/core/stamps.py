# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Header stamps: seconds as the core computes with them, nanoseconds as messages carry them.

A ``builtin_interfaces/Time`` (of rclpy or of rosbags, alike) is ``sec`` and ``nanosec``; the
core works in float seconds and names a frame by its stamp's integer nanoseconds, so that a
label and the pose that triggered it match exactly however often they cross the wire.
"""

from __future__ import annotations

from typing import Protocol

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
    return int(round(seconds * NANOSECONDS))


def time_key(stamp: Stamp) -> int:
    """Return the integer nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * NANOSECONDS + stamp.nanosec


def sec_nanosec(seconds: float) -> tuple[int, int]:
    """Return the (sec, nanosec) fields of a ``builtin_interfaces/Time`` for ``seconds``."""
    return divmod(stamp_key(seconds), NANOSECONDS)
