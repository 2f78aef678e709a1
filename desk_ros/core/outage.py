# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Whether a label still rests on input the recognizer refused or never got (an outage).

A sample refused for its values (NaN, out of range, undecodable, out of order, from two
publishers at once), messages lost in transport, or one input silent past the staleness limit
while others arrive: each leaves the windows holding a gap or a stale gripper opening, and the
task decoder a belief built without the missing frames. A label from then on may differ from
what a node that got every message says. :class:`OutageWatch` says so, with the outage, until

1. no window holds it: the longest window starts after the input came back (its first
   accepted sample after the outage), and
2. the task decoder has forgotten it (:class:`~desk_ros.core.decoder.Forgetting`: decoders
   started in every surgeme at the first such window agree with it), or it has been
   :data:`~desk_ros.core.decoder.RESTART_GAP_S` since, the decoder's own horizon (a pause that
   long starts its belief over): on an unchanging stream the starts may take minutes to agree,
   and an alarm that outlasts its cause by minutes teaches an operator to ignore it; and
3. with confirmed labels, their lag has passed too: a confirmed frame rests on the frames
   after it.

A window reset (a time jump) is an outage too: the windows refill from nothing. Not outages:
every input silent together for no longer than the model's training windows held (a pause of the
stream, a Taurus's pedal released: no sample was due, and the model learnt from windows holding
such pauses; the real YuMi recordings hold 955 of them), and a sample refused for its stamp alone
(unset or an outlier: an extra message, unless it stands for the input, whose silence then
counts).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Hashable, Optional

import numpy as np

from desk_ros.core.decoder import FORGOTTEN_SHARE, RESTART_GAP_S, Forgetting, TaskDecoder

__all__ = ['OutageWatch', 'STAMP_REFUSALS']

# refusals that say nothing was removed: the sample's time is not known
STAMP_REFUSALS = frozenset({'unset_stamp', 'stamp_outlier'})


@dataclass
class _Outage:
    """The newest outage: what it was and the stamp its input came back at."""

    what: str
    ended: float


class OutageWatch:
    """Follows outages of the inputs and says when a label may still rest on one.

    ``history_s``: how far back the longest window reaches; ``decoder``: the task decoder whose
    memory counts (None: not decoding); ``lag_s``: the confirmed labels' lag (0: none);
    ``pause_held_s``: the longest step the model's training windows held (a longer pause of
    every input is an outage).
    """

    def __init__(
        self,
        sources: tuple[Hashable, ...],
        history_s: float,
        decoder: Optional[TaskDecoder],
        *,
        lag_s: float = 0.0,
        pause_held_s: float = math.inf,
    ):
        self.sources = sources
        self.history_s = history_s
        self.decoder = decoder
        self.lag_s = lag_s
        self.pause_held_s = pause_held_s
        self.refusing: dict[Hashable, str] = {}  # input -> why its newest sample was refused
        self.outage: Optional[_Outage] = None
        self.forgetting: Optional[Forgetting] = None
        self.forgotten_at = -math.inf
        self.newest: dict[Hashable, float] = {}  # input -> its newest accepted stamp
        self.silent: dict[Hashable, tuple[float, float]] = {}  # input -> its newest silence

    def restarted(self, what: str, stamp: float) -> None:
        """Record that the windows start over empty at ``stamp`` (-inf: before any input)."""
        self.refusing.clear()
        self.newest.clear()
        self.silent.clear()
        self.outage = None
        if math.isfinite(stamp):
            self._ended(what, stamp)

    def refused(self, source: Hashable, why: str) -> None:
        """Record a refused sample of ``source`` (an (arm, kind) pair); stamps alone are not."""
        if why not in STAMP_REFUSALS:
            self.refusing[source] = why

    def accepted(
        self,
        source: Hashable,
        stamp: float,
        *,
        lost: int,
        silence_s: Optional[float],
        staleness_limit_s: float,
    ) -> None:
        """Record an accepted sample: it may end an outage of its input.

        ``lost``: messages lost just before it; ``silence_s``: the step before it when that
        was a silence (None: it was not). A silence is a pause when every other input was
        quiet through it too (its middle, less the staleness limit at either end).
        """
        self.newest[source] = stamp
        name = ' '.join(map(str, source)) if isinstance(source, tuple) else str(source)
        why = self.refusing.pop(source, None)
        if why is not None:
            self._ended(f'refused {name} samples ({why})', stamp)
        if lost:
            self._ended(f'{lost} {name} messages lost', stamp)
        if silence_s is None:
            return
        stopped = stamp - silence_s
        self.silent[source] = (stopped, stamp)
        middle = (stopped + staleness_limit_s, stamp - staleness_limit_s)
        if not all(self._quiet(other, *middle) for other in self.sources if other != source):
            self._ended(f'a {silence_s:.1f} s silence of the {name}', stamp)
        elif silence_s > self.pause_held_s:
            self._ended(
                f'a {silence_s:.1f} s pause of every input, longer than the training windows '
                f'held ({self.pause_held_s:.2f} s)',
                stamp,
            )

    def _quiet(self, source: Hashable, start: float, end: float) -> bool:
        """Whether ``source`` sent nothing accepted between ``start`` and ``end``."""
        newest = self.newest.get(source)
        if newest is None or newest <= start:
            return True
        silent = self.silent.get(source)
        return silent is not None and silent[0] <= start and silent[1] >= end

    def _ended(self, what: str, stamp: float) -> None:
        outage = self.outage
        if outage is not None and stamp == outage.ended and what not in outage.what:
            outage.what = f'{outage.what}; {what}'  # inputs back at once: named together
        elif outage is None or stamp >= outage.ended:
            self.outage = _Outage(what, stamp)
        self.forgetting, self.forgotten_at = None, -math.inf

    def holds(self, stamp: float, probabilities: np.ndarray) -> Optional[str]:
        """Say why the label of the frame at ``stamp`` may rest on an outage; None if not.

        Called once per labelled frame, in order, after the decoder's step over the frame's
        classifier ``probabilities``.
        """
        if self.refusing:
            refused = ', '.join(
                f'{" ".join(map(str, s)) if isinstance(s, tuple) else s} ({why})'
                for s, why in sorted(self.refusing.items())
            )
            return f'labelled over refused input: {refused}'
        outage = self.outage
        if outage is None:
            return None
        left = outage.ended + self.history_s - stamp
        if left > 0:
            return (
                f'labelled over an outage ({outage.what}): the windows hold it {left:.1f} s more'
            )
        remembered = self.decoder is not None and left > -RESTART_GAP_S
        if remembered and not math.isfinite(self.forgotten_at):
            if self.forgetting is None:
                self.forgetting = Forgetting(self.decoder)
                apart = 1.0
            else:
                apart = self.forgetting.step(stamp, probabilities)
            if apart > FORGOTTEN_SHARE:
                return (
                    f'labelled over an outage ({outage.what}): the task decoder still remembers it'
                )
            self.forgotten_at, self.forgetting = stamp, None
        if not math.isfinite(self.forgotten_at):  # remembered past its horizon: let go
            self.forgotten_at, self.forgetting = stamp, None
        if stamp < self.forgotten_at + self.lag_s:
            return f'labelled over an outage ({outage.what}): confirmed labels still rest on it'
        self.outage, self.forgotten_at = None, -math.inf
        return None
