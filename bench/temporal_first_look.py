# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A first look at a temporal network: a GRU over the causal window, plain leave-one-subject-out.

The figure behind the README's remark on temporal networks. Each reference-arm frame (every
4th) is classified from the causal window ending at it, resampled to 40 frames of the 14
channels (the rows of ``FeatureSpec('raw', window_seconds=...)``, calibrated as the training
report's leave-one-subject-out table is), standardised on the training subjects. One GRU
layer, the last hidden state to the seven surgemes; settings fixed before the run, not tuned.
Prints each held-out subject's frame accuracy of the network alone (no decoder) and the
pooled one. Needs PyTorch, which the package does not depend on:

    pip install -r bench/requirements-temporal.txt
    python bench/temporal_first_look.py --window 3
"""

from __future__ import annotations

import argparse
from pathlib import Path
import time
from typing import Optional

import numpy as np
import torch

from desk_ros.core.features import FeatureSpec, domain_calibration
from desk_ros.core.frames import FEATURE_CHANNELS
from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.io.readers import load_folder
from desk_ros.study.dataset import build

DEFAULT_DESK = Path(__file__).resolve().parent.parent.parent / 'shared' / 'desk' / 'yumi'
FRAMES = 40
HIDDEN = 64
EPOCHS = 12
BATCH = 256
LEARNING_RATE = 3e-3


class WindowGRU(torch.nn.Module):
    """One GRU layer over a window's frames; its last hidden state gives the class scores."""

    def __init__(self, channels: int, classes: int, hidden: int = HIDDEN):
        super().__init__()
        self.gru = torch.nn.GRU(channels, hidden, batch_first=True)
        self.out = torch.nn.Linear(hidden, classes)

    def forward(self, windows: torch.Tensor) -> torch.Tensor:
        _, last = self.gru(windows)
        return self.out(last[-1])


def fit_predict(train: np.ndarray, labels: np.ndarray, test: np.ndarray, seed: int) -> np.ndarray:
    """Train a :class:`WindowGRU` on ``train`` (n, frames, channels); return ``test``'s labels."""
    flat = train.reshape(-1, train.shape[2])
    mean, std = flat.mean(axis=0), flat.std(axis=0) + 1e-6
    x = torch.tensor((train - mean) / std, dtype=torch.float32)
    y = torch.tensor(labels)
    torch.manual_seed(seed)
    net = WindowGRU(train.shape[2], len(DESK_SURGEMES))
    optimiser = torch.optim.Adam(net.parameters(), lr=LEARNING_RATE)
    order = torch.Generator().manual_seed(seed)
    for _ in range(EPOCHS):
        batches = torch.randperm(len(x), generator=order).split(BATCH)
        for rows in batches:
            optimiser.zero_grad()
            torch.nn.functional.cross_entropy(net(x[rows]), y[rows]).backward()
            optimiser.step()
    with torch.no_grad():
        scores = net(torch.tensor((test - mean) / std, dtype=torch.float32))
    return scores.argmax(dim=1).numpy()


def main(argv: Optional[list[str]] = None) -> int:
    """Print the GRU's leave-one-subject-out frame accuracy per held-out subject, and pooled."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--data', type=Path, default=DEFAULT_DESK)
    parser.add_argument('--window', type=float, default=3.0, help='causal window, seconds')
    parser.add_argument('--stride', type=int, default=4)
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    trials = [t for t in load_folder(args.data).trials if t.segments]
    spec = FeatureSpec(
        'raw', frames=FRAMES, window_seconds=args.window, **domain_calibration(trials)
    )
    rows = build(trials, 'online', spec, stride=args.stride)
    windows = rows.features.reshape(len(rows), FRAMES, len(FEATURE_CHANNELS))
    started, hits = time.monotonic(), 0
    for subject in np.unique(rows.subjects):
        held = rows.subjects == subject
        predicted = fit_predict(
            windows[~held], rows.labels[~held], features=windows[held], family=args.seed
        )
        correct = int(np.sum(predicted == rows.labels[held]))
        hits += correct
        share = 100 * correct / held.sum()
        print(
            f'GRU, {args.window:g} s window, held out {subject}: {share:.1f} % '
            f'({time.monotonic() - started:.0f} s)',
            flush=True,
        )
    print(f'GRU, {args.window:g} s window, pooled: {100 * hits / len(rows):.1f} % of {len(rows)}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
