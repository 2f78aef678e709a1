# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Replay evaluation: the sample bag through the core offline and through the node live."""

import threading
import time

from conftest import SAMPLE_BAG
import numpy as np
import pytest

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.errors import DeskError
from desk_ros.evaluate import main as evaluate_main
from desk_ros.io.bag import read_bag
from desk_ros.ros.bag_evaluation import evaluate_bag


@pytest.fixture(scope='module')
def live_view():
    """Return the list the live replay of the sample bag reports its statuses into."""
    return []


@pytest.fixture(scope='module')
def live_evaluation(synthetic_model, live_view):
    return evaluate_bag(SAMPLE_BAG, synthetic_model, 'both', speed=2.0, on_status=live_view.append)


def test_live_replay_of_the_sample_bag_labels_the_unseen_operator(live_evaluation):
    live = live_evaluation.live
    assert live.result.returncode == 0  # the node shut down cleanly on Ctrl-C
    assert live.scores.frames_scored > 500
    # SYNTHETIC data; measured 0.933 decoded (0.921 raw)
    assert live.scores.frame_accuracy >= 0.85
    assert live.scores.edit_score >= 80  # measured 100 decoded
    assert all(v == 0 for v in live.dropped.values())
    assert live.result.unmatched_labels == 0
    assert live.latency_ms['p99'] < 100


def test_a_live_replay_reports_where_it_is_while_it_runs_and_when_it_is_done(
    live_evaluation, live_view
):
    live = live_evaluation.live.result
    assert len(live_view) >= 10  # the sample bag at 2x: every 0.25 s for several seconds
    *running, last = live_view
    assert not any(s.finished for s in running) and last.finished
    assert [s.bag_s for s in live_view] == sorted(s.bag_s for s in live_view)
    assert last.bag_s == last.total_s and last.labels == len(live.stamps) + live.unmatched_labels
    assert last.label in live_evaluation.classes and 0 < last.probability <= 1
    assert last.missing == 0
    # the annotation shown is the bag's at that label's stamp
    annotated = {s.annotated for s in live_view if s.annotated is not None}
    assert annotated <= set(live_evaluation.classes) and len(annotated) >= 2


def test_live_and_offline_replay_agree_and_disagreements_have_a_counted_cause(live_evaluation):
    agreement = live_evaluation.agreement
    assert agreement.compared >= 0.99 * len(live_evaluation.live.result.stamps)
    assert agreement.share >= 0.99
    assert agreement.explained, (
        f'{agreement.compared - agreement.agreeing} disagreements with no late input'
    )
    offline, live = live_evaluation.offline, live_evaluation.live
    assert abs(offline.scores.frame_accuracy - live.scores.frame_accuracy) <= 0.01
    # the sample bag has no gaps
    assert live.missing == offline.missing == {}


def test_the_confirmed_labels_live_are_the_offline_ones_a_second_late(live_evaluation):
    offline, live = live_evaluation.offline, live_evaluation.live
    confirmed = live_evaluation.confirmed_agreement
    # every frame but the last second's, live as offline
    frames = offline.frames
    expected = int(np.sum(frames.stamps <= frames.stamps[-1] - DEFAULT_LAG_S))
    assert len(frames.confirmed_stamps) == expected
    assert confirmed.compared >= 0.99 * expected and confirmed.live_only == 0
    assert confirmed.agreeing == confirmed.compared or live_evaluation.agreement.explained
    assert confirmed.share >= 0.99
    assert (
        abs(offline.confirmed_scores.frame_accuracy - live.confirmed_scores.frame_accuracy) <= 0.01
    )


def test_offline_evaluation_reports_the_gaps_of_a_real_bag_as_the_reader_counts_them(
    real_trial, synthetic_model, tmp_path
):
    from desk_ros.core.gaps import count_gaps
    from desk_ros.io.bag import write_bag

    trial = real_trial
    write_bag(trial, tmp_path / 'real')
    evaluation = evaluate_bag(tmp_path / 'real', synthetic_model, 'offline')
    assert evaluation.live is None and evaluation.agreement is None
    missing = evaluation.offline.missing
    expected = {
        f'{arm}/{kind}': count_gaps(trial.arms[arm].time)[1]
        for arm in ('left', 'right')
        for kind in ('pose', 'gripper')
    }
    assert missing == expected and min(expected.values()) > 0


def test_evaluate_writes_a_report_with_scores_confusion_and_timeline(
    synthetic_model, tmp_path, capsys
):
    assert (
        evaluate_main(
            [
                str(SAMPLE_BAG),
                '--model',
                str(synthetic_model),
                '--mode',
                'offline',
                '--out',
                str(tmp_path),
            ]
        )
        == 0
    )
    text = (tmp_path / 'evaluation.md').read_text()
    assert 'synthetic_yumi_S1_T1 offline' in text and 'real time' in text
    assert (tmp_path / 'confusion_offline.png').stat().st_size > 1000
    assert (tmp_path / 'evaluation.json').is_file()
    assert (tmp_path / 'timeline_synthetic_yumi_S1_T1.png').stat().st_size > 10000
    assert '![timeline of synthetic_yumi_S1_T1](timeline_synthetic_yumi_S1_T1.png)' in text


def test_evaluate_lag_sets_how_far_back_both_runs_confirm(synthetic_model, tmp_path):
    import json

    out = tmp_path / 'half'
    args = [str(SAMPLE_BAG), '--model', str(synthetic_model), '--speed', '4', '--lag', '0.5']
    assert evaluate_main([*args, '--segments-from', 'confirmed', '--out', str(out)]) == 0
    entry = json.loads((out / 'evaluation.json').read_text())[0]
    assert entry['offline_confirmed']['lag_s'] == 0.5
    assert entry['confirmed_agreement']['share'] >= 0.99  # the node was given lag 0.5 too
    assert 'offline, confirmed 0.5 s back' in (out / 'evaluation.md').read_text()
    # the segment events come from the confirmed labels, 0.5 s back, live as offline
    agreement = entry['event_agreement']
    assert agreement['identical_live'] >= 0.95 * agreement['offline_events'] > 0
    off = tmp_path / 'off'
    assert evaluate_main([*args[:-1], '0', '--mode', 'offline', '--out', str(off)]) == 0
    assert 'offline_confirmed' not in json.loads((off / 'evaluation.json').read_text())[0]


def test_a_bag_without_annotations_cannot_be_scored(tmp_path, taurus, synthetic_model):
    from desk_ros.io.bag import write_bag

    write_bag(taurus.trials[0], tmp_path / 'taurus')
    assert read_bag(tmp_path / 'taurus').segments == []
    with pytest.raises(DeskError, match='no /desk/annotations'):
        evaluate_bag(tmp_path / 'taurus', synthetic_model, 'offline')


@pytest.fixture(scope='module')
def real_replay(yumi, tmp_path_factory):
    """Replay a real YuMi trial with failed attempts through the shipped model, both modes."""
    from desk_ros.core.model import default_model_path
    from desk_ros.io.bag import write_bag

    failing = [t for t in yumi.trials if sum(not s.passed for s in t.segments) >= 3]
    trial = min(failing, key=lambda t: t.end - t.start)  # S3_T4, 179 s: 45 s live at 4x
    path = tmp_path_factory.mktemp('real') / 'bag'
    write_bag(trial, path)
    return evaluate_bag(path, default_model_path(), 'both', speed=4.0)


@pytest.mark.parametrize('bag', ['sample', 'real'])
def test_segment_events_and_outcomes_come_out_of_the_live_node_as_offline(
    bag, real_replay, tmp_path_factory
):
    from desk_ros.core.model import default_model_path

    result = (
        real_replay
        if bag == 'real'
        else evaluate_bag(SAMPLE_BAG, default_model_path(), 'both', speed=4.0)
    )
    offline, live = result.offline.frames.events, result.live.result.events
    kinds = {e.kind for e in live}
    assert kinds == {'start', 'end', 'outcome'}
    total, same = result.event_agreement.offline, result.event_agreement.identical
    assert total == len(offline) > 20
    # the node labelled every frame the offline replay did, alike, from the same input: its
    # events are the same. A late pose (counted) changes no label but the arms' frames an
    # attempt's outcome is judged on: the CI run of 00fcc23 had one, and 87 of 88 events alike
    labelled_alike = (
        result.agreement.agreeing == result.agreement.compared == len(result.offline.frames.stamps)
    )
    late_or_lost = sum(
        sum(a.input_anomalies.values())
        for a in (result.agreement, result.confirmed_agreement)
        if a is not None
    )
    assert same == total or not labelled_alike or late_or_lost > 0
    assert same >= 0.95 * total
    assert result.live.segments.f1() == pytest.approx(result.offline.segments.f1(), abs=5.0)
    assert result.offline.segments.f1(0.1) > 50  # real: measured 79 (ungated, nested study)


def test_a_live_replay_refuses_a_domain_where_another_recognizer_publishes(
    synthetic_model, tmp_path
):
    """Its labels would be counted as the replay's (1,768 labels for 900 frames, before)."""
    import os
    import signal
    import subprocess
    import time

    from domains import next_domain_id

    from desk_ros.ros.live import recognizer_executable, stoppable

    domain = next_domain_id()
    other = subprocess.Popen(
        stoppable([str(recognizer_executable())]),
        env=dict(os.environ, ROS_DOMAIN_ID=str(domain)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert 'loaded' in other.stderr.readline()  # its start-up line: publishing from here
        time.sleep(3.0)  # announced on the domain well before the replay looks
        with pytest.raises(
            DeskError, match='another recognizer publishes /recognizer/surgeme_estimate'
        ):
            evaluate_bag(SAMPLE_BAG, synthetic_model, 'live', domain_id=domain)
    finally:
        other.send_signal(signal.SIGINT)
        other.wait(timeout=20)


def test_a_replay_into_a_domain_where_another_node_takes_the_input_sends_it_nothing(
    synthetic_model,
):
    """Refused before its first message: the listener hears none of the replay."""
    from domains import next_domain_id
    from geometry_msgs.msg import PoseStamped
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import qos_profile_sensor_data

    domain = next_domain_id()
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    heard = []
    try:
        listener = Node('listener', context=context)
        listener.create_subscription(
            PoseStamped, '/desk/left/pose', heard.append, qos_profile_sensor_data
        )
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(listener)
        spinning = threading.Event()

        def spin():
            while not spinning.is_set():
                executor.spin_once(timeout_sec=0.05)

        thread = threading.Thread(target=spin, daemon=True)
        thread.start()
        try:
            with pytest.raises(DeskError, match='another node subscribes to /desk/left/pose'):
                evaluate_bag(SAMPLE_BAG, synthetic_model, 'live', domain_id=domain)
            time.sleep(0.5)
        finally:
            spinning.set()
            thread.join()
        assert heard == []
        listener.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
