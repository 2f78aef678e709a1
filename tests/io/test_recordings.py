# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A lab's own bags as training data: any topics, its gripper units, CSV annotations."""

from dataclasses import replace
import re
import shutil

from domains import next_domain_id
import numpy as np
import pytest

from desk_ros.annotate import main as annotate
from desk_ros.core.model import read_manifest
from desk_ros.core.vocabulary import Vocabulary
from desk_ros.errors import DeskError
from desk_ros.io.annotation_csv import read_annotations
from desk_ros.io.bag import write_bag
from desk_ros.io.lab_bags import FOREIGN_YUMI, FOUR_GESTURES, relabelled, write_lab_bag
from desk_ros.io.recordings import load_recordings, read_recording
from desk_ros.io.sources import input_mapping
from desk_ros.ros.bag_evaluation import evaluate_bag
from desk_ros.train import main as train


def foreign_bag(trial, folder, **kwargs):
    """Write ``trial`` as a lab with FOREIGN_YUMI's topics records it; return the bag's path."""
    bag = folder / trial.subject / f'{trial.subject}_{trial.trial}'
    bag.parent.mkdir(parents=True, exist_ok=True)
    write_lab_bag(trial, bag, FOREIGN_YUMI, jitter_arm='right', jitter_s=0.003, **kwargs)
    return bag


def test_a_real_trial_read_through_a_foreign_bag_has_the_desk_files_kinematics(
    real_trial, tmp_path
):
    bag = foreign_bag(real_trial, tmp_path)
    read = read_recording(bag, FOREIGN_YUMI, subject=real_trial.subject, trial=real_trial.trial)
    left, right = read.arms['left'], real_trial.arms['left']
    np.testing.assert_array_equal(left.time, right.time)  # header stamps, to the bit
    np.testing.assert_allclose(left.frame, right.frame, atol=1e-9)  # gripper mm -> 0..1 too
    assert len(read.arms['right']) == len(real_trial.arms['right'])
    assert [s.surgeme for s in read.segments] == [s.surgeme for s in real_trial.segments_in_order]


def test_an_unjittered_foreign_bag_holds_the_segments_the_desk_route_trains_on(
    real_trial, tmp_path
):
    """Both routes see the same segments (trimmed as a CSV must be) and the same stamps."""
    assert real_trial.report.counts['segments_trimmed'] == 3  # S2_T1's overlaps
    bag = tmp_path / 'S2_T1'
    csv, moved = write_lab_bag(real_trial, bag, FOREIGN_YUMI)
    assert moved == 0
    read = read_recording(bag, FOREIGN_YUMI, subject=real_trial.subject, trial=real_trial.trial)
    for arm in ('left', 'right'):
        np.testing.assert_array_equal(read.arms[arm].time, real_trial.arms[arm].time)
    assert [(s.surgeme, s.start, s.end, s.passed) for s in read.segments] == [
        (s.surgeme, s.start, s.end, s.passed) for s in real_trial.segments
    ]


def test_a_bag_lacking_a_mapped_topic_is_refused_naming_it_and_the_topics_it_has(
    real_trial, tmp_path
):
    write_bag(real_trial, tmp_path / 'desk_topics')
    with pytest.raises(DeskError, match=r'no messages on .*/yumi/left/tool_pose.*the bag has'):
        read_recording(tmp_path / 'desk_topics', FOREIGN_YUMI, subject='S2', trial='T1')


def test_a_gripper_range_most_readings_fall_outside_is_refused_as_probably_wrong(
    real_trial, tmp_path
):
    bag = foreign_bag(real_trial, tmp_path)
    wrong = replace(FOREIGN_YUMI, gripper_closed=100.0, gripper_open=130.0)
    with pytest.raises(DeskError, match='probably the wrong range'):
        read_recording(bag, wrong, subject='S2', trial='T1')


@pytest.mark.parametrize(
    'line, problem',
    [
        ('5.0,x,S1', 'end is not a number'),
        ('5.0,4.0,S1', 'before it starts'),
        ('1.0,2.0', 'found 2 fields'),
        ('3.0,4.5,S2', 'overlaps the segment of line 2'),
        ('3.5,4.0,S9', "unknown label 'S9'"),
        ('90.0,200.0,S2', 'outside the recording'),
        ('4.0,4.5,S2,maybe', 'outcome must be pass or fail'),
    ],
)
def test_a_csv_line_that_cannot_be_used_is_refused_naming_file_and_line(tmp_path, line, problem):
    csv = tmp_path / 'a.csv'
    csv.write_text(f'start,end,label\n1.0,4.0,S1\n{line}\n', encoding='utf-8')
    vocabulary = Vocabulary(('S1', 'S2'))
    with pytest.raises(DeskError, match=f'{csv}:3: .*{problem}'):
        read_annotations(csv, vocabulary=vocabulary, recording=(0.0, 100.0))


def test_csv_to_bag_to_csv_is_exact_and_a_refused_csv_writes_nothing(real_trial, tmp_path):
    bag = foreign_bag(real_trial, tmp_path / 'lab')
    csv = bag.with_name(bag.name + '.csv')
    topics = [f'--topic={k}={v}' for k, v in FOREIGN_YUMI.topics.items()]
    assert annotate(['write', str(bag), str(csv), str(tmp_path / 'copy'), *topics]) == 0
    assert annotate(['export', str(tmp_path / 'copy'), str(tmp_path / 'out.csv'), *topics]) == 0
    assert (tmp_path / 'out.csv').read_text() == csv.read_text()
    relative = tmp_path / 'relative.csv'
    assert annotate(['export', str(tmp_path / 'copy'), str(relative), '--relative', *topics]) == 0
    back = tmp_path / 'copy_again'
    assert annotate(['write', str(bag), str(relative), str(back), '--relative', *topics]) == 0
    again = tmp_path / 'again.csv'
    assert annotate(['export', str(back), str(again), '--relative', *topics]) == 0
    assert again.read_text() == relative.read_text()
    broken = tmp_path / 'broken.csv'
    broken.write_text(csv.read_text() + 'not,a,row,at all\n', encoding='utf-8')
    assert annotate(['write', str(bag), str(broken), str(tmp_path / 'never'), *topics]) == 2
    assert not (tmp_path / 'never').exists()


def test_a_vocabulary_of_its_own_trains_deploys_and_evaluates(yumi, tmp_path, capsys):
    """Four gestures with names, none of them S<k>: the model, its outputs and scores follow."""
    trials = [relabelled(t, FOUR_GESTURES) for t in yumi.trials if t.subject in ('S2', 'S3')]
    bags = [foreign_bag(trial, tmp_path / 'bags', seed=k) for k, trial in enumerate(trials)]
    vocabulary = tmp_path / 'vocabulary.csv'
    vocabulary.write_text('reach,to the object\ngrasp\nlift\nhandover,to the other arm\n')
    loaded = load_recordings(
        tmp_path / 'bags',
        mapping=FOREIGN_YUMI,
        vocabulary=Vocabulary.from_labels(FOUR_GESTURES.values()),
    )
    assert loaded.vocabulary.classes == ('grasp', 'handover', 'lift', 'reach')
    topics = [f'--topic={k}={v}' for k, v in FOREIGN_YUMI.topics.items()]
    model = tmp_path / 'four.json'
    argv = ['--data', str(tmp_path / 'bags'), *topics, '--gripper-range', '0', '20']
    argv += ['--vocabulary', str(vocabulary), '--protocols', 'online', '--classifiers']
    argv += [
        'extra_trees',
        '--model-holdout',
        'S3',
        '--model',
        str(model),
        '--out',
        str(tmp_path / 'r'),
    ]
    assert train(argv) == 0
    written = (tmp_path / 'r' / 'report.md').read_text()
    assert re.search(r'trained on \d+ online rows, S3 held out;', written), written
    manifest = read_manifest(model)
    assert manifest.classes == ('reach', 'grasp', 'lift', 'handover')
    assert manifest.class_names['reach'] == 'to the object' and 'grasp' not in manifest.class_names
    assert manifest.inputs.topics['left_pose'] == 'yumi/left/tool_pose'
    assert manifest.inputs.gripper_open == 20.0
    # the held-out operator's shortest trial (129 s): its live replay is the longest step here
    spans = [(t.end - t.start, b) for t, b in zip(trials, bags, strict=True) if t.subject == 'S3']
    held_out = min(spans)[1]
    annotated = tmp_path / 'annotated'
    assert annotate(['write', str(held_out), str(held_out) + '.csv', str(annotated), *topics]) == 0
    result = evaluate_bag(annotated, model, 'both', speed=4.0, domain_id=next_domain_id())
    for run in (result.offline, result.live):
        assert set(run.scores.per_class_f1) == {'reach', 'grasp', 'lift', 'handover'}
        assert run.scores.confusion.shape == (4, 4)
        assert run.scores.frame_accuracy > 0.5  # an operator the model never saw
    # the installed node subscribed to the model's topics and published its four classes
    assert result.live.result.returncode == 0 and len(result.live.result.labels) > 100
    assert result.agreement.share >= 0.99, result.agreement


@pytest.fixture(scope='module')
def lab(tmp_path_factory):
    """Synthetic dVRK lab recordings, 2 operators x 2 trials, and another seed's: a simulator."""
    from desk_ros.io.lab_bags import write_lab_recordings

    folder = tmp_path_factory.mktemp('lab')
    write_lab_recordings(folder / 'real', 'dvrk', subjects=2, trials=2, seed=3)
    write_lab_recordings(folder / 'sim', 'dvrk', subjects=2, trials=2, seed=4)
    return folder


def test_the_transfer_sweep_takes_a_simulator_and_a_robot_as_bags(lab, tmp_path, capsys):
    argv = ['--data', str(lab / 'real' / 'bags'), '--robot', 'dvrk']
    argv += ['--source', str(lab / 'sim' / 'bags'), '--protocols', 'transfer']
    argv += ['--classifiers', 'extra_trees', '--out', str(tmp_path)]
    assert train(argv) == 0
    report = (tmp_path / 'report.md').read_text()
    assert f'Source domain: `{lab / "sim" / "bags"}`' in report
    assert 'transfer, shared calibration' in report and 'target only' in report


def test_bag_folders_picked_by_symbolic_link_are_read_once_each(lab, tmp_path):
    picked = tmp_path / 'picked'
    for operator in sorted((lab / 'real' / 'bags').iterdir()):
        if operator.is_dir():
            (picked / operator.name).mkdir(parents=True)
            first = sorted(p for p in operator.iterdir() if p.is_dir())[0]
            (picked / operator.name / first.name).symlink_to(first)
            shutil.copy(first.with_name(first.name + '.csv'), picked / operator.name)
    (picked / 'loop').symlink_to(picked)  # a link back up is walked once, not forever
    mapping = input_mapping('dvrk')
    loaded = load_recordings(picked, mapping=mapping)
    assert len(loaded.trials) == 2 and len({t.subject for t in loaded.trials}) == 2


def test_bags_read_side_by_side_are_the_trials_read_in_turn_and_a_bad_line_comes_back_whole(
    lab, tmp_path
):
    mapping = input_mapping('dvrk')
    folder = lab / 'real' / 'bags'
    in_turn = load_recordings(folder, mapping=mapping)
    side_by_side = load_recordings(folder, mapping=mapping, jobs=2)
    assert [t.name for t in side_by_side.trials] == [t.name for t in in_turn.trials]
    for a, b in zip(in_turn.trials, side_by_side.trials, strict=True):
        assert a.segments == b.segments and a.report.counts == b.report.counts
        for arm in ('left', 'right'):
            np.testing.assert_array_equal(a.arms[arm].frame, b.arms[arm].frame)
    broken = tmp_path / 'broken'
    shutil.copytree(folder, broken)
    csv = sorted(broken.rglob('*.csv'))[1]
    csv.write_text(csv.read_text() + '1,0,S1\n')
    with pytest.raises(DeskError, match=rf'{csv}:\d+: ends \(0\.0\) before it starts'):
        load_recordings(broken, mapping=mapping, jobs=2)


def test_topics_named_for_a_folder_without_bags_are_refused_naming_it(tmp_path, capsys):
    (tmp_path / 'empty').mkdir()
    argv = ['--data', str(tmp_path / 'empty'), '--topic', 'left_pose=/arm_l/pose']
    assert train([*argv, '--protocols', 'online', '--out', str(tmp_path / 'r')]) == 2
    err = capsys.readouterr().err
    assert f'{tmp_path / "empty"}: no rosbag2 bags' in err and 'DESK arm files' not in err


def test_train_refuses_bags_it_cannot_use_naming_them_with_exit_code_2(lab, tmp_path, capsys):
    bags = ['--data', str(lab / 'real' / 'bags')]
    assert train([*bags, '--protocols', 'online', '--out', str(tmp_path / 'a')]) == 2
    assert 'no messages on /desk/left/pose' in capsys.readouterr().err  # desk topics: none
    broken = tmp_path / 'broken'
    shutil.copytree(lab / 'real' / 'bags', broken)
    csv = next(broken.rglob('*.csv'))
    csv.write_text(csv.read_text() + '12.0,oops,S1,pass\n')
    argv = ['--data', str(broken), '--robot', 'dvrk', '--protocols', 'online']
    assert train([*argv, '--out', str(tmp_path / 'b')]) == 2
    lines = len(csv.read_text().splitlines())
    assert f'{csv}:{lines}: end is not a number' in capsys.readouterr().err
    assert train([*argv, '--gripper-range', '5', '9', '--out', str(tmp_path / 'c')]) == 2
    assert 'probably the wrong range' in capsys.readouterr().err
