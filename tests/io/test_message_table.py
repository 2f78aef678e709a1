# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The real Taurus II trials take their labels from the authors' message table, as its README says.

What the table cannot say (the first surgeme's start, rows of trials without kinematics, a last
surgeme that names the next video) is reported; a table that is not the authors', or a frame
beyond the video, is refused naming the table's line, never with a traceback.
"""

import shutil

import numpy as np
import pytest

from desk_ros.convert import main as convert_main
from desk_ros.io.bag import read_bag
from desk_ros.io.errors import DeskFormatError
from desk_ros.io.readers import load_folder
from desk_ros.io.readers.message_table import MESSAGE_TABLE, read_message_table
from desk_ros.io.recordings import load_recordings
from desk_ros.io.sources import input_mapping

pytestmark = pytest.mark.runtime

LABELLED = ('S7_T1', 'S7_T3', 'S7_T4', 'S7_T6')


def _by_name(load):
    return {f'{t.subject}_{t.trial}': t for t in load.trials}


def test_four_taurus_trials_are_labelled_by_the_table_and_s4_t1_is_not(taurus):
    trials = _by_name(taurus)
    assert sorted(trials) == ['S4_T1', *LABELLED]
    assert trials['S4_T1'].segments == []
    assert taurus.report.counts['trials_without_annotations'] == 1
    for name in LABELLED:
        trial = trials[name]
        # 21 rows a trial: the first ends an S1 whose start the table lacks
        assert len(trial.segments) == 20, name
        assert [s.surgeme for s in trial.segments_in_order[:6]] == [
            'S2',
            'S3',
            'S4',
            'S5',
            'S6',
            'S7',
        ]
        assert not trial.outcomes_given and 'message table' in trial.derived_labels
    assert taurus.report.counts['segments_without_outcome'] == 80


def test_a_row_ends_its_surgeme_where_the_next_one_starts(taurus, desk_root):
    trial = _by_name(taurus)['S7_T1']
    ts = np.loadtxt(desk_root / 'taurus/S7/S7_T1_color_ts.txt')
    first, second = trial.segments_in_order[:2]
    # table lines 44-46: S1 ends at frame 382, S2 at 599, S3 at 783 (1-based into color_ts)
    assert (first.surgeme, first.start, first.end, first.line) == ('S2', ts[381], ts[598], 45)
    assert (second.surgeme, second.start, second.end) == ('S3', ts[598], ts[782])


def test_what_the_table_cannot_label_is_reported_naming_its_lines(taurus):
    counts, notes = taurus.report.counts, '\n'.join(taurus.report.notes)
    assert counts['first_surgemes_unlabelled'] == 4
    assert f'{MESSAGE_TABLE}:44: S7_T1: S1 ends at colour frame 382' in notes
    # S7_T1, S7_T3 and S7_T4 end with an S7 row that names the next video's frame
    assert counts['segments_ending_with_recording'] == 3
    assert "S7_T1: its last S7 names S7_T2's colour frame 209" in notes
    assert counts['table_trials_without_kinematics'] == 4
    for rows in ('2-22: S6_T5', '23-43: S6_T6', '65-85: S7_T2', '128-148: S7_T5'):
        assert f'{MESSAGE_TABLE}:{rows} has no kinematics here; its 21 rows are not used' in notes


def test_a_last_surgeme_naming_the_next_video_ends_with_its_own_recording(taurus):
    trial = _by_name(taurus)['S7_T1']
    last = trial.segments_in_order[-1]
    assert last.surgeme == 'S7' and last.end == pytest.approx(trial.end, abs=0.01)


def _copy_taurus(desk_root, tmp_path, edit=None):
    folder = tmp_path / 'taurus'
    (folder / 'S7').mkdir(parents=True)
    for path in (desk_root / 'taurus/S7').glob('S7_T3_*'):
        shutil.copy(path, folder / 'S7' / path.name)
    text = (desk_root / 'taurus' / MESSAGE_TABLE).read_text()
    (folder / MESSAGE_TABLE).write_text(edit(text) if edit else text)
    return folder


def test_a_frame_beyond_the_video_skips_the_trial_naming_the_table_line(desk_root, tmp_path):
    folder = _copy_taurus(
        desk_root,
        tmp_path,
        lambda t: t.replace('S7_T3_color_frame889.jpg', 'S7_T3_color_frame9889.jpg'),
    )
    load = load_folder(folder)
    assert load.trials == []
    assert load.skipped == [
        f'S7_T3: {folder / MESSAGE_TABLE}:90: S7_T3: colour frame 9889 is beyond its video '
        '(frames 1..2908 in its color_ts)'
    ]


def test_a_table_without_the_authors_columns_is_refused_by_convert(desk_root, tmp_path, capsys):
    folder = _copy_taurus(
        desk_root, tmp_path, lambda t: t.replace('end_surgeme_frame_id', 'frame', 1)
    )
    assert convert_main([str(folder), str(tmp_path / 'bags')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"convert: {folder / MESSAGE_TABLE}:1: not the DESK authors' message table: no column "
        'end_surgeme_frame_id (found: serial, frame, start_new_video, start_new_pegtransfer, '
        'ground_truth, prediction, mispredict_in_trial, pass_type, pegs_initial_configuration, '
        'tilt, target_pole, side_of_pole)'
    ]
    assert not (tmp_path / 'bags').exists()


@pytest.mark.parametrize(
    'edit, problem',
    [
        (
            lambda t: t.replace('S7_T3_color_frame889.jpg', 'S7_T3_frame889.png'),
            '90: end_surgeme_frame_id',
        ),
        (
            lambda t: t.replace(
                'S7_T3_color_frame889.jpg,0,0,4', 'S7_T3_color_frame889.jpg,0,0,9'
            ),
            "90: ground_truth '9'",
        ),
    ],
)
def test_a_broken_table_row_is_refused_naming_its_line(desk_root, tmp_path, edit, problem):
    folder = _copy_taurus(desk_root, tmp_path, edit)
    with pytest.raises(DeskFormatError, match=problem):
        read_message_table(folder / MESSAGE_TABLE)


def test_convert_writes_the_derived_labels_into_each_taurus_bag(desk_root, tmp_path, capsys):
    folder = _copy_taurus(desk_root, tmp_path)
    assert (
        convert_main(
            [str(folder), str(tmp_path / 'bags'), '--message-table', str(folder / MESSAGE_TABLE)]
        )
        == 0
    )
    bag = tmp_path / 'bags' / 'taurus_S7_T3'
    contents = read_bag(bag, input_mapping())
    assert len(contents.annotations) == 20
    assert not any(a.outcome_given for a in contents.annotations)
    assert 'message table' in contents.metadata['derived_labels']
    read = load_recordings(tmp_path / 'bags', mapping=input_mapping()).trials[0]
    original = load_folder(folder).trials[0]
    assert [(s.surgeme, s.start, s.end) for s in read.segments] == [
        (s.surgeme, s.start, s.end) for s in original.segments
    ]
    assert not read.outcomes_given and read.derived_labels == original.derived_labels
