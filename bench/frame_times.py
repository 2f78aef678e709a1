# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Time each labelled frame of real YuMi bags through whichever desk_ros is on the path.

Run by ``bench/benchmark.py --baseline`` once under today's code and once under a baseline
install, in turn, so that both are timed on the same frames in one run. Prints one JSON line:
the frames, p50/p99 of a push that labels (readiness, spacing, features, model, decoder,
segment events), and a digest of every frame's stamp, published and raw label, confirmed labels
and segment events (equal digests: the same on every frame).
"""

from __future__ import annotations

import argparse
import gc
import hashlib
import json
from pathlib import Path
import tempfile
import time

import numpy as np

from desk_ros.core.model import default_model_path, load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.readers import load_folder


def push(recognizer: OnlineRecognizer, msg):
    """Push one bag message; return its recognition and the segment events it issues.

    Through today's API or a baseline's (before segment events came with the recognition), so
    that both are timed on the same work.
    """
    if not hasattr(recognizer, 'push'):  # a baseline
        if msg.kind == 'gripper':
            recognizer.push_gripper(msg.arm, msg.stamp, msg.values[0])
            return None, ()
        result = recognizer.push_pose(msg.arm, msg.stamp, msg.values[:3], msg.values[3:])
        return result, () if result is None else recognizer.segment_events(result)
    result = recognizer.push(msg.arm, msg.kind, msg.stamp, msg.values)
    return result, () if result is None else result.events


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--desk', type=Path, required=True, help='real YuMi folder')
    parser.add_argument('--trials', type=int, default=29, help='annotated trials, in order')
    args = parser.parse_args()
    model = load_model(default_model_path(), row_kind='online')
    trials = [t for t in load_folder(args.desk).trials if t.segments][: args.trials]
    with tempfile.TemporaryDirectory(prefix='desk_frames_') as work:
        bags = []
        for trial in trials:
            path = Path(work) / trial.name.replace('/', '_')
            write_bag(trial, path)
            bags.append(read_bag(path))
    gc.collect()
    gc.freeze()  # the bags' objects out of the collector's way, as in a node that holds none
    times, digest, clock = [], hashlib.sha256(), time.perf_counter
    for contents in bags:
        recognizer = OnlineRecognizer(model)
        for msg in contents.messages:
            started = clock()
            result, events = push(recognizer, msg)
            if result is not None:
                times.append(clock() - started)
                digest.update(f'{result.stamp!r} {result.index} {result.raw_index};'.encode())
                for confirmed in result.confirmed:
                    label = int(np.argmax(confirmed.probabilities))
                    digest.update(f'confirmed {confirmed.stamp!r} {label};'.encode())
                for event in events:
                    digest.update(f'{event.to_json()};'.encode())
    t = np.asarray(times) * 1e3
    print(
        json.dumps(
            {
                'frames': len(t),
                'p50_ms': float(np.percentile(t, 50)),
                'p99_ms': float(np.percentile(t, 99)),
                'labels_sha256': digest.hexdigest(),
            }
        )
    )
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
