# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The readers load every real DESK file, count what they repair and name what is broken."""

import shutil

import numpy as np
import pytest

from desk_ros.core.vocabulary import DESK_SURGEMES
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.readers import FORMATS, load_folder, read_trial
from desk_ros.io.readers.yumi import split_glued

pytestmark = pytest.mark.runtime


def test_yumi_folder_has_29_trials_with_kinematics_and_652_segments(yumi):
    assert yumi.robot == 'yumi'
    assert len(yumi.trials) == 29
    assert sum(len(t.segments) for t in yumi.trials) == 652
    assert {t.subject for t in yumi.trials} == {'S2', 'S3', 'S4', 'S5', 'S6'}


def test_missing_kinematics_of_s2_t6_is_reported_not_fatal(yumi):
    assert yumi.report.counts['trials_missing_kinematics'] == 1
    assert any(note.startswith('S2_T6') for note in yumi.report.notes)
    assert 'S2_T6' not in {f'{t.subject}_{t.trial}' for t in yumi.trials}


def test_yumi_quirks_are_counted(yumi):
    counts = yumi.report.counts
    assert counts['glued_fields_split'] == 106885  # every row of every arm file
    assert counts['outcome_typos_repaired'] == 1  # S2_T1 line 9: 'Ture'
    assert counts['overlapping_segments'] == 1  # S2_T1 line 24 starts inside line 23
    assert counts['segments_trimmed'] == 4  # 3 overlaps in S2_T1, 1 before S6_T5's kinematics
    assert counts['trailing_whitespace'] == 652  # every annotation line
    assert counts['repeated_timestamp_rows_dropped'] == 50
    assert counts['failed_attempts_retried'] > 20


def test_gaps_in_the_yumi_kinematics_are_counted_not_filled(yumi):
    """The 10 Hz YuMi logs lack samples in places (up to 4 s at once); the reader says how many."""
    counts = yumi.report.counts
    assert counts['sampling_gaps'] == 818
    assert counts['samples_missing_in_gaps'] == 1182  # about 1 % of the 106,835 rows kept
    # steps longer than the node's default staleness limit (0.5 s): the logger paused, as the
    # node would say live (silences, not samples missing; before they were counted both ways:
    # 1,756 gaps, 7,912 missing)
    assert counts['recording_silences'] == 955
    kept = sum(len(t.arms[arm].time) for t in yumi.trials for arm in ('left', 'right'))
    assert kept == counts['rows_read'] - counts['repeated_timestamp_rows_dropped']


def test_glued_fields_split_into_position_and_rotation():
    fields = (
        '1.0,a,b,c,d,e,f,g,0.41738003,0.05166,0.09922001-0.976183,'
        '0.1,0.2,0.3,0.4,0.5,0.6,0.7,0.8,False'
    )
    split = split_glued(fields.split(','), 'f.txt', 1)
    assert split[10:12] == ['0.09922001', '-0.976183']
    assert len(split) == 21


def test_first_yumi_trial_matches_its_file(yumi, desk_root):
    trial = yumi.trials[0]
    assert (trial.subject, trial.trial) == ('S2', 'T1')
    first = (desk_root / 'yumi/S2/S2_T1_yumi_left.txt').read_text().splitlines()[0].split(',')
    assert trial.arms['left'].time[0] == pytest.approx(float(first[0]), abs=1e-6)  # epoch s
    assert trial.arms['left'].frame[0, :3] == pytest.approx([0.41738003, 0.05166, 0.09922001])
    assert trial.arms['left'].frame[0, 6] == 1.0  # 'False' = not gripping = open
    seg = trial.segments[8]
    assert (seg.surgeme, seg.passed, seg.line) == ('S6', True, 9)
    ts = np.loadtxt(desk_root / 'yumi/S2/S2_T1_color_ts.txt')
    assert (seg.start, seg.end) == (ts[1035], ts[1063])  # frames 1036..1064, 1-based


def test_every_surgeme_is_annotated_with_outcomes(yumi):
    segments = [s for t in yumi.trials for s in t.segments]
    assert {s.surgeme for s in segments} == set(DESK_SURGEMES)
    assert sum(not s.passed for s in segments) == 38
    assert all(s.end >= s.start for s in segments)


def test_taurus_trials_load_at_about_250_hz(taurus):
    assert [f'{t.subject}_{t.trial}' for t in taurus.trials] == [
        'S4_T1',
        'S7_T1',
        'S7_T3',
        'S7_T4',
        'S7_T6',
    ]
    for trial in taurus.trials:
        rate = 1 / np.median(np.diff(trial.arms['left'].time))
        assert 240 < rate < 260, trial.name


def _copy_trial(desk_root, tmp_path):
    folder = tmp_path / 'S2'
    folder.mkdir()
    for path in (desk_root / 'yumi/S2').glob('S2_T1_*'):
        shutil.copy(path, folder / path.name)
        (folder / path.name).chmod(0o644)
    return folder


@pytest.mark.parametrize(
    'line, problem',
    [
        ('1544742118.29,-74.55,oops\n', 'expected 21 fields'),
        (
            '1544742118.29,-74.55,-116.51,30.45,84.05,68.46,1.99,50.71,0.4,0.05,0.09,-0.97,0.1,0.1,-0.1,0.4,'
            '-0.8,-0.1,-0.8,-0.4,Maybe\n',
            'gripper must be True or False',
        ),
        (
            '1544742118.29,-74.55,-116.51,30.45,84.05,68.46,1.99,50.71,0.4,x,0.09,-0.97,0.1,0.1,-0.1,0.4,'
            '-0.8,-0.1,-0.8,-0.4,False\n',
            'field 10 is not a number',
        ),
    ],
)
def test_broken_kinematics_line_names_file_and_line(desk_root, tmp_path, line, problem):
    folder = _copy_trial(desk_root, tmp_path)
    path = folder / 'S2_T1_yumi_right.txt'
    lines = path.read_text().splitlines(keepends=True)
    lines.insert(99, line)
    path.write_text(''.join(lines))
    with pytest.raises(DeskFormatError) as error:
        read_trial(FORMATS['yumi'], folder, subject='S2', trial='T1')
    assert f'S2_T1_yumi_right.txt:100: {problem}' in str(error.value)


def test_annotation_outside_the_video_names_the_line(desk_root, tmp_path):
    folder = _copy_trial(desk_root, tmp_path)
    path = folder / 'S2_T1_color_annot.txt'
    path.write_text(path.read_text() + '3690 99999 S7 True\n')
    with pytest.raises(
        DeskFormatError, match=r'S2_T1_color_annot.txt:33: frames 3690..99999 outside'
    ):
        read_trial(FORMATS['yumi'], folder, subject='S2', trial='T1')


def test_unknown_surgeme_is_an_error(desk_root, tmp_path):
    folder = _copy_trial(desk_root, tmp_path)
    path = folder / 'S2_T1_color_annot.txt'
    path.write_text('10 20 S9 True\n' + path.read_text())
    with pytest.raises(DeskFormatError, match=r':1: unknown surgeme .S9.'):
        read_trial(FORMATS['yumi'], folder, subject='S2', trial='T1')


def test_a_folder_without_desk_files_is_refused(tmp_path):
    with pytest.raises(DeskFormatError, match='no DESK arm files'):
        load_folder(tmp_path)
