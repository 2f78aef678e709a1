# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``annotate check`` and ``annotate shift`` on real bags of real YuMi trials."""

from dataclasses import replace
import hashlib
import json

import pytest

from desk_ros.annotate import main as annotate
from desk_ros.core.alignment import check_offsets
from desk_ros.io.annotation_csv import read_annotations
from desk_ros.io.bag import read_bag, write_bag
from desk_ros.io.recordings import input_span, read_recording
from desk_ros.io.sources import input_mapping


@pytest.fixture(scope='module')
def yumi_bags(yumi, tmp_path_factory):
    """Bags of two real operators' first two trials each, in operator folders."""
    folder = tmp_path_factory.mktemp('bags')
    chosen = [t for t in yumi.trials if t.subject in ('S3', 'S6') and t.trial in ('T1', 'T2')]
    for trial in chosen:
        write_bag(trial, folder / trial.subject / f'{trial.subject}_{trial.trial}')
    return folder, chosen


def digest(folder):
    return hashlib.sha256(
        b''.join(p.read_bytes() for p in sorted(folder.rglob('*')) if p.is_file())
    ).hexdigest()


def test_check_on_bags_finds_the_offsets_it_finds_on_the_desk_files(yumi_bags, tmp_path, capsys):
    folder, trials = yumi_bags
    assert annotate(['check', str(folder), '--out', str(tmp_path / 'check')]) == 0
    printed = capsys.readouterr()
    assert f'{folder}: 4 trials, 4 annotated' in printed.err
    expected = check_offsets(trials)
    for found in expected.trials:
        name = found.name.replace('yumi/', 'desk/')  # bags are read on the node's own topics
        row = f'| {name} | {found.offset:+.2f} | {found.spread:.2f} | {found.boundaries} |'
        assert row in printed.out
    table = (tmp_path / 'check' / 'offsets.csv').read_text(encoding='utf-8').splitlines()
    assert table[0] == 'level,name,subject,offset_s,mad_s,boundaries,missed'
    assert [line.split(',')[:2] for line in table[-2:]] == [['operator', 'S3'], ['operator', 'S6']]
    assert (tmp_path / 'check' / 'offsets_S6.png').stat().st_size > 5000


def test_shift_writes_a_copy_moved_by_the_estimate_and_records_it(yumi_bags, tmp_path, capsys):
    folder, trials = yumi_bags
    bag = folder / 'S6' / 'S6_T2'
    before = digest(bag)
    assert annotate(['shift', str(bag), str(tmp_path / 'aligned')]) == 0
    assert 'segments shifted by -1.' in capsys.readouterr().out
    assert digest(bag) == before  # the original is untouched
    mapping = input_mapping()
    original, copy = read_bag(bag, mapping), read_bag(tmp_path / 'aligned', mapping)
    record = copy.metadata['annotations_shifted']
    assert record['from'] == str(bag) and record['by_s'] < -1.0
    assert copy.metadata['subject'] == 'S6'  # the trial's own metadata is kept beside it
    first, last = input_span(original, bag)
    for old, new in zip(original.annotations, copy.annotations, strict=True):
        expected = max(first, min(last, old.segment.end + record['by_s']))
        assert new.segment.end == pytest.approx(expected, abs=1e-6)  # epoch seconds
    again = read_recording(tmp_path / 'aligned', mapping, subject='S6', trial='T2')
    (now,) = check_offsets([again]).trials
    assert abs(now.offset) < 0.05  # it now sits on its gripper


def test_shift_by_a_given_offset_writes_a_csv_saying_so(yumi_bags, tmp_path):
    folder, _ = yumi_bags
    bag = folder / 'S3' / 'S3_T1'
    out = tmp_path / 'S3_T1.csv'
    assert annotate(['shift', str(bag), str(out), '--by', '-0.5']) == 0
    lines = out.read_text(encoding='utf-8').splitlines()
    assert lines[0].startswith(f'# {bag}: ') and 'by -0.500 s, as given' in lines[0]
    contents = read_bag(bag, input_mapping())
    rows = read_annotations(out, recording=input_span(contents, bag))
    assert [r.segment.surgeme for r in rows] == [r.segment.surgeme for r in contents.annotations]
    start = contents.annotations[3].segment.start
    assert rows[3].segment.start == pytest.approx(start - 0.5, abs=1e-6)  # epoch seconds


def test_shift_refuses_an_existing_target_a_bag_without_annotations_and_no_number(
    yumi, yumi_bags, tmp_path, capsys
):
    folder, _ = yumi_bags
    bag = folder / 'S3' / 'S3_T1'
    taken = tmp_path / 'taken.csv'
    taken.write_text('kept\n', encoding='utf-8')
    assert annotate(['shift', str(bag), str(taken)]) == 2
    assert 'taken.csv: already exists' in capsys.readouterr().err
    assert taken.read_text(encoding='utf-8') == 'kept\n'
    assert annotate(['shift', str(bag), str(tmp_path / 'x.csv'), '--by', 'nan']) == 2
    assert 'finite number of seconds' in capsys.readouterr().err
    bare = tmp_path / 'bare'
    unannotated = next(t for t in yumi.trials if t.subject == 'S2')
    write_bag(replace(unannotated, segments=[]), bare)
    assert annotate(['shift', str(bare), str(tmp_path / 'y.csv')]) == 2
    assert f'{bare}: no annotations' in capsys.readouterr().err
    assert not (tmp_path / 'x.csv').exists() and not (tmp_path / 'y.csv').exists()


def test_the_shift_record_is_json_a_replay_can_read(yumi_bags, tmp_path):
    folder, _ = yumi_bags
    out = tmp_path / 'moved'
    assert annotate(['shift', str(folder / 'S3' / 'S3_T2'), str(out), '--by', '0.25']) == 0
    record = read_bag(out, input_mapping()).metadata['annotations_shifted']
    assert json.loads(json.dumps(record)) == record
    assert record['by_s'] == 0.25 and record['given'] is True
