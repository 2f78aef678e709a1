# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The node's diagnosis of a period, decided without ROS from what it saw."""

from collections import Counter
from dataclasses import replace

import pytest

from desk_ros.core.diagnosis import NEVER_ARRIVED_S, PAUSE_WARN_S, InputSeen, Period, diagnose
from desk_ros.core.recognizer_status import Health, RecognizerStatus

pytestmark = pytest.mark.runtime

INPUTS = [('left', 'gripper'), ('right', 'gripper'), ('right', 'pose'), ('left', 'pose')]


def status(reason: str = 'classifying', health: Health = Health.OK, **counts) -> RecognizerStatus:
    return RecognizerStatus(
        health=health,
        reason=reason,
        counts=dict(counts),
        newest_pose={'left': 100.0, 'right': 99.99},
        newest_gripper={'left': 100.0, 'right': 100.0},
        running={'backend': 'onnxruntime'},
    )


def period(grown: dict, busy: float = 0.2, since_start: float = 60.0) -> Period:
    received = {f'received_{a}_{k}': 100 for a, k in INPUTS}
    grown = Counter({**received, **grown})
    return Period(grown, grown, elapsed_s=1.0, since_start_s=since_start, busy_share=busy)


def seen(age: float = 0.01, publishers: int = 1, **changed) -> list[InputSeen]:
    inputs = [InputSeen(a, k, f'/desk/{a}/{k}', age, publishers) for a, k in INPUTS]
    return [changed.get(f'{i.arm}_{i.kind}', i) for i in inputs]


def judge(state, this_period, inputs, published_types=lambda topic: set()):
    return diagnose(
        state,
        this_period,
        inputs,
        max_rate_hz=1000.0,
        published=42,
        latencies_ms={50: 1.5, 99: 3.25},
        published_types=published_types,
    )


def test_a_quiet_period_of_live_inputs_is_ok_and_says_what_it_measured():
    diagnosis = judge(status(classified=7), period({}), seen())
    assert diagnosis.health == Health.OK and diagnosis.message == 'classifying'
    values = diagnosis.values
    assert values['left_pose_rate_hz'] == '100.0' and values['right_gripper_age_s'] == '0.010'
    assert values['left_pose_publishers'] == '1' and values['labels_published'] == '42'
    assert values['processing_latency_p99_ms'] == '3.250' and values['busy_share'] == '0.200'
    assert values['right_window_gap_s'] == '0.010' and values['backend'] == 'onnxruntime'


def test_an_input_silent_past_the_staleness_limit_is_an_error_naming_it():
    late = InputSeen('right', 'pose', '/desk/right/pose', 2.5, 1)
    diagnosis = judge(status(), period({}), seen(right_pose=late))
    assert diagnosis.health == Health.ERROR
    assert diagnosis.problems == ['no right pose received for 2.5 s']


def test_an_input_not_heard_yet_while_the_others_arrive_is_named_alone():
    never = InputSeen('left', 'gripper', '/desk/left/gripper', None, 1)
    early = judge(
        status('no input yet', Health.WARN),
        period({}, since_start=NEVER_ARRIVED_S / 2),
        seen(left_gripper=never),
    )
    assert early.health == Health.WARN
    assert early.problems == [
        'no left gripper on /desk/left/gripper yet, while the other inputs arrive'
    ]
    # nothing heard at all: the recognizer's own words stand
    nothing = [InputSeen(a, k, f'/desk/{a}/{k}', None, 1) for a, k in INPUTS]
    quiet = judge(status('no input yet', Health.WARN), period({}, since_start=1.0), nothing)
    assert quiet.problems == ['no input yet']


def test_every_input_silent_at_once_is_a_pause_said_and_a_warning_only_when_long():
    brief = judge(status(), period({}), seen(age=1.8))
    assert brief.health == Health.OK
    assert brief.message == (
        'paused: no input on any of the 4 topics for 1.8 s (a pedal released, a paused '
        'stream); labels resume with the input'
    )
    long = judge(status(), period({}), seen(age=PAUSE_WARN_S + 1))
    assert long.health == Health.WARN and long.message.startswith('paused: ')
    # one input still arriving: the others' silence is theirs, an error
    one_left = seen(age=1.8, left_pose=InputSeen('left', 'pose', '/desk/left/pose', 0.01, 1))
    assert judge(status(), period({}), one_left).health == Health.ERROR


def test_an_input_never_heard_is_a_wait_at_first_and_an_error_after_it_says_why():
    never = InputSeen('left', 'gripper', '/desk/left/griper', None, 0)
    asked = []

    def why(topic):
        asked.append(topic)
        return set()

    early = judge(
        status(), period({}, since_start=NEVER_ARRIVED_S / 2), seen(left_gripper=never), why
    )
    assert early.health == Health.OK and early.values['left_gripper_age_s'] == 'never'
    assert asked == []
    late = judge(
        status(), period({}, since_start=NEVER_ARRIVED_S + 1), seen(left_gripper=never), why
    )
    assert late.health == Health.ERROR
    assert late.problems == [
        f'no left gripper on /desk/left/griper in {NEVER_ARRIVED_S + 1:.0f} s since start: '
        'nobody publishes it (a topic name or remapping wrong?)'
    ]
    assert asked == ['/desk/left/griper']


def test_an_input_whose_every_message_was_refused_is_an_error_listing_the_reasons():
    refused = {'rejected_nonfinite_left_pose': 60, 'rejected_out_of_order_left_pose': 40}
    diagnosis = judge(status(), period(refused), seen())
    assert diagnosis.health == Health.ERROR
    assert diagnosis.problems == [
        'every left pose of the last 1.0 s refused (nonfinite: 60, out_of_order: 40)'
    ]
    assert diagnosis.notes[0].startswith('100 input messages rejected in the last 1.0 s')


def test_a_refusal_that_began_within_the_period_is_an_error_once_it_lasts_the_staleness_limit():
    """The period held accepted poses before the refusal began: the run decides, not the period."""
    refused = {'rejected_implausible_position_left_pose': 60}
    short = replace(status(), refused_for_s={'left_pose': 0.3})
    assert judge(short, period(refused), seen()).health == Health.WARN  # one bad message, or two
    long_ = replace(status(), refused_for_s={'left_pose': 0.6})
    diagnosis = judge(long_, period(refused), seen())
    assert diagnosis.health == Health.ERROR
    assert diagnosis.problems == [
        'every left pose of the last 0.6 s refused (implausible_position: 60)'
    ]


def test_two_publishers_mixing_on_one_input_is_an_error_naming_the_topic():
    two = InputSeen('right', 'pose', '/desk/right/pose', 0.01, 2)
    diagnosis = judge(
        status(), period({'rejected_interleaved_publishers_right_pose': 3}), seen(right_pose=two)
    )
    assert diagnosis.health == Health.ERROR
    assert diagnosis.problems[0].startswith('2 publishers send on /desk/right/pose')


@pytest.mark.parametrize(
    'grown, busy, note',
    [
        ({'lost_left_pose': 5}, 0.2, 'overloaded: 5 input messages lost'),
        ({}, 0.95, 'overloaded: 0 input messages lost'),
        ({'missing_right_pose': 12}, 0.2, 'about 12 input samples missing'),
        ({'buffer_grown_left': 1}, 0.2, 'input faster than max_rate_hz (1000 Hz)'),
        ({'late_left_gripper': 2}, 0.2, '2 samples arrived late'),
    ],
)
def test_what_is_worth_knowing_but_not_wrong_is_a_warning_note(grown, busy, note):
    diagnosis = judge(status(), period(grown, busy=busy), seen())
    assert diagnosis.health == Health.WARN and diagnosis.problems == []
    assert diagnosis.message.startswith('classifying; ' + note)


def test_a_full_buffer_is_an_error_and_the_recognizers_own_reason_comes_first():
    state = status('window not full: the left arm has less than 3 s of samples', Health.WARN)
    diagnosis = judge(state, period({'buffer_full_left': 4}), seen())
    assert diagnosis.health == Health.ERROR
    assert diagnosis.problems[0].startswith('window not full')
    assert diagnosis.problems[1].startswith('input too fast for the window buffers (4 samples')
