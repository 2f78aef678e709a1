# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the study's experiments choose among and sweep over, fixed before their runs on real data.

The windows a model ships with, the candidates of sequence-wise and online nested selection,
the decoder weights the decoding study reports, and the sim-to-real sweep's ratios and splits.
"""

from __future__ import annotations

from dataclasses import replace

from desk_ros.study.choice import Grid, SequenceCandidate, SequenceGrid
from desk_ros.study.config import MIRRORED, TrainConfig
from desk_ros.study.names import DEFAULT_ONLINE, DEPLOYABLE_FAMILIES, NESTED_FAMILIES

__all__ = [
    'nested_grid',
    'DECODER_WEIGHT',
    'DEFAULT_SEQUENCE',
    'NESTED_GRID',
    'SEQUENCE_GRID',
    'STUDY_WEIGHTS',
    'TRANSFER_SEEDS',
    'TRANSFER_SHARES',
]

# the transfer sweep's shares of the target's annotated seconds (the study's Figure 3 ratios)
TRANSFER_SHARES = (0.0, 0.05, 0.1, 0.15, 0.25, 0.5, 1.0)
# orders the target's segments are shared in: the sweep moves by several points between them
TRANSFER_SEEDS = (0, 1, 2)
# the plain forward filter; other weights are reported, not chosen on test subjects
DECODER_WEIGHT = 1.0
STUDY_WEIGHTS = (0.5, DECODER_WEIGHT, 2.0)
DEFAULT_SEQUENCE = {'variant': 'raw'}
# What sequence-wise nested selection chooses among (fixed before its first run on real data):
# the study's raw rows, with the segment's duration, or FFT coefficients with it; extra trees,
# MiniRocket, and the mean of the two
SEQUENCE_GRID = SequenceGrid(
    features={
        'raw': DEFAULT_SEQUENCE,
        'raw + duration': {**DEFAULT_SEQUENCE, 'include_duration': True},
        'rfft_phase 8 + duration': {
            'variant': 'rfft_phase',
            'coefficients': 8,
            'include_duration': True,
        },
    },
    candidates=(
        SequenceCandidate('raw', ('extra_trees',)),
        SequenceCandidate('raw + duration', ('extra_trees',)),
        SequenceCandidate('rfft_phase 8 + duration', ('extra_trees',)),
        SequenceCandidate('raw', ('minirocket',)),
        SequenceCandidate('raw', ('extra_trees', 'minirocket')),
    ),
)
# What nested selection chooses among (the report's "Nested selection"): the shipped windows and
# two neighbours, the decoder's exponent, expected durations and blend, with extra trees;
# LightGBM and its mean with extra trees are compared under the same procedure but not deployed:
# the mean would take the node past its footprint budget (README, Nested selection). MiniRocket
# (--nested-families ... minirocket) classifies the raw 8 s window (40 frames: the context the
# FFT choices carry as their 8 s window); its graph is over the per-frame budget, so it is
# compared, not deployed. Every candidate is scored after 3 s of history (the shipped main
# window), a longer window's start held as the extra windows' is.
NESTED_GRID = Grid(
    features={
        '3 s + 8 s + 0.5 s': DEFAULT_ONLINE,
        '3 s + 8 s': {**DEFAULT_ONLINE, 'extra_windows': ((8.0, 4),)},
        '1.5 s + 8 s + 0.5 s': {**DEFAULT_ONLINE, 'window_seconds': 1.5},
        'raw 8 s': {'variant': 'raw', 'window_seconds': 8.0},
    },
    families=NESTED_FAMILIES,
    blends=(0.0, 0.25, 0.5, 0.75, 1.0),
    duration_scales=(0.5, 0.7, 1.0),
    deployable=DEPLOYABLE_FAMILIES,
    lead=DEFAULT_ONLINE['window_seconds'],
)


def nested_grid(config: TrainConfig) -> Grid:
    """Return the grid nested selection runs for ``config``: its families, its mirroring."""
    return replace(NESTED_GRID, families=config.nested_families, mirrored=MIRRORED[config.mirror])
