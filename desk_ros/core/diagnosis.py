# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The node's health in one diagnostics period: a pure function of what it saw.

:func:`diagnose` takes the recognizer's :class:`~desk_ros.core.recognizer_status.RecognizerStatus`,
the counters' growth over the period and what the node saw of each input (age of its newest
message, publishers matched) and returns the level, the problems and notes of the message, and
the key-values the node publishes on ``/diagnostics``. No ROS here: the node fills the inputs
from its subscriptions and publishes what comes back.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
import math
from typing import Callable, Optional

from desk_ros.core.inputs import INPUT_TYPES
from desk_ros.core.recognizer_status import (
    NO_INPUT_YET,
    Health,
    RecognizerStatus,
    time_jump_text,
)
from desk_ros.core.trial import ARMS

__all__ = [
    'BUSY_SHARE',
    'Diagnosis',
    'InputSeen',
    'NEVER_ARRIVED_S',
    'PAUSE_WARN_S',
    'Period',
    'diagnose',
    'never_arrived',
    'paused_for',
]

# a node busy taking input and labelling for more than this share of a period is overloaded
BUSY_SHARE = 0.9
# an input that has not sent one message this long after start is an error (a wrong topic name
# or type), not a wait
NEVER_ARRIVED_S = 10.0
# every input silent together is a pause of the stream (a Taurus's pedal released, a paused
# recording): said, not an error; this long, it is worth a warning (is the robot still there?)
PAUSE_WARN_S = 30.0


@dataclass(frozen=True)
class InputSeen:
    """What the node saw of one input (an arm's pose or gripper topic) when it diagnosed."""

    arm: str
    kind: str
    topic: str
    age_s: Optional[float]  # since its newest message arrived; None: none yet
    publishers: int  # matched now


@dataclass(frozen=True)
class Period:
    """The diagnostics period just ended: counters' totals and growth, time, busy share."""

    counts: Counter  # totals now
    grown: Counter  # what grew during the period (nothing that did not)
    elapsed_s: float
    since_start_s: float  # since the node started
    busy_share: float  # share of the period spent taking input and labelling

    def total(self, prefix: str) -> int:
        """Return how much the counters starting with ``prefix`` grew in the period."""
        return sum(v for k, v in self.grown.items() if k.startswith(prefix))


@dataclass
class Diagnosis:
    """The period's verdict: level, what is wrong (problems) and worth knowing (notes), values."""

    health: Health
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    values: dict[str, str] = field(default_factory=dict)

    @property
    def message(self) -> str:
        """The status message: the problems (or ``classifying``), then the notes."""
        return '; '.join((self.problems or ['classifying']) + self.notes)

    def error(self, problem: str) -> None:
        self.health = Health.ERROR
        self.problems.append(problem)


def diagnose(
    status: RecognizerStatus,
    period: Period,
    inputs: list[InputSeen],
    *,
    max_rate_hz: float,
    published: int,
    latencies_ms: dict[int, float],
    published_types: Callable[[str], set[str]],
) -> Diagnosis:
    """Return the diagnosis of one period.

    ``latencies_ms``: processing latency percentiles (e.g. ``{50: 1.2, 99: 3.4}``; empty
    before the first label). ``published_types(topic)``: the message types the topic's
    publishers announce (the node asks the ROS graph; only of an input that never sent one).
    """
    # 'no input yet' while some input arrives: the inputs not heard yet are named instead
    unheard_named = status.reason == NO_INPUT_YET and any(s.age_s is not None for s in inputs)
    quiet = status.reason == 'classifying' or unheard_named
    diagnosis = Diagnosis(status.health, [] if quiet else [status.reason])
    diagnosis.values = {k: str(v) for k, v in sorted(period.counts.items())}
    pause = paused_for(inputs, status.staleness_limit_s)
    for seen in inputs:
        _diagnose_input(
            diagnosis,
            seen,
            status=status,
            period=period,
            published_types=published_types,
            pause=pause,
            unheard_named=unheard_named,
        )
    diagnosis.notes = _notes(status, period, max_rate_hz)
    if pause is not None:
        diagnosis.problems.append(
            f'paused: no input on any of the {len(inputs)} topics for {pause:.1f} s (a pedal '
            'released, a paused stream); labels resume with the input'
        )
        if pause > PAUSE_WARN_S:
            diagnosis.health = max(diagnosis.health, Health.WARN)
    full = period.total('buffer_full_')
    if full:
        diagnosis.error(
            f'input too fast for the window buffers ({full} samples pushed out a window '
            'still held): the labels see less history than the model was trained on'
        )
    if diagnosis.notes:
        diagnosis.health = max(diagnosis.health, Health.WARN)
    values = diagnosis.values
    values['labels_published'] = str(published)
    values.update(status.running)
    values['busy_share'] = f'{period.busy_share:.3f}'
    values.update({f'processing_latency_p{q}_ms': f'{ms:.3f}' for q, ms in latencies_ms.items()})
    reference = status.newest_pose[status.reference_arm]
    for arm in ARMS:
        last = status.newest_pose[arm]
        known = math.isfinite(last)
        values[f'{arm}_newest_stamp'] = f'{last:.3f}' if known else 'none'
        values[f'{arm}_window_gap_s'] = (
            f'{reference - last:.3f}' if known and math.isfinite(reference) else 'none'
        )
    return diagnosis


def paused_for(inputs: list[InputSeen], staleness_limit_s: float) -> Optional[float]:
    """Return how long every input has been silent together (None: not all are, or never heard).

    All of them stopping at once is the stream pausing, not one input failing.
    """
    ages = [seen.age_s for seen in inputs]
    if not ages or any(age is None or age <= staleness_limit_s for age in ages):
        return None
    return min(ages)


def never_arrived(seen: InputSeen, types: set[str], since_start_s: float) -> str:
    """Say why an input never sent a message: nobody publishes it, or in another type."""
    wanted = INPUT_TYPES[seen.kind]
    others = types - {wanted}
    if others:
        why = f'it is published as {", ".join(sorted(others))}, the input takes {wanted}'
    elif types:
        why = 'its publishers sent nothing the node could take (QoS, or stopped)'
    else:
        why = 'nobody publishes it (a topic name or remapping wrong?)'
    return f'no {seen.arm} {seen.kind} on {seen.topic} in {since_start_s:.0f} s since start: {why}'


def _diagnose_input(
    diagnosis: Diagnosis,
    seen: InputSeen,
    *,
    status: RecognizerStatus,
    period: Period,
    published_types: Callable[[str], set[str]],
    pause: Optional[float],
    unheard_named: bool,
) -> None:
    """Add one input's values, and its problems: silent, never heard, mixed or all refused.

    ``pause``: every input is silent (see :func:`paused_for`): one input's silence is no fault.
    ``unheard_named``: some input arrives while the recognizer has none yet: an input not heard
    is named.
    """
    name = f'{seen.arm}_{seen.kind}'
    received = period.grown[f'received_{name}']
    diagnosis.values[f'{name}_rate_hz'] = f'{received / period.elapsed_s:.1f}'
    diagnosis.values[f'{name}_age_s'] = 'never' if seen.age_s is None else f'{seen.age_s:.3f}'
    diagnosis.values[f'{name}_publishers'] = str(seen.publishers)
    if pause is None and seen.age_s is not None and seen.age_s > status.staleness_limit_s:
        diagnosis.error(f'no {seen.arm} {seen.kind} received for {seen.age_s:.1f} s')
    elif seen.age_s is None and period.since_start_s > NEVER_ARRIVED_S:
        diagnosis.error(never_arrived(seen, published_types(seen.topic), period.since_start_s))
    elif seen.age_s is None and unheard_named:
        diagnosis.problems.append(
            f'no {seen.arm} {seen.kind} on {seen.topic} yet, while the other inputs arrive'
        )
    if period.grown[f'rejected_interleaved_publishers_{name}']:
        diagnosis.error(
            f'{seen.publishers} publishers send on {seen.topic}: their samples would mix in '
            'the window, the input is refused until one remains'
        )
    refused = {
        k[len('rejected_') : -len(f'_{name}')]: v
        for k, v in period.grown.items()
        if k.startswith('rejected_') and k.endswith(f'_{name}')
    }
    # nothing of this input reaches the window, for the period or as long as the staleness
    # limit (a refusal that began within the period): no label can be right, say so
    refused_s = status.refused_for_s.get(name, 0.0)
    if received and sum(refused.values()) >= received:
        refused_s = max(refused_s, period.elapsed_s)
    if refused and refused_s >= min(status.staleness_limit_s, period.elapsed_s):
        diagnosis.error(
            f'every {seen.arm} {seen.kind} of the last {refused_s:.1f} s refused ('
            + ', '.join(f'{why}: {n}' for why, n in sorted(refused.items()))
            + ')'
        )


def _notes(status: RecognizerStatus, period: Period, max_rate_hz: float) -> list[str]:
    """Return what is worth knowing but not wrong: rejections, load, gaps, growth, time jumps."""
    notes, elapsed = [], period.elapsed_s
    rejected = {
        k[len('rejected_') :]: v for k, v in period.grown.items() if k.startswith('rejected_')
    }
    if rejected:
        notes.append(
            f'{sum(rejected.values())} input messages rejected in the last {elapsed:.1f} s ('
            + ', '.join(f'{k}: {v}' for k, v in sorted(rejected.items()))
            + ')'
        )
    lost, missing = period.total('lost_'), period.total('missing_')
    if lost or period.busy_share > BUSY_SHARE:
        notes.append(
            f'overloaded: {lost} input messages lost before the node took them (publisher '
            f'sequence numbers), busy {100 * period.busy_share:.0f} % of the last {elapsed:.1f} s'
        )
    if missing:
        notes.append(
            f'about {missing} input samples missing (estimated from gaps in their stamps) in '
            f'the last {elapsed:.1f} s'
        )
    for key, text in (
        ('clipped_', 'gripper readings clipped into range'),
        ('late_', 'samples arrived late'),
    ):
        counted = period.total(key)
        if counted:
            notes.append(f'{counted} {text}')
    grown = period.total('buffer_grown_')
    if grown:
        notes.append(
            f'input faster than max_rate_hz ({max_rate_hz:g} Hz): the window '
            f'buffers grew {grown} times to hold the history (raise max_rate_hz)'
        )
    jumps = period.total('time_jumps')
    if jumps:
        notes.append(
            time_jump_text(status.last_time_jump_s)
            + (f' (the last of {jumps} time jumps)' if jumps > 1 else '')
            + ': window reset'
        )
    notes += [f'unlike the training data: {w}' for w in status.unlike_training]
    return notes
