# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Where a live replay is: one snapshot of what was sent and what the node said, as a line."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from desk_ros.core.trial import Segment

__all__ = ['ReplayStatus', 'annotation_at']


@dataclass(frozen=True)
class ReplayStatus:
    """A live replay at one moment: bag time, the newest label and the node's input counts."""

    bag_s: float  # log time of the newest message sent, from the bag's first
    total_s: float  # the bag's length in log time
    annotated: Optional[str]  # the annotation at the newest label's stamp (None: none there)
    label: Optional[str]  # the newest label the node published (None: none yet)
    probability: Optional[float]  # its class probability
    latency_ms: Optional[float]  # publish of its pose -> its arrival here
    labels: int  # labels received so far
    missing: int  # input the node counts missing or lost, in its newest diagnostics
    finished: bool = False  # everything sent and the last labels in: the replay's last status

    def line(self) -> str:
        """Return the status as one line of text (no terminal codes)."""
        said = (
            f'{self.label} {self.probability:.2f} {self.latency_ms:4.1f} ms'
            if self.label is not None
            else 'no label yet'
        )
        return (
            f'bag {self.bag_s:5.1f}/{self.total_s:.1f} s | annotated {self.annotated or "-"} '
            f'| published {said} | {self.labels} labels | missing {self.missing}'
        )


def annotation_at(segments: list[Segment], seconds: float) -> Optional[str]:
    """Return the annotated class at ``seconds`` (the latest-started segment there), or None."""
    covering = [s for s in segments if s.start <= seconds <= s.end]
    return max(covering, key=lambda s: s.start).surgeme if covering else None
