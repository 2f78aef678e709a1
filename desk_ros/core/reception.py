# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Input as received, judged before the recognizer sees it: publishers, sequence numbers, order.

The node takes its four inputs' messages in batches (``ros/intake``), each input's in the order
its queue received them; offline replay takes a bag's messages one by one. Both hand them to a
:class:`Reception`, the one place that judges what only the transport shows:

- **unreadable or empty messages** are refused (``rejected_undecodable_*``, ``rejected_empty_*``);
- **interleaved publishers**: with two publishers matched on an input, a sequence number that
  steps back is a second source sending (or one restarting); the input is refused
  (``rejected_interleaved_publishers_*``) until :data:`INTERLEAVED_WINDOW_S` passes without one;
- **lost messages**: with one publisher, a sequence number that skips is messages lost
  (``lost_*``), judged in arrival order, never in stamp order;
- **arrival order**: messages go on in stamp order within the reorder allowance
  (:mod:`desk_ros.core.reorder`).

What the messages hold (values, stamps, rates) the recognizer judges
(:class:`~desk_ros.core.recognizer.OnlineRecognizer`).
"""

from __future__ import annotations

from collections import deque
import math
from typing import Callable, NamedTuple, Optional, Sequence

from desk_ros.core.gaps import SequenceGaps
from desk_ros.core.labelling import Recognition
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.reorder import StampOrder, input_order

__all__ = ['INTERLEAVED_WINDOW_S', 'InputKey', 'Reception', 'Sample', 'Taken']

# an input whose sequence numbers stepped back is refused until this long passes without another
INTERLEAVED_WINDOW_S = 1.0

InputKey = tuple[str, str]  # (arm, kind)


class Sample(NamedTuple):
    """One message's stamp (s) and values.

    A pose's x y z and quaternion x y z w; a gripper's reading (none: a JointState without
    positions).
    """

    stamp: float
    values: tuple[float, ...]


class Taken(NamedTuple):
    """One input message as taken: its sample, or why its bytes could not be read."""

    key: InputKey
    sample: Optional[Sample]  # None: unreadable, see ``problem``
    sequence: Optional[int] = None  # the publisher's sequence number (None or 0: unknown)
    problem: str = ''

    @property
    def stamp(self) -> float:
        """The sample's stamp in seconds; -inf when unreadable (it goes first)."""
        return -math.inf if self.sample is None else self.sample.stamp


class _Sender:
    """What one input's sequence numbers say: messages lost, or publishers interleaving."""

    def __init__(self):
        self.publishers = 1
        self.gaps = SequenceGaps()
        self.last: Optional[int] = None
        self.steps_back: deque[float] = deque()  # when its sequence number stepped back

    def matched(self, publishers: int) -> None:
        """Start a new sequence count when a publisher came or went."""
        if publishers != self.publishers:
            self.publishers = publishers
            self.gaps = SequenceGaps()

    def judge(self, sequence: Optional[int], now: float) -> Optional[int]:
        """Return the messages lost before this one; None while publishers interleave.

        With two publishers matched, a sequence number that steps back is another source's (an
        idle second publisher sends none, so it stops nothing).
        """
        last, self.last = self.last, sequence
        steps = self.steps_back
        if self.publishers > 1 and None not in (sequence, last) and sequence <= last:
            steps.append(now)
        while steps and now - steps[0] > INTERLEAVED_WINDOW_S:
            steps.popleft()
        if steps:
            return None
        if self.publishers != 1:
            return 0  # several publishers interleave their sequence numbers: only stamp gaps count
        return self.gaps.push(sequence)


class Reception:
    """The recognizer's front door: messages judged as received, pushed in stamp order.

    ``allowance_s``: the reorder allowance. ``on_recognition`` is handed each recognition as
    soon as a message triggers it (before the next message is pushed), ``on_unreadable(key,
    problem)`` each message whose bytes could not be read (it is counted as well).
    """

    def __init__(
        self,
        recognizer: OnlineRecognizer,
        *,
        allowance_s: float,
        on_recognition: Callable[[Recognition], None],
        on_unreadable: Callable[[InputKey, str], None] = lambda key, problem: None,
    ):
        self.recognizer = recognizer
        self.inputs: tuple[InputKey, ...] = input_order(recognizer.reference_arm)
        self.on_recognition = on_recognition
        self.on_unreadable = on_unreadable
        self.arrival: dict[InputKey, Optional[float]] = dict.fromkeys(self.inputs)
        self._tie = {key: i for i, key in enumerate(self.inputs)}
        self._senders = {key: _Sender() for key in self.inputs}
        self._order: StampOrder[tuple[Taken, Optional[int]]] = StampOrder(
            allowance_s, len(self.inputs)
        )

    @property
    def holding(self) -> bool:
        """Whether some message waits for the ones that may still come stamped before it."""
        return bool(self._order)

    def take(
        self,
        batch: Sequence[Taken],
        *,
        now: Optional[float] = None,
        publishers: Callable[[InputKey], int] = lambda key: 1,
    ) -> None:
        """Judge ``batch`` as taken and push what is due.

        ``now``: the monotonic clock, live (a message also goes on once it has waited the
        allowance); None offline (stamps alone). ``publishers(key)``: publishers matched now.
        """
        clock = -math.inf if now is None else now
        for key in {taken.key for taken in batch}:
            self.arrival[key] = now
            self._senders[key].matched(publishers(key))
        for taken in batch:
            lost = self._senders[taken.key].judge(taken.sequence, clock)
            self._order.add(taken.stamp, self._tie[taken.key], (taken, lost), clock)
        self._push(self._order.release(now))

    def flush(self) -> None:
        """Push every message held (the end of a bag)."""
        self._push(self._order.flush())

    def _push(self, due: list[tuple[Taken, Optional[int]]]) -> None:
        for taken, lost in due:
            arm, kind = taken.key
            if lost is None:
                self.recognizer.reject(arm, kind, 'interleaved_publishers')
            elif taken.sample is None:
                self.recognizer.reject(arm, kind, 'undecodable')
                self.on_unreadable(taken.key, taken.problem)
            else:
                stamp, values = taken.sample
                result = self.recognizer.push(arm, kind, stamp, values, lost=lost)
                if result is not None:
                    self.on_recognition(result)
