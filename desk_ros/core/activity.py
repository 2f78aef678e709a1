# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The node's own work, for its diagnostics: labels published, their latency, time busy."""

from __future__ import annotations

from collections import Counter, deque
import time
from typing import Mapping

import numpy as np

from desk_ros.core.diagnosis import Period

__all__ = ['Activity', 'LATENCIES_KEPT']

LATENCIES_KEPT = 2000  # the latency percentiles are of this many newest labels


class Activity:
    """Labels published and the time spent, counted from ``now`` (the monotonic clock).

    Each callback's work lies between :meth:`begin` and :meth:`end`, on ``time.perf_counter``;
    a label's latency runs from the :meth:`begin` of the work that published it.
    """

    def __init__(self, now: float):
        self.started = now
        self.published = 0
        self.busy_s = 0.0  # taking input and labelling
        self.latencies: deque[float] = deque(maxlen=LATENCIES_KEPT)  # input taken to published
        self._period_start = (now, Counter(), 0.0)  # (when, counters, busy_s) at its start
        self._begun = time.perf_counter()

    def begin(self) -> None:
        """Start a callback's work: taking input, labelling."""
        self._begun = time.perf_counter()

    def end(self, idle_s: float = 0.0) -> None:
        """End the callback's work; ``idle_s`` of it was waiting, not work."""
        self.busy_s += time.perf_counter() - self._begun - idle_s

    def labelled(self, published_at: float) -> None:
        """Count one label, its topics out at ``published_at`` (``time.perf_counter``)."""
        self.published += 1
        self.latencies.append(published_at - self._begun)

    def latencies_ms(self) -> dict[int, float]:
        """Return the latency's 50th and 99th percentiles in ms (empty before the first label)."""
        if not self.latencies:
            return {}
        return {q: 1e3 * float(np.percentile(self.latencies, q)) for q in (50, 99)}

    def period(self, counts: Mapping[str, int], now: float) -> Period:
        """End the period at ``now`` with the recognizer's ``counts``; the next starts."""
        counts = Counter(counts)
        start, before, busy_before = self._period_start
        self._period_start = (now, counts, self.busy_s)
        elapsed = max(now - start, 1e-9)
        return Period(
            counts=counts,
            grown=counts - before,  # Counter drops what did not grow
            elapsed_s=elapsed,
            since_start_s=now - self.started,
            busy_share=(self.busy_s - busy_before) / elapsed,
        )
