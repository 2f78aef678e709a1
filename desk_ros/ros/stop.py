# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""How the node stops: Ctrl-C and SIGTERM end the spin between callbacks, never inside one.

rclpy's own handlers shut the context down the moment a signal lands: a callback that is
publishing a label or logging at that moment fails ("publisher's context is invalid",
"Failed to publish log message to rosout"), which under load is often. Here a first SIGINT or
SIGTERM only asks to stop; the spin loop sees it once the running callback has returned, and
the node is destroyed and rclpy shut down in order. A second signal stops at once
(KeyboardInterrupt), as a second Ctrl-C does anywhere; one that comes within ``REPEAT_S`` of
the first is the same request sent twice (``ros2 launch`` passes on the Ctrl-C the terminal
already sent the node; the kernel can repeat a parent-death signal, :mod:`desk_ros.ros.parent`),
and a KeyboardInterrupt there would land anywhere in the orderly stop, in a finaliser too.
"""

from __future__ import annotations

import signal
import time
from types import FrameType
from typing import Callable, Optional

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

__all__ = ['REPEAT_S', 'STOP_SIGNALS', 'StopRequest', 'spin_until_stopped']

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# how long the spin waits for work before it looks at a stop request: the most a stop waits
POLL_S = 0.1
# a stop signal this soon after the first repeats it; a person's second Ctrl-C comes later
REPEAT_S = 0.5


class StopRequest:
    """Records a stop signal instead of acting on it; a second one raises KeyboardInterrupt."""

    def __init__(self) -> None:
        self.signal: Optional[int] = None  # the first stop signal received
        self._since = 0.0  # when it came (time.monotonic)
        self._on_request: list[Callable[[], None]] = []

    def when_requested(self, action: Callable[[], None]) -> None:
        """Run ``action`` once, in the handler of the first stop signal."""
        self._on_request.append(action)

    @property
    def requested(self) -> bool:
        return self.signal is not None

    def install(self) -> None:
        """Handle SIGINT and SIGTERM (a SIGINT the process was started ignoring stays ignored).

        Call it after ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)``.
        """
        for number in STOP_SIGNALS:
            if signal.getsignal(number) is not signal.SIG_IGN:
                signal.signal(number, self._on_signal)

    def _on_signal(self, number: int, frame: Optional[FrameType]) -> None:
        now = time.monotonic()
        if not self.requested:
            self.signal, self._since = number, now
            for action in self._on_request:
                action()
        elif now - self._since > REPEAT_S:
            raise KeyboardInterrupt


def spin_until_stopped(node: Node, stop: StopRequest) -> None:
    """Run ``node``'s callbacks until a stop is requested or its context shuts down."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not stop.requested and node.context.ok():
            executor.spin_once(timeout_sec=POLL_S)
    finally:
        executor.remove_node(node)
