# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""docs/your-robot.md runs as written: every ``bash`` block, in order, in a scratch folder."""

import json
import os
from pathlib import Path
import re
import shutil
import subprocess

from conftest import ROOT, TEAM_RUN
from domains import next_domain_id
import pytest

TUTORIAL = ROOT / 'docs' / 'your-robot.md'


def tutorial_commands() -> list[str]:
    """Return the command lines of the tutorial's ``bash`` blocks, in order."""
    blocks = re.findall(r'^```bash\n(.*?)^```', TUTORIAL.read_text(encoding='utf-8'), re.M | re.S)
    return [line for block in blocks for line in block.splitlines() if line.strip()]


def test_the_tutorial_has_a_command_for_each_step():
    commands = ' '.join(tutorial_commands())
    verbs = ('generate --lab', 'annotate write', 'annotate export', 'annotate check')
    for verb in (*verbs, 'annotate shift', 'train', 'evaluate'):
        assert f'ros2 run desk_ros {verb}' in commands
    assert '--launch' in commands  # the node deployed through the launch file


@pytest.fixture(scope='module')
def ran_tutorial(tmp_path_factory):
    """Run the tutorial's commands in a fresh folder; return the folder."""
    if shutil.which('ros2') is None:
        reason = 'the ros2 command line is not installed (../shared/ros2-cli/install.sh)'
        if TEAM_RUN:
            pytest.fail(reason + '; make test installs it')
        pytest.skip(reason)
    folder = tmp_path_factory.mktemp('tutorial')
    # a domain this process holds: two test processes may each run the tutorial at once
    domain = str(next_domain_id())
    env = dict(os.environ, ROS_DOMAIN_ID=domain, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for command in tutorial_commands():
        done = subprocess.run(
            ['bash', '-c', command],
            cwd=folder,
            env=env,
            capture_output=True,
            text=True,
            timeout=900,
        )
        assert done.returncode == 0, f'{command}\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}'
    return folder


def test_the_tutorial_trains_a_dvrk_model_that_carries_its_topics_and_gripper_range(ran_tutorial):
    manifest = json.loads((ran_tutorial / 'models' / 'dvrk_lab.json').read_text())
    assert manifest['inputs']['robot'] == 'dvrk'
    assert manifest['inputs']['topics']['right_pose'] == 'PSM1/measured_cp'
    assert manifest['classes'] == ['S1', 'S2', 'S3', 'S4', 'S5', 'S6', 'S7']


def test_the_tutorials_live_node_labels_every_frame_as_the_offline_replay(ran_tutorial):
    evaluation = json.loads(
        (ran_tutorial / 'reports' / 'dvrk_lab_eval' / 'evaluation.json').read_text()
    )
    (bag,) = evaluation
    agreement = bag['agreement']
    assert agreement['compared'] > 1000
    # every frame alike, unless input was counted lost, late or out of order (a busy machine
    # drops a best-effort message now and then, or delivers a right pose after the left one of
    # the same stamp): then no more frames differ than inputs were counted so, and at most 1 %
    # (a fresh-clone CI run: 14 of 7,370 frames, with 113 late right poses and 4 dropped)
    disagreeing = agreement['compared'] - agreement['agreeing']
    anomalies = sum(agreement['input_anomalies'].values())
    print(f'live = offline on {agreement["agreeing"]}/{agreement["compared"]} frames')
    assert disagreeing == 0 or (
        disagreeing <= anomalies and disagreeing <= 0.01 * agreement['compared']
    ), agreement
    assert bag['offline']['frame_accuracy'] > 0.5  # an operator the model never saw


def test_the_exported_annotations_are_the_csv_that_went_in(ran_tutorial):
    exported = (ran_tutorial / 'lab' / 'S3_T2_exported.csv').read_bytes()
    assert exported == (ran_tutorial / 'lab' / 'bags' / 'S3' / 'S3_T2.csv').read_bytes()
    assert Path(ran_tutorial / 'lab' / 'annotated' / 'S3_T2' / 'metadata.yaml').is_file()


def test_the_annotation_check_times_every_trial_and_the_shift_says_by_how_much(ran_tutorial):
    check = ran_tutorial / 'reports' / 'annotation_check'
    rows = [line.split(',') for line in (check / 'offsets.csv').read_text().splitlines()[1:]]
    trials = [r for r in rows if r[0] == 'trial']
    assert len(trials) == 6 and all(r[3] and int(r[5]) >= 3 for r in trials)
    assert sorted(p.name for p in check.glob('*.png')) == [f'offsets_S{i}.png' for i in (1, 2, 3)]
    (own,) = [r for r in trials if r[1].endswith('S3_T2')]
    aligned = (ran_tutorial / 'lab' / 'S3_T2_aligned.csv').read_text().splitlines()
    assert aligned[0].startswith('# lab/bags/S3/S3_T2: ')
    by = re.search(r'shifted by ([-+][0-9.]+) s, estimated from [0-9]+ gripper events', aligned[0])
    # markers learned from the one bag: the same offset as the check's, near enough
    assert by and abs(float(by.group(1)) - float(own[3])) < 0.05


def loso_pooled(folder: Path, *data: str) -> float:
    """Return the online leave-one-subject-out accuracy (pooled) of ``train`` on ``data``."""
    from desk_ros.study.experiments import summarise
    from desk_ros.study.run import train
    from desk_ros.train_options import parse_args

    config = parse_args(
        [*data, '--protocols', 'online', '--classifiers', 'extra_trees', '--out', str(folder)]
    )
    table = summarise(train(config).findings.folds)
    return table['online', 'extra_trees', 'loso']['pooled']


def test_the_bag_route_scores_a_new_operator_as_the_desk_files_of_the_same_recordings(
    ran_tutorial,
):
    """The tutorial's dVRK bags and the DESK files they were made from, trained alike."""
    lab = ran_tutorial / 'lab'
    bags = loso_pooled(ran_tutorial / 'loso_bags', '--data', str(lab / 'bags'), '--robot', 'dvrk')
    files = loso_pooled(ran_tutorial / 'loso_files', '--data', str(lab / 'native'))
    print(f'online LOSO, extra trees: bags {100 * bags:.1f} %, DESK files {100 * files:.1f} %')
    assert abs(bags - files) <= 0.02
