# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A stop signal ends the node's spin between callbacks; a second one, later, stops at once."""

import os
import signal
import time

import pytest
from rclpy.node import Node

from desk_ros.ros.stop import REPEAT_S, STOP_SIGNALS, StopRequest, spin_until_stopped


@pytest.fixture
def stop():
    """Install a StopRequest for the test; restore the process's handlers after.

    The signals start at their defaults, as in a node started from a terminal, even when the
    suite itself runs in the background of a script (which ignores SIGINT).
    """
    before = {number: signal.getsignal(number) for number in STOP_SIGNALS}
    for number in STOP_SIGNALS:
        signal.signal(number, signal.SIG_DFL)
    request = StopRequest()
    request.install()
    yield request
    for number, handler in before.items():
        signal.signal(number, handler)


@pytest.mark.parametrize('number', STOP_SIGNALS, ids=lambda n: signal.Signals(n).name)
def test_a_first_signal_is_recorded_and_a_second_stops_at_once(stop, number):
    os.kill(os.getpid(), number)
    _wait_until(lambda: stop.requested)  # Python runs the handler between bytecodes
    assert stop.signal == number
    time.sleep(REPEAT_S + 0.05)  # a person's second Ctrl-C
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), number)
        _wait_until(lambda: False)  # the handler raises in here, however late it runs


def test_a_signal_repeated_at_once_is_the_same_request(stop):
    """ros2 launch passes on the Ctrl-C a terminal sends the whole group, the node included."""
    os.kill(os.getpid(), signal.SIGINT)
    _wait_until(lambda: stop.requested)
    os.kill(os.getpid(), signal.SIGINT)
    _wait_until(lambda: False, seconds=REPEAT_S / 2)  # no KeyboardInterrupt
    assert stop.signal == signal.SIGINT


def _wait_until(done, seconds: float = 5.0) -> None:
    """Sleep in short steps until ``done()`` or ``seconds`` pass (a busy machine is slow)."""
    deadline = time.monotonic() + seconds
    while not done() and time.monotonic() < deadline:
        time.sleep(0.01)


def test_the_spin_returns_after_the_callback_that_runs_when_the_signal_lands(graph, stop):
    node = Node('stop_probe', context=graph.context)
    finished = []

    def callback():
        os.kill(os.getpid(), signal.SIGTERM)  # lands inside the callback
        time.sleep(0.05)
        finished.append(stop.requested)  # the callback ran on to its end

    node.create_timer(0.01, callback)
    started = time.monotonic()
    spin_until_stopped(node, stop)
    assert finished == [True] and stop.signal == signal.SIGTERM
    assert time.monotonic() - started < 5
    node.destroy_node()


def test_a_sigint_ignored_at_start_stays_ignored():
    before = {number: signal.getsignal(number) for number in STOP_SIGNALS}
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        StopRequest().install()
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGTERM) is not before[signal.SIGTERM]
    finally:
        for number, handler in before.items():
            signal.signal(number, handler)


def test_a_replay_started_in_the_background_still_stops_its_node_with_ctrl_c():
    """``evaluate ... &`` in a script ignores SIGINT, and so would the node it starts."""
    import subprocess

    from domains import next_domain_id

    from desk_ros.ros.live import recognizer_command, stop_node, stoppable

    command = recognizer_command(None, {})
    before = signal.getsignal(signal.SIGINT)
    try:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        assert stoppable(command) == command  # nothing to undo
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a background job without job control
        assert stoppable(command) != command
        nodes = {
            wrapped: subprocess.Popen(
                stoppable(command) if wrapped else command,
                env=dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id())),
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            for wrapped in (False, True)
        }
    finally:
        signal.signal(signal.SIGINT, before)
    try:
        for node in nodes.values():
            assert 'loaded' in node.stderr.readline()  # its start-up line: spinning from here
            node.send_signal(signal.SIGINT)
        assert nodes[True].wait(timeout=10) == 0  # stopped cleanly, between callbacks
        time.sleep(2.0)
        assert nodes[False].poll() is None  # the inherited SIG_IGN: Ctrl-C does not reach it
    finally:
        for node in nodes.values():
            node.terminate()
            stop_node(node)
