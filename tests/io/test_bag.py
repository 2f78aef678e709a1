# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Converting DESK trials to rosbag2 and reading them back."""

from itertools import pairwise
import json

from conftest import SAMPLE_BAG
import numpy as np
import pytest
import yaml

from desk_ros.convert import main as convert_main
from desk_ros.core.frames import matrix_from_quaternion, rpy_from_matrix
from desk_ros.core.trial import ARMS
from desk_ros.errors import DeskError
from desk_ros.generate import main as generate_main
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.conversion import convert_folder

pytestmark = pytest.mark.runtime


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_every_sample_written_is_read_back_identical(real_trial, tmp_path, storage):
    summary = write_bag(real_trial, tmp_path / 'bag', storage)
    contents = read_bag(tmp_path / 'bag')
    for arm in ARMS:
        series = real_trial.arms[arm]
        poses = [m for m in contents.messages if m.arm == arm and m.kind == 'pose']
        grippers = [m for m in contents.messages if m.arm == arm and m.kind == 'gripper']
        assert len(poses) == len(grippers) == len(series)
        np.testing.assert_allclose([m.stamp for m in poses], series.time, rtol=0, atol=5e-7)
        values = np.array([m.values for m in poses])
        np.testing.assert_array_equal(values[:, :3], series.frame[:, :3])
        rpy = rpy_from_matrix(matrix_from_quaternion(values[:, 3:]))
        wrapped = np.angle(np.exp(1j * (rpy - series.frame[:, 3:6])))
        np.testing.assert_allclose(wrapped, 0, atol=1e-9)
        np.testing.assert_array_equal([m.values[0] for m in grippers], series.frame[:, 6])

    def key(seg):
        return seg.line, seg.surgeme, seg.start, seg.end, seg.passed

    assert sorted(map(key, contents.segments)) == sorted(map(key, real_trial.segments))
    assert (
        contents.metadata['subject'] == real_trial.subject and contents.metadata['robot'] == 'yumi'
    )
    assert summary.rows_read == sum(len(real_trial.arms[a]) for a in ARMS) + sum(
        summary.dropped.values()
    )


def test_bag_metadata_is_jazzy_version_9_with_qos_profiles(real_trial, tmp_path):
    write_bag(real_trial, tmp_path / 'bag')
    info = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information'
    ]
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    topics = {
        t['topic_metadata']['name']: t['topic_metadata'] for t in info['topics_with_message_count']
    }
    assert topics['/desk/left/pose']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    assert topics['/desk/trial']['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert set(topics) == {
        '/desk/trial',
        '/desk/annotations',
        '/desk/left/pose',
        '/desk/right/pose',
        '/desk/left/gripper',
        '/desk/right/gripper',
    }


def test_a_replay_meets_each_stamp_s_inputs_before_the_reference_pose(real_trial, tmp_path):
    write_bag(real_trial, tmp_path / 'bag')
    messages = read_bag(tmp_path / 'bag').messages
    assert all(a.log_ns <= b.log_ns for a, b in pairwise(messages))
    seen = set()
    for m in messages:
        if m.arm == 'left' and m.kind == 'pose':
            stamp = round(m.stamp * 1e6)
            assert ('left', 'gripper', stamp) in seen
            if round(m.stamp * 1e6) in {
                round(t * 1e6) for t in real_trial.arms['right'].time[:50]
            }:
                assert ('right', 'pose', stamp) in seen
        seen.add((m.arm, m.kind, round(m.stamp * 1e6)))


def test_converting_a_folder_accounts_for_every_row_and_refuses_to_overwrite(tmp_path, capsys):
    generate_main(
        ['--out', str(tmp_path / 'rec'), '--robots', 'dvrk', '--subjects', '1', '--trials', '2']
    )
    assert convert_main([str(tmp_path / 'rec' / 'dvrk'), str(tmp_path / 'bags')]) == 0
    out = capsys.readouterr()
    assert '2 bags written' in out.out and 'converting' in out.err
    for line in (row for row in out.out.splitlines() if 'kinematic rows read' in row):
        read = int(line.split(': ')[1].split()[0])
        written = int(line.split('read, ')[1].split()[0])
        dropped = sum(
            int(p.split()[0]) for p in line.split('dropped: ')[1].split(', ') if p != 'none'
        )
        assert read == written + dropped
    with pytest.raises(DeskError, match='already exists'):
        convert_folder(tmp_path / 'rec' / 'dvrk', tmp_path / 'bags')


def test_the_sample_bag_is_what_its_readme_command_writes(tmp_path):
    assert sum(f.stat().st_size for f in SAMPLE_BAG.iterdir()) < 2e6
    generate_main(
        [
            '--out',
            str(tmp_path / 'rec'),
            '--robots',
            'yumi',
            '--subjects',
            '1',
            '--trials',
            '1',
            '--seed',
            '100',
        ]
    )
    convert_folder(tmp_path / 'rec' / 'yumi', tmp_path / 'bags')
    fresh, shipped = read_bag(tmp_path / 'bags' / 'yumi_S1_T1'), read_bag(SAMPLE_BAG)
    # the same messages; their values to the last few bits (another numpy rounds its sines
    # differently)
    assert [(m.topic, m.log_ns, m.stamp) for m in fresh.messages] == [
        (m.topic, m.log_ns, m.stamp) for m in shipped.messages
    ]
    np.testing.assert_allclose(
        [v for m in fresh.messages for v in m.values],
        [v for m in shipped.messages for v in m.values],
        rtol=1e-12,
        atol=1e-15,
    )
    assert fresh.segments == shipped.segments
    assert json.loads(json.dumps(shipped.metadata))['robot'] == 'yumi'
    assert any(
        'SYNTHETIC' in line
        for line in (SAMPLE_BAG.parent / 'README.md').read_text().upper().splitlines()
    )
