# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The code passes the ROS template's linters (flake8, pep257, copyright), as ruff rules.

``ruff.toml`` holds the rule set; ruff is pinned in ``requirements.txt``. Under ``make test``
and CI the pinned ruff must be there; elsewhere (``colcon test`` in a workspace of one's own)
the tests skip, saying how to install it, when ruff is absent or another version (its rules
and formatting change between versions).
"""

import importlib.util
import re
import subprocess
import sys

from conftest import ROOT, TEAM_RUN
import pytest

CHECKED = ['desk_ros', 'tests', 'bench', 'launch', 'setup.py']


def pinned_ruff() -> str:
    text = (ROOT / 'requirements.txt').read_text(encoding='utf-8')
    return re.search(r'^ruff==(\S+)', text, re.MULTILINE)[1]


@pytest.fixture(scope='module')
def ruff() -> list:
    """Return the command that runs the pinned ruff, or skip (fail in a team run) without it."""
    wanted = pinned_ruff()
    found = None
    if importlib.util.find_spec('ruff') is not None:
        done = subprocess.run(
            [sys.executable, '-m', 'ruff', '--version'], capture_output=True, text=True
        )
        found = done.stdout.split()[-1] if done.returncode == 0 else None
    if found != wanted:
        reason = (
            f'ruff {wanted} is not installed for {sys.executable} '
            f'({"found " + found if found else "none found"}): pip install ruff=={wanted}'
        )
        if TEAM_RUN:
            pytest.fail(reason + '; DESK_ROS_TEAM_RUN=1 requires it')
        pytest.skip(reason)
    return [sys.executable, '-m', 'ruff']


def run(command: list, *args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*command, *args, '--config', str(ROOT / 'ruff.toml')],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )


def test_the_code_passes_the_linters(ruff):
    done = run(ruff, 'check', '--no-cache', *CHECKED)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_code_is_formatted(ruff):
    done = run(ruff, 'format', '--check', '--no-cache', *CHECKED)
    assert done.returncode == 0, done.stdout + done.stderr


def test_the_rules_catch_what_the_ros_template_linters_catch(ruff, tmp_path):
    bad = tmp_path / 'bad.py'
    bad.write_text(
        'import os\n'  # unused (flake8)
        'def f(l):\n'  # no copyright line, ambiguous name
        '    """returns "x" """\n'  # pep257: mood, capital, period
        '    return "' + 'x' * 100 + '"\n',  # double quotes, past 99 columns
        encoding='utf-8',
    )
    done = run(ruff, 'check', '--no-cache', '--output-format', 'concise', str(bad))
    codes = set(re.findall(r': ([A-Z]+\d+)', done.stdout))
    assert {'F401', 'CPY001', 'E741', 'D401', 'D403', 'D400', 'Q000', 'E501'} <= codes, done.stdout
