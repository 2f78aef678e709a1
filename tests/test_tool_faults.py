# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The offline tools under bad input: a message naming the file and what is wrong, no traceback.

An exit code says whether everything, part or nothing was done, and nothing good is lost.
"""

import json
from pathlib import Path
import shutil
import time

from conftest import SAMPLE_BAG
import pytest

from desk_ros.convert import main as convert_main
from desk_ros.evaluate import main as evaluate_main
from desk_ros.generate import main as generate_main
from desk_ros.pipeline import main as pipeline_main
from desk_ros.train import main as train_main

SAMPLE_TRIAL = 'S2_T1'


@pytest.fixture
def folder(desk_root, tmp_path):
    """Two real YuMi trials of subject S2, copied so that a test may break them."""
    out = tmp_path / 'yumi' / 'S2'
    out.mkdir(parents=True)
    for path in (desk_root / 'yumi' / 'S2').glob('S2_T[12]_*'):
        shutil.copy(path, out / path.name)
    return out


def test_convert_with_one_arm_file_missing_skips_that_trial_by_name_and_exits_1(
    folder, tmp_path, capsys
):
    (folder / 'S2_T2_yumi_right.txt').unlink()
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 1
    err = capsys.readouterr().err
    assert 'S2_T2: no kinematics' in err and '1 trials skipped' in err and 'Traceback' not in err
    assert (tmp_path / 'bags' / 'yumi_S2_T1').is_dir()


def test_convert_that_writes_nothing_exits_2(folder, tmp_path, capsys):
    for path in folder.glob('*_yumi_right.txt'):
        path.unlink()
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 2
    assert 'no bag written' in capsys.readouterr().err


def test_a_zero_rotation_matrix_skips_its_trial_with_file_and_line(folder, tmp_path, capsys):
    path = folder / 'S2_T1_yumi_left.txt'
    lines = path.read_text().splitlines()
    fields = lines[9].split(',')
    fields[-9:-1] = ['0'] * 8  # the 3x3 rotation of line 10 (its first entry
    fields[-10] = fields[-10].rpartition('-')[0] + '-0.0'  # is glued to z in these files)
    lines[9] = ','.join(fields)
    path.write_text('\n'.join(lines) + '\n')
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 1
    err = capsys.readouterr().err
    assert f'{path}:10: not a rotation matrix (determinant 0' in err and 'Traceback' not in err
    assert not (tmp_path / 'bags' / 'yumi_S2_T1').exists()
    assert (tmp_path / 'bags' / 'yumi_S2_T2').is_dir()


def test_evaluate_scores_every_good_bag_and_names_each_bad_one(folder, tmp_path, capsys):
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 0
    good = tmp_path / 'bags' / 'yumi_S2_T1'
    truncated, no_metadata = tmp_path / 'bags' / 'truncated', tmp_path / 'bags' / 'no_metadata'
    shutil.copytree(good, truncated)
    shutil.copytree(good, no_metadata)
    mcap = next(truncated.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: len(mcap.read_bytes()) // 2])
    (no_metadata / 'metadata.yaml').write_text('rosbag2_bagfile_information: [broken\n')
    out = tmp_path / 'report'
    assert (
        evaluate_main(
            [str(good), str(truncated), str(no_metadata), '--mode', 'offline', '--out', str(out)]
        )
        == 1
    )
    err = capsys.readouterr().err
    assert (
        'Traceback' not in err
        and f'{truncated}: cannot read the bag' in err
        and f'{no_metadata}:' in err
    )
    report = (out / 'evaluation.md').read_text()
    assert '| yumi_S2_T1 offline' in report and '## Bags not evaluated (2)' in report


def test_evaluate_side_by_side_scores_each_bag_as_in_turn_and_names_the_bad_one(
    folder, tmp_path, capsys
):
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 0
    good = tmp_path / 'bags' / 'yumi_S2_T1'
    truncated = tmp_path / 'bags' / 'truncated'
    shutil.copytree(good, truncated)
    mcap = next(truncated.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: len(mcap.read_bytes()) // 2])
    bags = [str(p) for p in (good, truncated, tmp_path / 'bags' / 'yumi_S2_T2')]
    reports = {}
    for jobs in ('1', '2'):
        out = tmp_path / f'jobs_{jobs}'
        assert evaluate_main([*bags, '--mode', 'offline', '--jobs', jobs, '--out', str(out)]) == 1
        assert f'{truncated}: cannot read the bag' in capsys.readouterr().err
        evaluated = json.loads((out / 'evaluation.json').read_text())
        for bag in evaluated:
            bag.pop('offline_real_time_factor', None)  # how fast this machine ran it, not a score
        reports[jobs] = evaluated
    assert reports['1'] == reports['2']
    # the good bags in the order given, then the one not evaluated, named with its reason
    assert [Path(b['bag']).name for b in reports['2']] == ['yumi_S2_T1', 'yumi_S2_T2', 'truncated']
    with pytest.raises(SystemExit) as refused:
        evaluate_main([*bags, '--mode', 'both', '--jobs', '2'])
    assert refused.value.code == 2
    assert '--jobs evaluates bags side by side offline only' in capsys.readouterr().err


def test_train_on_one_subject_says_what_needs_more_subjects_and_still_writes_a_model(
    folder, tmp_path, capsys
):
    model = tmp_path / 'one.json'
    assert (
        train_main(
            [
                '--data',
                str(folder.parent),
                '--out',
                str(tmp_path / 'report'),
                '--classifiers',
                'extra_trees',
                '--protocols',
                'sequence',
                'online',
                'nested',
                '--folds',
                'subject',
                '--model',
                str(model),
            ]
        )
        == 0
    )
    err = capsys.readouterr().err
    assert 'online needs two subjects (leave-one-subject-out)' in err
    assert 'nested needs three subjects' in err
    assert model.is_file()


def test_train_on_one_operator_holds_out_each_trial_in_turn_and_says_it_flatters(
    folder, tmp_path, capsys
):
    argv = ['--data', str(folder.parent), '--out', str(tmp_path), '--protocols', 'online']
    assert train_main([*argv, '--classifiers', 'extra_trees']) == 0
    err = capsys.readouterr().err
    assert 'folds: one operator (S2), so each fold holds one trial out' in err
    assert 'which flatters a new operator' in err
    report = (tmp_path / 'report.md').read_text()
    assert '- a new trial of the same operator (online leave-one-subject-out' in report
    assert 'S2_T1' in report and 'S2_T2' in report  # the folds, by trial


def test_a_truncated_file_skips_its_trial_naming_file_and_line_and_converts_the_rest(
    folder, tmp_path, capsys
):
    right = folder / 'S2_T2_yumi_right.txt'
    lines = right.read_text().splitlines()
    right.write_text('\n'.join(lines[:40] + [lines[40][:25]]) + '\n')  # cut inside a line
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 1
    err = capsys.readouterr().err
    assert f'{right}:41:' in err and '1 trials skipped' in err and 'Traceback' not in err
    assert (tmp_path / 'bags' / 'yumi_S2_T1').is_dir()


def test_a_byte_order_mark_is_read_as_text_like_a_crlf_file(folder, tmp_path, capsys):
    left = folder / 'S2_T1_yumi_left.txt'
    left.write_bytes(b'\xef\xbb\xbf' + left.read_bytes())
    assert convert_main([str(folder.parent), str(tmp_path / 'bags')]) == 0


OUTPUTS = {
    'convert': lambda folder, taken: convert_main([str(folder.parent), str(taken)]),
    'evaluate': lambda _, taken: evaluate_main(
        [str(SAMPLE_BAG), '--mode', 'offline', '--out', str(taken)]
    ),
    'train --out': lambda _, taken: train_main(['--out', str(taken), '--protocols', 'online']),
    'train --model': lambda _, taken: train_main(
        ['--out', str(taken.parent / 'report'), '--model', str(taken / 'm.json')]
    ),
    'generate': lambda _, taken: generate_main(['--out', str(taken)]),
    'pipeline': lambda _, taken: pipeline_main(['--out', str(taken)]),
}


@pytest.mark.parametrize('tool', sorted(OUTPUTS))
def test_an_output_folder_that_is_a_file_is_refused_before_any_work(
    folder, tmp_path, capsys, tool
):
    taken = tmp_path / 'taken'
    taken.write_text('a file')
    before = sorted(tmp_path.iterdir())
    started = time.monotonic()
    code = OUTPUTS[tool](folder, taken)
    err = capsys.readouterr().err
    assert code == 2 and f'{taken}: is a file' in err and 'Traceback' not in err
    assert time.monotonic() - started < 5, 'refused before the work, not after it'
    assert sorted(tmp_path.iterdir()) == before  # nothing written beside it
