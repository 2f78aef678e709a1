# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Annotated segments as a person's annotation may hold them: in order, disjoint, recorded."""

import numpy as np

from desk_ros.core.trial import Segment, disjoint_segments, label_at


def segment(label: int, start: float, end: float) -> Segment:
    return Segment(f'S{label + 1}', start, end, True, 0, label)


def test_an_overlapped_segment_ends_where_the_next_starts_and_no_frame_changes_label():
    overlapping = [segment(1, 4.0, 9.0), segment(0, 0.0, 5.0)]  # file order is not time order
    disjoint, moved = disjoint_segments(overlapping, 0.0, 10.0)
    assert [(s.label, s.start, s.end) for s in disjoint] == [(0, 0.0, 4.0), (1, 4.0, 9.0)]
    assert moved == 1
    times = np.linspace(0.0, 10.0, 1001)
    np.testing.assert_array_equal(label_at(disjoint, times), label_at(overlapping, times))


def test_segments_are_clipped_to_the_recording_and_one_outside_it_is_dropped():
    segments = [segment(0, -3.0, -1.0), segment(1, -0.5, 2.0), segment(2, 2.0, 12.0)]
    disjoint, moved = disjoint_segments(segments, 0.0, 10.0)
    assert [(s.label, s.start, s.end) for s in disjoint] == [(1, 0.0, 2.0), (2, 2.0, 10.0)]
    assert moved == 3


def test_disjoint_segments_inside_the_recording_are_kept_as_they_are():
    segments = [segment(0, 0.0, 1.0), segment(1, 1.5, 3.0)]
    assert disjoint_segments(segments, 0.0, 3.0) == (segments, 0)
