# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Messages of several inputs put back in stamp order, within a small allowance.

Two arms' messages cross a network from different writers, and DDS delivers them in an order of
its own: a pose stamped 2 ms after the other arm's may arrive before it. Pushed as they arrive,
the recognizer would label from whichever came first, and a label would depend on the transport,
not on the stamps. :class:`StampOrder` holds each message until no input can still send one
stamped before it: every input has sent one stamped at or after it (each input's stamps
increase), or it is ``allowance_s`` old, in stamp time (a message at least that much newer has
been added) or, live, in wall-clock time (it has waited that long, so that a sparse stream or
the last message before a pause is not held until the next one). It then hands on everything up
to that stamp, in (stamp, tie) order. A message older than one already handed on (later than
the allowance) goes on at once, as it came: the recognizer judges it (out of order, late).

Offline replay adds a bag's messages with no wall clock and flushes at the end; the node adds
what it takes and releases on every wake-up and on a timer: both hand the recognizer the same
order whenever the transport reordered by less than the allowance.
"""

from __future__ import annotations

import heapq
import math
from typing import Generic, Optional, TypeVar

from desk_ros.core.trial import ARMS

__all__ = ['DEFAULT_REORDER_S', 'StampOrder', 'input_order']

# the node's default allowance: two computers' clocks and DDS writers disagree by a few ms; a
# label waits this long for a message stamped before its reference pose
DEFAULT_REORDER_S = 0.005

Item = TypeVar('Item')


def input_order(reference_arm: str) -> tuple[tuple[str, str], ...]:
    """Return the four inputs (arm, kind) in the order messages of one stamp go on.

    Grippers first, the reference arm's pose (which triggers a label) last, as the training
    rows pair each pose with the gripper reading of its stamp.
    """
    poses = sorted(ARMS, key=lambda arm: arm == reference_arm)
    return tuple((arm, 'gripper') for arm in ARMS) + tuple((arm, 'pose') for arm in poses)


class StampOrder(Generic[Item]):
    """Items of ``inputs`` inputs added in any order, handed on in (stamp, tie) order.

    ``tie`` is an item's input, 0 to ``inputs`` - 1; items of one stamp go in its order.
    """

    def __init__(self, allowance_s: float, inputs: int):
        self.allowance_s = allowance_s
        self._held: list[tuple[float, int, int, float, Item]] = []  # a heap
        self._added = 0
        self._newest_of = [-math.inf] * inputs  # each input's newest stamp
        self._handed = -math.inf  # the newest stamp handed on

    def __len__(self) -> int:
        return len(self._held)

    def add(self, stamp: float, tie: int, item: Item, now: float = -math.inf) -> None:
        """Hold ``item`` (``stamp`` seconds, -inf: no stamp, goes first); ``now``: wall clock."""
        heapq.heappush(self._held, (stamp, tie, self._added, now, item))
        self._added += 1
        if stamp > self._newest_of[tie]:
            self._newest_of[tie] = stamp

    def release(self, now: Optional[float] = None) -> list[Item]:
        """Return the items ``allowance_s`` old (``now``: the wall clock; None: stamps only)."""
        newest_of = self._newest_of
        due = max(max(newest_of) - self.allowance_s, min(newest_of))
        if now is not None:
            waited = [entry[0] for entry in self._held if entry[3] <= now - self.allowance_s]
            due = max([due, *waited])
        return self._until(max(due, self._handed))

    def flush(self) -> list[Item]:
        """Return every item held, in order."""
        return self._until(math.inf)

    def _until(self, stamp: float) -> list[Item]:
        out = []
        while self._held and self._held[0][0] <= stamp:
            entry = heapq.heappop(self._held)
            out.append(entry[4])
            if entry[0] > self._handed:
                self._handed = entry[0]
        return out
