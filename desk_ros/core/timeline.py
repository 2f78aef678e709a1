# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Which header stamps to believe: one time base shared by every input.

Time in ``desk_ros`` is always the header stamp, so a single bad stamp could
otherwise reset the window, fill it from a degenerate timeline or make the
gap counters jump by 1e11. The rule, applied to every input sample before
anything else sees it:

- a stamp at or before 0 is unset (a driver that never filled the header):
  rejected;
- the *time base* is the newest accepted stamp over all inputs; a stamp
  within ``jump_limit_s`` of it (either way) is accepted;
- a stamp further away is an outlier: rejected and counted, unless the
  outliers themselves form a new timeline: consistent with each other
  (within ``jump_limit_s``), from at least ``rebase_inputs`` different
  inputs and spanning at least ``rebase_span_s`` of stamps, with no accepted
  sample in between. Then time really jumped (a looping bag, a restarted
  driver, a clock step, every input pausing at once): the caller resets its
  window and refills it from the new base. Such a jump is counted as a jump,
  never as missing samples.

One input whose clock disagrees with the others by more than the limit is
therefore rejected on its own (it cannot re-base the rest), and goes stale;
a smaller disagreement is the recognizer's to catch (an input ahead of the
window's end).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Hashable, Optional

__all__ = ['JUMP_LIMIT_S', 'Timeline', 'Verdict']

# longer than any gap of a real recording (YuMi files: at most 1.6 s), shorter than a clock step
JUMP_LIMIT_S = 5.0


class Verdict(Enum):
    """What :meth:`Timeline.check` made of a stamp."""

    ACCEPT = 'accept'
    UNSET = 'unset_stamp'  # at or before 0
    OUTLIER = 'stamp_outlier'  # far from the time base, not (yet) a new timeline
    REBASE = 'rebase'  # accepted as the first stamp of a new timeline


@dataclass
class _Candidates:
    """Outliers consistent with each other: a new timeline in the making."""

    first: float
    newest: float
    inputs: set = field(default_factory=set)


class Timeline:
    """Accepts, rejects or re-bases stamps by the module's rule."""

    def __init__(
        self,
        jump_limit_s: float = JUMP_LIMIT_S,
        rebase_span_s: float = 0.2,
        rebase_inputs: int = 3,
    ):
        self.jump_limit_s = jump_limit_s
        self.rebase_span_s = rebase_span_s
        self.rebase_inputs = rebase_inputs
        self.base: Optional[float] = None  # newest accepted stamp over every input
        self.last_jump_s = 0.0  # the newest re-base: first stamp after it less newest before it
        self._candidates: Optional[_Candidates] = None

    def check(self, source: Hashable, stamp: float) -> Verdict:
        """Judge the stamp of one sample from input ``source``."""
        if stamp <= 0.0:
            return Verdict.UNSET
        if self.base is None or abs(stamp - self.base) <= self.jump_limit_s:
            self.base = stamp if self.base is None else max(self.base, stamp)
            self._candidates = None
            return Verdict.ACCEPT
        group = self._candidates
        if group is None or abs(stamp - group.newest) > self.jump_limit_s:
            group = self._candidates = _Candidates(stamp, stamp)
        group.first, group.newest = min(group.first, stamp), max(group.newest, stamp)
        group.inputs.add(source)
        if (
            len(group.inputs) >= self.rebase_inputs
            and group.newest - group.first >= self.rebase_span_s - 1e-9
        ):
            self.last_jump_s = group.first - self.base
            self.base, self._candidates = group.newest, None
            return Verdict.REBASE
        return Verdict.OUTLIER
