# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A run's parallel work on a real Dask cluster gives what loky gives, byte for byte.

The cluster is ``distributed.LocalCluster`` with two worker processes; ``train`` reaches it as
a lab reaches its own scheduler, through ``DASK_SCHEDULER_ADDRESS`` (docs/cluster.md).
"""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

from ament_index_python.packages import get_package_prefix
from conftest import TEAM_RUN
import pytest

try:
    from distributed import Client, LocalCluster
except ImportError:  # a workspace of one's own, without the cluster backend's packages
    if TEAM_RUN:
        raise
    pytest.skip(
        "Dask's distributed is not installed (requirements.txt pins it)", allow_module_level=True
    )

from desk_ros.errors import DeskError
from desk_ros.io import synthetic
from desk_ros.io.engine import prepare_backend

# a small nested study: three operators, the nested grid's extra trees, every 8th frame; the
# sequence-wise nested, decoding, confirmed and segment studies and the written model beside it
RUN = [
    '--protocols', 'online', 'sequence-nested', 'decoding', 'nested', 'confirmed', 'segments',
    '--classifiers', 'extra_trees',
    '--nested-families', 'extra_trees',
    '--confirmed-lags', '1',
    '--stride', '8',
    '--jobs', '2',
]  # fmt: skip


def _train(data: Path, out: Path, backend: str, **env: str) -> None:
    train = Path(get_package_prefix('desk_ros')) / 'lib' / 'desk_ros' / 'train'
    command = [str(train), '--data', str(data), '--out', str(out), '--model', str(out / 'm.json')]
    done = subprocess.run(
        [*command, *RUN, '--backend', backend],
        env=dict(os.environ, **env),
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.fixture(scope='module')
def data(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp('recordings')
    synthetic.generate(folder, 'yumi', subjects=3, trials=1, seed=3)
    return folder


def test_a_nested_study_on_a_cluster_of_two_worker_processes_gives_lokys_results(data, tmp_path):
    _train(data, tmp_path / 'loky', 'loky')
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        _train(data, tmp_path / 'dask', 'dask', DASK_SCHEDULER_ADDRESS=cluster.scheduler_address)
        executed = client.run(lambda dask_worker: dask_worker.state.executed_count)
        prefixes = set(cluster.scheduler.task_prefixes)
    assert len(executed) == 2 and all(count > 0 for count in executed.values())
    # the online folds, the sequence-wise nested fits, the decoding study's folds, the nested
    # grid's fits and decodings, the confirmed and the segment studies': on the workers
    jobs = ('_held_out_subject', '_predictions_without', '_held_out_scores', 'fit_predict')
    for job in (*jobs, '_score_side', 'score_side', '_outer_subject'):
        assert any(f'batch_of_{job}_' in p for p in prefixes), (job, prefixes)
    # each job grows its trees itself: none are sent to the cluster as tasks of their own
    assert not any('_parallel_build_trees' in p for p in prefixes), prefixes
    for name in ('results.csv', 'm.onnx.gz', 'm.lagged.onnx.gz'):
        loky, dask = tmp_path / 'loky' / name, tmp_path / 'dask' / name
        assert loky.is_file() == dask.is_file() and (
            not loky.is_file() or loky.read_bytes() == dask.read_bytes()
        ), name
    for title in STUDIES_IN_THE_REPORT:
        assert _section(tmp_path / 'loky', title) == _section(tmp_path / 'dask', title), title


# the report's sections of the studies whose figures results.csv does not hold
STUDIES_IN_THE_REPORT = (
    'Sequence-wise nested selection',
    'Online recognition on unseen operators',
    'Segment events and their outcome',
)


def _section(out: Path, title: str) -> list[str]:
    """Return the lines of the report's section ``title``, without its wall-clock line."""
    (section,) = [s for s in (out / 'report.md').read_text().split('\n## ') if s.startswith(title)]
    return [line for line in section.splitlines() if 'nested run:' not in line]


def test_a_dask_backend_without_dasks_distributed_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, 'distributed', None)  # as if not installed
    with pytest.raises(DeskError, match=r"--backend dask needs Dask's distributed package"):
        prepare_backend('dask')
