# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The README's system-install recipe: the package alone in a workspace, colcon build, colcon test.

``colcon test`` runs pytest in the package's source folder, whose ``desk_ros/`` holds no built
extension: the tests must import the workspace's install, and the ones that need the real DESK
files skip, saying where they looked.
"""

import os
from pathlib import Path
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

from conftest import ROOT
import pytest

# what a clone of the repository holds that the build and the tests read
SOURCES = ('desk_ros', 'launch', 'config', 'models', 'bags', 'resource', 'tests')
FILES = ('setup.py', 'setup.cfg', 'package.xml', 'ruff.toml', 'LICENSE', 'README.md')
BUILT = shutil.ignore_patterns('__pycache__', '*.so', '*.egg-info', 'build')


def _environment() -> dict:
    """Return this process's environment without its install and team settings: a plain shell."""
    drop = {'PYTHONPATH', 'AMENT_PREFIX_PATH', 'DESK_ROS_TEAM_RUN', 'DESK_ROS_DATA'}
    env = {k: v for k, v in os.environ.items() if k not in drop and not k.startswith('PYTEST')}
    env['PATH'] = f'{Path(sys.executable).parent}{os.pathsep}{env.get("PATH", "")}'
    return env


def _colcon(workspace: Path, *arguments: str) -> subprocess.CompletedProcess:
    colcon = Path(sys.executable).parent / 'colcon'
    return subprocess.run(
        [str(colcon), *arguments],
        cwd=workspace,
        env=_environment(),
        capture_output=True,
        text=True,
        timeout=600,
    )


@pytest.fixture(scope='module')
def workspace(tmp_path_factory) -> Path:
    """Return a workspace holding only this package's sources, built with colcon."""
    workspace = tmp_path_factory.mktemp('ws')
    package = workspace / 'src' / 'desk_ros'
    for name in SOURCES:
        shutil.copytree(ROOT / name, package / name, ignore=BUILT)
    for name in FILES:
        shutil.copy(ROOT / name, package / name)
    built = _colcon(workspace, 'build')
    assert built.returncode == 0, built.stdout + built.stderr
    return workspace


def colcon_test(workspace: Path, *pytest_args: str) -> tuple[dict[str, int], str]:
    """Run ``colcon test`` with ``pytest_args``; return its junit totals and pytest's output."""
    done = _colcon(
        workspace, 'test', '--event-handlers', 'console_direct+', '--pytest-args', *pytest_args
    )
    assert done.returncode == 0, done.stdout + done.stderr
    suite = ElementTree.parse(workspace / 'build/desk_ros/pytest.xml').getroot().find('testsuite')
    totals = {k: int(suite.get(k)) for k in ('tests', 'errors', 'failures', 'skipped')}
    return totals, done.stdout


def test_colcon_test_collects_every_test_module_in_a_plain_workspace(workspace):
    totals, output = colcon_test(workspace, '--collect-only', '-q')
    assert totals['errors'] == 0, output
    (line,) = [x for x in output.splitlines() if ' collected in ' in x]
    assert int(line.split()[0]) > 600 and 'error' not in line, line


def test_colcon_test_runs_the_compiled_core_and_a_node_from_the_workspaces_install(workspace):
    totals, output = colcon_test(
        workspace, 'tests/core/test_features.py', 'tests/ros/test_node.py'
    )
    # they pass only by importing the workspace's install: the sources hold no built extension
    assert not any((workspace / 'src/desk_ros/desk_ros/core').glob('_windows*.so'))
    assert totals['tests'] > 20 and totals['errors'] == totals['failures'] == 0, output
    if totals['skipped']:
        assert 'the real DESK files are not at' in output
