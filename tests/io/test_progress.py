# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Progress and the live replay view: a bar in place on a terminal, a few plain lines elsewhere."""

import io
import re

import pytest

from desk_ros.core.trial import Segment
from desk_ros.io.progress import LiveView, Progress
from desk_ros.io.replay_status import ReplayStatus, annotation_at

pytestmark = pytest.mark.runtime


class Terminal(io.StringIO):
    """A stream that says it is a terminal, as a console does."""

    def isatty(self) -> bool:
        return True


def status(bag_s: float, finished: bool = False) -> ReplayStatus:
    return ReplayStatus(
        bag_s=bag_s,
        total_s=10.0,
        annotated='S3',
        label='S4',
        probability=0.81,
        latency_ms=2.5,
        labels=int(bag_s * 100),
        missing=3,
        finished=finished,
    )


def test_without_a_terminal_progress_prints_a_line_per_stage_and_the_last_step():
    stream = io.StringIO()
    progress = Progress(5, 'experiments', stream)
    for stage, what in [('online', 'S1'), ('online', 'S2'), ('online', 'S3'), ('nested', 'S1')]:
        progress.step(what, stage=stage)
    progress.step('S2', stage='nested')
    lines = stream.getvalue().splitlines()
    assert '\r' not in stream.getvalue()
    assert [re.sub(r'.*\d\.\ds ', '', line) for line in lines] == [
        'online S1',
        'nested S1',
        'nested S2',
    ]
    assert [line.split(']')[0] for line in lines] == [
        'experiments [  1/5',
        'experiments [  4/5',
        'experiments [  5/5',
    ]


def test_on_a_terminal_progress_is_one_bar_redrawn_in_place():
    stream = Terminal()
    progress = Progress(3, 'converting', stream)
    for name in ('S1_T1', 'S1_T2', 'S2_T1'):
        progress.step(name)
    text = stream.getvalue()  # tqdm redraws at most every 0.1 s, and at the end
    assert text.count('\r') >= 2 and text.endswith('\n') and text.count('\n') == 1
    assert '3/3' in text and 'S2_T1' in text


def test_without_a_terminal_the_live_view_prints_its_first_and_last_status_and_every_few_s():
    stream = io.StringIO()
    view = LiveView('yumi_S3_T2', stream)
    for t in (0.0, 0.25, 0.5, 0.75):  # within a few seconds: no line between
        view(status(t))
    view(status(10.0, finished=True))
    lines = stream.getvalue().splitlines()
    assert '\r' not in stream.getvalue() and len(lines) == 2
    assert lines[0].startswith('yumi_S3_T2: bag   0.0/10.0 s')
    assert lines[1] == (
        'yumi_S3_T2: bag  10.0/10.0 s | annotated S3 | published S4 0.81  2.5 ms '
        '| 1000 labels | missing 3'
    )


def test_on_a_terminal_the_live_view_redraws_one_line_and_ends_it_when_the_replay_is_done():
    stream = Terminal()
    view = LiveView('yumi_S3_T2', stream)
    for t in (0.0, 2.5, 5.0):
        view(status(t))
    view(status(10.0, finished=True))
    text = stream.getvalue()
    assert text.count('\r') >= 4 and text.endswith('\n') and text.count('\n') == 1
    assert 'published S4 0.81' in text and '100%' in text


def test_the_status_line_says_when_no_label_has_come_yet():
    quiet = ReplayStatus(1.0, 10.0, None, None, None, None, labels=0, missing=0)
    assert 'annotated - | published no label yet | 0 labels' in quiet.line()


def test_the_annotation_shown_is_the_latest_started_segment_at_that_time():
    segments = [
        Segment('S1', 0.0, 2.0, True, 1, 0),
        Segment('S2', 1.5, 3.0, True, 2, 1),  # a retry that overlaps
    ]
    assert [annotation_at(segments, t) for t in (1.0, 1.8, 2.5, 4.0)] == ['S1', 'S2', 'S2', None]
