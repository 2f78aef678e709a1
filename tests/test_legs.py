# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The shipped model gives the same labels on every leg: the pinned venv and Ubuntu 24.04's.

``make test`` runs this module on both legs. The main leg writes its
offline labels to ``$DESK_ROS_LABELS_OUT``; the Ubuntu 24.04 leg compares
its own with that file (``$DESK_ROS_LABELS_REFERENCE``, required when set).
Both replay the same real bag live through the installed node and compare
live with offline.
"""

from dataclasses import replace
import json
import os
from pathlib import Path
import platform

from conftest import SAMPLE_BAG
import numpy as np
import pytest

from desk_ros.core.model import default_model_path, load_model
from desk_ros.core.recognizer import OnlineRecognizer
from desk_ros.core.stamps import stamp_key
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.replay import replay
from desk_ros.ros.bag_evaluation import evaluate_bag

pytestmark = pytest.mark.runtime
AGREEMENT_ACROSS_LEGS = 0.999
LIVE_SECONDS = 90.0  # of a real trial replayed live


def first_seconds(trial, seconds: float):
    """Cut the trial after its first ``seconds`` (both arms, segments starting before the cut)."""
    cut = trial.start + seconds
    arms = {
        arm: replace(
            series,
            time=series.time[series.time <= cut],
            frame=series.frame[series.time <= cut],
            joints=None if series.joints is None else series.joints[series.time <= cut],
        )
        for arm, series in trial.arms.items()
    }
    return replace(trial, arms=arms, segments=[s for s in trial.segments if s.start < cut])


@pytest.fixture(scope='module')
def bags(yumi, tmp_path_factory) -> dict:
    """Write the sample bag and the first annotated real YuMi trial of every subject, as bags."""
    folder = tmp_path_factory.mktemp('legs')
    paths = {'synthetic_yumi_S1_T1': SAMPLE_BAG}
    for subject in sorted({t.subject for t in yumi.trials}):
        trial = next(t for t in yumi.trials if t.subject == subject and t.segments)
        name = f'{trial.subject}_{trial.trial}'
        write_bag(trial, folder / name)
        paths[name] = folder / name
    return paths


@pytest.fixture(scope='module')
def live_bag(real_trial, tmp_path_factory) -> Path:
    """Write the first 90 s of the first real YuMi trial as a bag.

    The sample bag's live replay through the shipped model is tests/ros/test_live.py's (main
    leg); this one proves the node on both legs.
    """
    path = tmp_path_factory.mktemp('live') / 'real_start'
    write_bag(first_seconds(real_trial, LIVE_SECONDS), path)
    return path


def test_offline_labels_of_the_shipped_model_agree_across_legs(bags):
    model = load_model(default_model_path(), row_kind='online')
    labels = {}
    for name, path in bags.items():
        result = replay(read_bag(path), OnlineRecognizer(model))
        assert len(result.labels) > 500, name
        labels[name] = {
            'stamps_ns': [stamp_key(s) for s in result.stamps],
            'labels': result.labels.tolist(),
            'raw_labels': result.raw_labels.tolist(),
        }
    record = {'python': platform.python_version(), 'numpy': np.__version__, 'bags': labels}
    if os.environ.get('DESK_ROS_LABELS_OUT'):
        Path(os.environ['DESK_ROS_LABELS_OUT']).write_text(json.dumps(record), encoding='utf-8')
    if not os.environ.get('DESK_ROS_LABELS_REFERENCE'):
        return
    reference = json.loads(
        Path(os.environ['DESK_ROS_LABELS_REFERENCE']).read_text(encoding='utf-8')
    )
    assert sorted(reference['bags']) == sorted(labels)
    frames = agreeing = 0
    for name, ours in labels.items():
        theirs = reference['bags'][name]
        assert ours['stamps_ns'] == theirs['stamps_ns'], f'{name}: labelled at other stamps'
        for key in ('labels', 'raw_labels'):
            same = int(np.sum(np.array(ours[key]) == np.array(theirs[key])))
            frames, agreeing = frames + len(ours[key]), agreeing + same
    share = agreeing / frames
    print(
        f'labels agree with Python {reference["python"]} / numpy {reference["numpy"]} on '
        f'{agreeing}/{frames} frames ({100 * share:.3f} %)'
    )
    assert share >= AGREEMENT_ACROSS_LEGS


def test_the_installed_node_labels_a_real_bag_live_as_the_offline_replay_does(live_bag):
    evaluation = evaluate_bag(live_bag, default_model_path(), 'both', speed=4.0)
    live, agreement = evaluation.live, evaluation.agreement
    assert live.result.returncode == 0
    # best-effort input over DDS: a busy machine may lose a message now and then (CI saw one per
    # input, labels agreeing); what is lost is counted, and must stay a trace
    sent = sum(live.result.sent.values())
    assert sum(live.dropped.values()) <= max(4, 0.002 * sent), (live.dropped, sent)
    assert agreement.compared >= 0.99 * len(live.result.stamps) > 500
    assert agreement.share >= 0.99
    assert live.missing == evaluation.offline.missing
