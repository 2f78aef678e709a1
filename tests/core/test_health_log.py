# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The console hears of a problem when it starts, changes kind, ends, and while it lasts."""

import pytest

from desk_ros.core.health_log import REMIND_S, HealthLog, problem_kind
from desk_ros.core.recognizer_status import Health

pytestmark = pytest.mark.runtime


def silent(seconds: float) -> tuple:
    problem = f'the left gripper is silent: newest reading {seconds:.1f} s older than the pose'
    return Health.ERROR, [problem], problem


def test_a_problem_whose_numbers_change_is_said_once_then_reminded_every_30_s():
    log = HealthLog()
    said = [log.line(*silent(t), now=t) for t in range(40)]  # 40 periods of a silence
    told = [(t, line) for t, line in enumerate(said) if line]
    assert [t for t, _ in told] == [0, int(REMIND_S)]
    assert told[0][1] == 'ERROR: ' + silent(0)[2]
    assert told[1][1] == 'ERROR: ' + silent(30)[2] + ' (still)'  # the numbers of the moment


def test_a_change_of_kind_and_the_return_to_ok_are_each_said_at_once():
    log = HealthLog()
    assert log.line(Health.OK, [], 'classifying', now=0.0) == 'OK: classifying'
    assert log.line(*silent(1.0), now=1.0).startswith('ERROR: the left gripper')
    other = ['no right pose received for 2.0 s']
    assert log.line(Health.ERROR, other, other[0], now=2.0) == f'ERROR: {other[0]}'
    assert log.line(Health.OK, [], 'classifying', now=3.0) == 'OK: classifying'
    assert log.line(Health.OK, [], 'classifying', now=60.0) is None  # OK is not reminded


def test_a_problems_kind_is_its_text_without_its_numbers():
    assert (
        problem_kind('time jumped by +10800.0 s on 4 inputs') == 'time jumped by # s on # inputs'
    )
    assert problem_kind('about 1,836 input samples missing in 1.0 s') == problem_kind(
        'about 4 input samples missing in 0.9 s'
    )
