# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""A stop signal ends the node's spin between callbacks; a second one stops at once."""

import os
import signal
import time

import pytest
from rclpy.node import Node

from desk_ros.ros.stop import STOP_SIGNALS, StopRequest, spin_until_stopped


@pytest.fixture
def stop():
    """Install a StopRequest for the test; restore the process's handlers after."""
    before = {number: signal.getsignal(number) for number in STOP_SIGNALS}
    request = StopRequest()
    request.install()
    yield request
    for number, handler in before.items():
        signal.signal(number, handler)


@pytest.mark.parametrize('number', STOP_SIGNALS, ids=lambda n: signal.Signals(n).name)
def test_a_first_signal_is_recorded_and_a_second_stops_at_once(stop, number):
    os.kill(os.getpid(), number)
    time.sleep(0.01)  # Python runs the handler between bytecodes
    assert stop.requested and stop.signal == number
    with pytest.raises(KeyboardInterrupt):
        os.kill(os.getpid(), number)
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
