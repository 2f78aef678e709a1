# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The node's intake: input messages taken in batches, read, in the order they were taken.

rclpy's executor wakes once per message and rebuilds its wait set each time: at a kHz per
topic that cost alone fills a core (a da Vinci's CRTK topics, four inputs at 1 kHz). So a
wake-up takes every message waiting on the four inputs, and when the input runs fast
(:data:`SPACED_ABOVE_HZ`) wake-ups are spaced :data:`SLOT_S` apart, so that each takes a
slot's worth of messages. A batch is read from the messages' bytes (:mod:`desk_ros.ros.wire`)
and handed on in the order taken, each input's messages in the order its queue received them,
to the node's :class:`~desk_ros.core.reception.Reception` (which judges sequence numbers in that
order, then puts the messages in stamp order). A label timer takes what is waiting before it labels
(:meth:`Intake.waiting`), so that its wake-ups can be spaced further (:data:`TIMER_SLOT_S`)
without delaying a label.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Iterator

from rclpy.subscription import Subscription

from desk_ros.core.reception import InputKey, Sample, Taken
from desk_ros.ros.wire import WireError, read_gripper, read_pose

__all__ = [
    'Intake',
    'RATE_PERIOD_S',
    'READERS',
    'SLOT_S',
    'SPACED_ABOVE_HZ',
    'TAKE_LIMIT',
    'TIMER_SLOT_S',
    'take_waiting',
]

# at most this many messages taken from one input per wake-up (its queue holds input_depth)
TAKE_LIMIT = 1000
# above this many input messages per second (all inputs together), wake-ups are spaced
SPACED_ABOVE_HZ = 2000.0
# the spacing: a wake-up at most this long after the previous takes place this long after it,
# so the latency it adds is at most this. At 1 kHz per topic, 1, 1.5 and 2 ms in turn (two
# rounds): node CPU 0.55/0.57, 0.51/0.53, 0.50/0.50 core; label latency p99 3.6/3.6, 3.5/3.8,
# 3.9/3.9 ms (docs/results/history/benchmark_2026-12-18.md)
SLOT_S = 0.002
# the spacing when a label timer takes the waiting input itself before labelling (trigger: rate):
# the newest sample of a label's window is then the timer's take, not a wake-up's, and the
# slot only bounds how long a message waits to be pushed. At 1 kHz per topic, 2 and 5 ms in
# turn: see docs/results/history/benchmark_2026-12-22.md (later)
TIMER_SLOT_S = 0.005
RATE_PERIOD_S = 0.1  # the input rate is counted over periods this long
# each kind of input's reader of its bytes
READERS: dict[str, Callable[[bytes], Sample]] = {'pose': read_pose, 'gripper': read_gripper}


def take_waiting(subscription: Subscription) -> Iterator[tuple[bytes, dict[str, int]]]:
    """Yield the messages waiting in ``subscription``'s queue, with their message info."""
    for _ in range(TAKE_LIMIT):
        with subscription.handle:
            taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
        if taken is None:
            return
        yield taken


class Intake:
    """Batches of the messages waiting on several raw subscriptions, read, as taken.

    ``subscriptions`` maps each input's key to its subscription (``raw=True``), in the order
    they are taken; each message's bytes are read by its kind's reader (:data:`READERS`) into
    a :class:`~desk_ros.core.reception.Sample`, or taken with what was wrong with them.
    Above :data:`SPACED_ABOVE_HZ`, batches are taken at least ``slot_s`` apart, and no wait
    outlasts ``until_due()``: the seconds until the executor has other work (a label timer).
    """

    def __init__(
        self,
        subscriptions: dict[InputKey, Subscription],
        *,
        slot_s: float = SLOT_S,
        until_due: Callable[[], float] = lambda: math.inf,
        clock: Callable[[], float] = time.perf_counter,
    ):
        self.subscriptions = subscriptions
        self.slot_s = slot_s
        self.until_due = until_due
        self.clock = clock
        self.rate_hz = 0.0  # input messages per second over the last full period
        self.waited_s = 0.0  # how long the last batch waited for its slot (not work)
        self._period = (clock(), 0)  # (start, messages taken since)
        self._last_take = -float('inf')

    def batch(self, key: InputKey, data: bytes, info: dict[str, int]) -> list[Taken]:
        """Return ``data`` (the message the executor took for ``key``) and all waiting, read."""
        now = self.clock()
        self.waited_s = 0.0
        wait = self.slot_s - (now - self._last_take) if self.rate_hz > SPACED_ABOVE_HZ else 0.0
        if wait > 0.0:
            wait = min(wait, self.until_due())  # asked only when the slot has not passed
        if wait > 0.0:
            self.waited_s = wait
            time.sleep(wait)
        return self._take([self._read(key, data, info)])

    def waiting(self) -> list[Taken]:
        """Return every message waiting now, read."""
        self.waited_s = 0.0
        return self._take([])

    def _take(self, taken: list[Taken]) -> list[Taken]:
        """Take what waits on every input after ``taken``."""
        for other, subscription in self.subscriptions.items():
            taken += [self._read(other, d, i) for d, i in take_waiting(subscription)]
        self._last_take = now = self.clock()
        self._count(len(taken), now)
        return taken

    def _read(self, key: InputKey, data: bytes, info: dict[str, int]) -> Taken:
        sequence = info.get('publication_sequence_number')
        try:
            return Taken(key, READERS[key[1]](data), sequence)
        except WireError as exc:
            return Taken(key, None, sequence, str(exc))

    def _count(self, messages: int, now: float) -> None:
        start, count = self._period
        count += messages
        if now - start >= RATE_PERIOD_S:
            self.rate_hz = count / (now - start)
            start, count = now, 0
        self._period = (start, count)
