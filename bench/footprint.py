# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Footprint probe: resident memory of a fresh process after each start-up stage, as JSON.

    python bench/footprint.py MODEL.json

Stages, in the order the node goes through them: the interpreter, numpy,
rclpy, onnxruntime, the node's module (everything it imports), the model
loaded (onnxruntime session built), and the freed heap returned to the
system as the node does before it spins. Run by ``benchmark.py``, once per
model and round, in a process of its own so that nothing else is resident.
"""

import json
import sys
import time

import psutil

STARTED = time.perf_counter()
PROCESS = psutil.Process()
stages = {'python': PROCESS.memory_info().rss}


def stage(name: str) -> None:
    stages[name] = PROCESS.memory_info().rss


import numpy  # noqa: E402,F401

stage('numpy')
import rclpy  # noqa: E402,F401

stage('rclpy')
import onnxruntime  # noqa: E402,F401

stage('onnxruntime')
from desk_ros.core.graph_session import return_freed_heap  # noqa: E402
from desk_ros.core.model import load_model  # noqa: E402
import desk_ros.recognizer  # noqa: E402,F401  (everything the node imports)

stage('desk_ros.recognizer')
model = load_model(sys.argv[1], row_kind='online')  # held, as the node holds it
stage('model loaded')
loaded = time.perf_counter() - STARTED
return_freed_heap()
stage('freed heap returned')
assert model.classes
print(json.dumps({'rss_mb': {k: v / 1e6 for k, v in stages.items()}, 'import_and_load_s': loaded}))
