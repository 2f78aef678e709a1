# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""What the fixed-lag smoother costs per frame at label rates and lags, on the shipped task model.

``FixedLagSmoother.step`` alone (the causal decoder's step included), on synthetic frames:
regular stamps at each rate, class probabilities drawn from a Dirichlet (not DESK data; the
cost does not depend on the values). The second half of each run is timed, once the lag is
full. Prints p50, p99 and the largest in microseconds.

    python bench/smoother_rates.py
"""

from __future__ import annotations

import argparse
import time
from typing import Optional

import numpy as np

from desk_ros.core.confirmed import FixedLagSmoother
from desk_ros.core.decoder import TaskDecoder
from desk_ros.core.model import default_model_path, load_model


def step_times(decoder: TaskDecoder, rate: float, lag: float, seed: int = 0) -> np.ndarray:
    """Return the microseconds of each timed step at ``rate`` frames/s and ``lag`` seconds."""
    frames = int(max(2000, rate * lag * 4))
    stamps = np.arange(frames) / rate
    probabilities = np.random.default_rng(seed).dirichlet(
        np.full(len(decoder.model.stages), 0.5), frames
    )
    smoother, times, clock = FixedLagSmoother(decoder, lag), [], time.perf_counter
    for stamp, p in zip(stamps, probabilities, strict=True):
        started = clock()
        smoother.step(stamp, p)
        times.append(clock() - started)
    return np.asarray(times[frames // 2 :]) * 1e6


def main(argv: Optional[list[str]] = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--rates', type=float, nargs='+', default=[8.5, 30.0, 100.0, 1000.0])
    parser.add_argument('--lags', type=float, nargs='+', default=[0.5, 1.0, 2.0])
    args = parser.parse_args(argv)
    model = load_model(default_model_path(), row_kind='online').manifest.task_model
    print('| frames/s | lag s | p50 us | p99 us | max us |\n|---|---|---|---|---|')
    for rate in args.rates:
        for lag in args.lags:
            t = step_times(TaskDecoder(model), rate, lag)
            figures = f'{np.median(t):.1f} | {np.percentile(t, 99):.1f} | {t.max():.0f}'
            print(f'| {rate:g} | {lag:g} | {figures} |', flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
