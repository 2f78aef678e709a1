# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the console is told of the node's health: each change once, a lasting problem again.

The diagnostics period says the health every second; the console says it when it changes kind
(its level or its problems, numbers aside: "no left gripper received for 3.0 s" is the same
problem at 4.0 s), and while a problem lasts, again every :data:`REMIND_S` with the numbers of
the moment. A return to OK is always said, so the console's last word is the health now.
"""

from __future__ import annotations

import math
import re
from typing import Optional

from desk_ros.core.recognizer_status import Health

__all__ = ['HealthLog', 'REMIND_S', 'problem_kind']

REMIND_S = 30.0
_NUMBER = re.compile(r'[-+]?\d+(?:[.,]\d+)*(?:e[-+]?\d+)?')


def problem_kind(problem: str) -> str:
    """Return a problem's text with its numbers replaced: what it is, not how much."""
    return _NUMBER.sub('#', problem)


class HealthLog:
    """Decides, period by period, the line the console is told (None: nothing new to say)."""

    def __init__(self, remind_s: float = REMIND_S):
        self.remind_s = remind_s
        self.kind: Optional[tuple] = None  # the level and problems last told
        self.told_at = -math.inf

    def line(self, health: Health, problems: list[str], message: str, now: float) -> Optional[str]:
        """Return what to tell of this period's health at ``now`` (s), or None."""
        kind = (health, tuple(problem_kind(p) for p in problems))
        changed = kind != self.kind
        if not changed and (health == Health.OK or now - self.told_at < self.remind_s):
            return None
        self.kind, self.told_at = kind, now
        return f'{health.name}: {message}' + ('' if changed else ' (still)')
