# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures: the real DESK files beside the project, loaded once."""

import os
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]  # the project


def _import_the_installed_package() -> None:
    """Make ``import desk_ros`` find the installed package, not the sources beside the tests.

    ``colcon test`` runs ``python -m pytest`` in the package's source folder, which puts that
    folder first on ``sys.path``; its ``desk_ros/`` holds no built extension (colcon builds
    them into the install), so the package under test is the one on ``PYTHONPATH``. A source
    checkout built in place (``setup.py build_ext --inplace``) is tested as it is.
    """
    if not any(ROOT.glob('desk_ros/core/_windows*.so')):
        sys.path[:] = [p for p in sys.path if Path(p or '.').resolve() != ROOT]


_import_the_installed_package()

from domains import DEFAULT_DOMAIN  # noqa: E402
import leftovers  # noqa: E402
import pytest  # noqa: E402

from desk_ros.io.readers import load_folder  # noqa: E402

SAMPLE_BAG = ROOT / 'bags' / 'synthetic_yumi_S1_T1'
SHARED_DESK = Path(os.environ.get('DESK_ROS_DATA', ROOT.parent / 'shared' / 'desk'))
# make test and CI set DESK_ROS_TEAM_RUN=1: there the real files must be present (a test that needs
# them fails without them) and the installed package is the one under test; elsewhere (colcon test
# in a workspace of one's own) tests that need the files are skipped, saying why
TEAM_RUN = os.environ.get('DESK_ROS_TEAM_RUN') == '1'
RUNTIME_MARK = 'pytestmark = pytest.mark.runtime'
# what the tests start (nodes, replays, ros2 commands) talks on a domain of this test process's
# own unless it names one: never on the machine's default domain, never on another worker's
os.environ['ROS_DOMAIN_ID'] = str(DEFAULT_DOMAIN)
SUBREAPER = leftovers.become_subreaper()


@pytest.fixture(autouse=True)
def no_process_outlives_its_test():
    """Fail a test that leaves a process of its own running (stopped here, after a grace)."""
    leftovers.become_subreaper()  # again: a test may have turned it off
    yield
    left = leftovers.stop_leftovers()
    if left:
        pytest.fail(f'the test left {len(left)} process(es) running (killed): ' + '; '.join(left))


def pytest_ignore_collect(collection_path, config):
    """Under ``-m runtime`` (the Ubuntu 24.04 leg), leave out modules not marked runtime.

    They are not imported: they need the training side (scikit-learn, skl2onnx, matplotlib).
    """
    if (
        config.getoption('markexpr') == 'runtime'
        and collection_path.suffix == '.py'
        and collection_path.name.startswith('test_')
    ):
        return RUNTIME_MARK not in collection_path.read_text(encoding='utf-8')
    return None


# the modules that take longest, longest first (main leg, 2026-12-25): make test runs each module
# whole in one of two processes (--dist loadfile, in collection order: --no-loadscope-reorder,
# which would order them by their number of tests and leave these for last); one of them started
# at the end keeps a process busy for minutes after the other ran out of work
LONGEST_FIRST = (
    'ros/test_live.py',
    'test_tutorial.py',
    'io/test_recordings.py',
    'study/test_training.py',
    'ros/test_arrival_order.py',
    'study/test_alignment_study.py',
    'ros/test_launch.py',
    'ros/test_taurus.py',
    'test_legs.py',
    'test_workspace.py',
    'ros/test_faults.py',
    'ros/test_outage.py',
)


def pytest_collection_modifyitems(config, items):
    """Run the modules of :data:`LONGEST_FIRST` first, in its order; the rest as collected."""
    tests = Path(__file__).parent
    gone = [name for name in LONGEST_FIRST if not (tests / name).is_file()]
    if gone:
        raise pytest.UsageError(f'tests/conftest.py LONGEST_FIRST: no such file {", ".join(gone)}')
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.relative_to(tests).as_posix(), len(rank)))


@pytest.fixture(scope='session')
def desk_root() -> Path:
    if not SHARED_DESK.is_dir():
        reason = (
            f'the real DESK files are not at {SHARED_DESK} (set DESK_ROS_DATA to the folder that '
            'holds yumi/ and taurus/)'
        )
        if TEAM_RUN:
            pytest.fail(reason + '; DESK_ROS_TEAM_RUN=1 requires them')
        pytest.skip(reason)
    return SHARED_DESK


@pytest.fixture(scope='session')
def yumi(desk_root):
    return load_folder(desk_root / 'yumi')


@pytest.fixture(scope='session')
def real_trial(yumi):
    """Return the first annotated real YuMi trial."""
    return next(t for t in yumi.trials if t.segments)


@pytest.fixture(scope='session')
def taurus(desk_root):
    return load_folder(desk_root / 'taurus')


@pytest.fixture(scope='session')
def three_subjects(tmp_path_factory) -> list:
    """Annotated synthetic YuMi trials of three subjects, two each: nested selection's smallest."""
    from desk_ros.io import synthetic

    folder = tmp_path_factory.mktemp('three_subjects') / 'yumi'
    synthetic.generate(folder, 'yumi', subjects=3, trials=2, seed=3)
    return [t for t in load_folder(folder).trials if t.segments]


@pytest.fixture(scope='session')
def synthetic_model(tmp_path_factory) -> Path:
    """Train an online model on the default synthetic YuMi recordings (seed 0), not the bag's."""
    from desk_ros.train import main as train_main

    out = tmp_path_factory.mktemp('synthetic_model')
    model = out / 'online.json'
    assert (
        train_main(
            [
                '--out',
                str(out / 'report'),
                '--protocols',
                'online',
                '--classifiers',
                'extra_trees',
                '--model',
                str(model),
            ]
        )
        == 0
    )
    return model


@pytest.fixture
def graph():
    """Open a real DDS graph on a domain of its own (see ``rosgraph.Graph``); close it after."""
    from rosgraph import Graph  # rclpy only for the tests that ask for a graph

    g = Graph()
    yield g
    g.close()
