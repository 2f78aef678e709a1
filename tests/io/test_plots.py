# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The timeline figure: one colour per class everywhere, spans without labels shaded."""

import numpy as np

from desk_ros.io.evaluation_report import silent_spans
from desk_ros.io.plots import class_colours, plot_timeline


def test_each_class_keeps_its_colour_and_more_than_ten_classes_stay_apart():
    assert class_colours(5) == class_colours(7)[:5]  # a class's colour is its index's
    twelve = class_colours(12)
    assert len(set(twelve)) == 12


def test_a_long_pause_between_labels_is_a_silent_span_and_a_steady_stream_is_none():
    steady = np.arange(0.0, 10.0, 0.1)
    assert silent_spans(steady) == []
    paused = np.concatenate([steady, 15.0 + steady])
    assert silent_spans(paused) == [(paused[99], 15.0)]


def test_the_timeline_draws_ribbons_events_and_alarms_into_a_png(tmp_path):
    stamps = np.arange(0.0, 20.0, 0.1)
    labels = (stamps // 5).astype(int) % 3
    path = tmp_path / 'timeline.png'
    plot_timeline(
        ('reach', 'grasp', 'lift'),
        [('annotated', stamps, labels), ('published', stamps, np.roll(labels, 3))],
        title='a test timeline',
        path=path,
        confidence=(stamps, np.full(len(stamps), 0.8)),
        starts=[5.0, 10.0],
        ends=[5.0, 10.0],
        alarms=[10.5],
        silent=[(12.0, 13.0)],
    )
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and path.stat().st_size > 10000
