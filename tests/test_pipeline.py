# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The main job end to end, on small synthetic recordings."""

from desk_ros.generate import main as generate_main
from desk_ros.pipeline import main as pipeline_main


def test_pipeline_goes_from_recordings_to_a_live_replay_summary(tmp_path):
    generate_main(
        [
            '--out',
            str(tmp_path / 'rec'),
            '--robots',
            'yumi',
            '--subjects',
            '3',
            '--trials',
            '1',
            '--seed',
            '5',
        ]
    )
    assert (
        pipeline_main(
            [
                '--data',
                str(tmp_path / 'rec' / 'yumi'),
                '--out',
                str(tmp_path / 'out'),
                '--speed',
                '4',
                '--replay-trials',
                '1',
                '--train-args',
                '--protocols online --classifiers extra_trees',
            ]
        )
        == 0
    )
    summary = (tmp_path / 'out' / 'SUMMARY.md').read_text()
    assert 'SYNTHETIC data' in summary and 'subject S3 held out' in summary
    assert 'yumi_S3_T1 live' in summary and 'node exit code 0' in summary
    events = summary.split('## Segment events')[1]
    assert (
        '| yumi_S3_T1 live |' in events and 'segment events published identically live' in events
    )
    assert len(list((tmp_path / 'out' / 'bags').iterdir())) == 3
    assert (tmp_path / 'out' / 'evaluation' / 'confusion_live.png').is_file()
    assert (tmp_path / 'out' / 'evaluation' / 'timeline_yumi_S3_T1.png').is_file()
    assert '![timeline of yumi_S3_T1](evaluation/timeline_yumi_S3_T1.png)' in summary
