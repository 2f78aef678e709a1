# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The launch file under the real ``ros2 launch``, inspected with the real ``ros2 param``."""

import contextlib
import os
from pathlib import Path
import re
import shutil
import signal
import subprocess
import sys
import time

from conftest import SUBREAPER, TEAM_RUN
from domains import next_domain_id
import pytest

from desk_ros.core.model import default_model_path

pytestmark = pytest.mark.runtime


@pytest.fixture
def ros2_env():
    """Return the environment of a ros2 command on a domain of its own (skip without ros2)."""
    if shutil.which('ros2') is None:
        reason = 'the ros2 command line is not installed (../shared/ros2-cli/install.sh)'
        if TEAM_RUN:
            pytest.fail(reason + '; make test installs it')
        pytest.skip(reason)
    return dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))


def ros2(env: dict, *arguments: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    """Run one ros2 command line without the daemon (no process outlives the test)."""
    verb = list(arguments)
    verb.insert(2, '--no-daemon')  # ros2 <command> <verb> --no-daemon ...
    if verb[0] == 'param':
        verb[3:3] = ['--timeout', '10']  # seconds to discover the node (1 by default)
    return subprocess.run(
        ['ros2', *verb], env=env, capture_output=True, text=True, timeout=timeout
    )


@contextlib.contextmanager
def launched(env: dict, *arguments: str):
    """Run ros2 launch of the recognizer; stop it with Ctrl-C and check it exits cleanly."""
    launch = subprocess.Popen(
        ['ros2', 'launch', 'desk_ros', 'recognizer.launch.py', *arguments],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        yield launch
    finally:
        launch.send_signal(signal.SIGINT)
        output, _ = launch.communicate(timeout=30)
    assert launch.returncode == 0 and 'Traceback' not in output, output


def parameter(env: dict, node: str, name: str, timeout: float = 60.0) -> str:
    """Return ``ros2 param get`` of a node's parameter once the node answers."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = ros2(env, 'param', 'get', node, name)
        said = re.search(r' values? (?:is|are): (.*)', got.stdout, re.S)
        if got.returncode == 0 and said:
            return said.group(1).strip()
        time.sleep(0.5)
    raise AssertionError(f'{node} never answered ros2 param get {name}: {got.stdout}{got.stderr}')


def launched_model(env: dict, *arguments: str) -> str:
    """Return the model parameter of the recognizer ros2 launch starts with ``arguments``."""
    with launched(env, *arguments):
        return parameter(env, '/recognizer', 'model')


def test_the_params_files_model_stands_unless_model_is_given_on_the_command_line(
    ros2_env, tmp_path
):
    shipped = str(default_model_path())
    for path in default_model_path().parent.glob('yumi_online.*'):
        shutil.copy(path, tmp_path / path.name)  # the same model under another name
    copy = tmp_path / 'yumi_online.json'
    params = tmp_path / 'recognizer.yaml'
    params.write_text(f'/**:\n  ros__parameters:\n    model: {copy}\n')
    assert launched_model(ros2_env, f'params_file:={params}') == str(copy)
    assert launched_model(ros2_env, f'params_file:={params}', f'model:={shipped}') == shipped
    assert launched_model(ros2_env) == shipped  # the shipped params file names no model


def test_ros2_param_sets_gets_and_dumps_the_live_node_and_refuses_read_only_ones(ros2_env):
    with launched(ros2_env):
        assert parameter(ros2_env, '/recognizer', 'staleness_limit') == '0.5'
        done = ros2(ros2_env, 'param', 'set', '/recognizer', 'staleness_limit', '1.0')
        assert 'Set parameter successful' in done.stdout
        assert parameter(ros2_env, '/recognizer', 'staleness_limit') == '1.0'
        refused = ros2(ros2_env, 'param', 'set', '/recognizer', 'window_seconds', '2.0')
        assert 'Setting parameter failed' in refused.stderr and 'read-only' in refused.stderr
        dumped = ros2(ros2_env, 'param', 'dump', '/recognizer').stdout
        assert '/recognizer:' in dumped and '- S7' in dumped and 'staleness_limit: 1.0' in dumped


def test_ros2_topic_echo_hears_the_nodes_diagnostics(ros2_env):
    with launched(ros2_env, 'namespace:=robot1'):
        parameter(ros2_env, '/robot1/recognizer', 'model')
        echoed = ros2(
            ros2_env,
            'topic',
            'echo',
            '/diagnostics',
            'diagnostic_msgs/msg/DiagnosticArray',
            '--once',
            '--field',
            'status',
            timeout=60,
        )
        assert "name='robot1/recognizer: surgeme recognition'" in echoed.stdout, echoed.stderr
        assert "hardware_id='robot1'" in echoed.stdout


def test_two_robots_launch_side_by_side_in_their_namespaces(ros2_env):
    with (
        launched(ros2_env, 'namespace:=robot1'),
        launched(ros2_env, 'namespace:=robot2', 'robot:=dvrk'),
    ):
        for robot in ('robot1', 'robot2'):
            assert parameter(ros2_env, f'/{robot}/recognizer', 'classes').startswith("['S1'")
        expected = {
            '/robot1/desk/left/pose',  # robot1 on the node's own topics
            '/robot2/PSM2/measured_cp',  # robot2 remapped onto dVRK's
            '/robot1/recognizer/surgeme',
            '/robot2/recognizer/surgeme',
        }
        deadline, listed = time.monotonic() + 30, set()
        while not expected <= listed and time.monotonic() < deadline:  # discovery takes a moment
            listed = set(ros2(ros2_env, 'topic', 'list').stdout.split())
        assert expected <= listed, sorted(listed)
        assert '/robot2/desk/left/pose' not in listed


def exit_code_of_orphan(pid: int, timeout: float):
    """Wait for an orphan handed to this process; its exit code, or None if it runs on."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with contextlib.suppress(ChildProcessError):  # not handed over yet
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                return os.waitstatus_to_exitcode(status)
        time.sleep(0.1)
    return None


def test_only_ros2_run_or_launch_as_the_parent_asks_for_its_signal():
    from desk_ros.ros.parent import started_by_ros2

    assert started_by_ros2(['/usr/bin/python3', '/opt/ros/jazzy/bin/ros2', 'run', 'desk_ros'])
    assert started_by_ros2(['ros2', 'run', 'desk_ros', 'recognizer'])
    assert started_by_ros2(['ros2', 'launch', 'desk_ros', 'recognizer.launch.py'])
    assert not started_by_ros2(['ros2', 'topic', 'echo', '/diagnostics'])
    assert not started_by_ros2(['/bin/bash']) and not started_by_ros2(['ros2'])
    assert not started_by_ros2([])


# a node's stop that takes 2 s, in plain Python: it says how it ended
_STOPPING_NODE = """
import os, sys, time
from desk_ros.ros.parent import stop_with_ros2_parent
from desk_ros.ros.stop import StopRequest
stop = StopRequest()  # as the node's main() sets it up
stop.install()
with open(sys.argv[1], 'a') as said:
    print(os.getpid(), stop_with_ros2_parent(stop), file=said, flush=True)
    try:
        while not stop.requested:
            time.sleep(0.01)
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            time.sleep(0.01)
        print('stopped in order', file=said)
    except KeyboardInterrupt:
        print('interrupted', file=said)
"""
# a ros2 run whose thread that started the node exits, then, 1 s later, the whole process: the
# kernel sends the node its parent-death signal at each
_THREADED_ROS2 = """
import os, subprocess, sys, threading, time
def start():
    subprocess.Popen([sys.executable, '-c', sys.argv[2], sys.argv[3]])
    while not os.path.getsize(sys.argv[3]):
        time.sleep(0.01)
thread = threading.Thread(target=start)
thread.start()
thread.join()
time.sleep(1.0)
"""


def test_a_parent_death_signal_the_kernel_repeats_does_not_interrupt_the_stop(tmp_path):
    """The kernel signals again for each thread of a dying parent the node is handed to."""
    from desk_ros.ros.stop import REPEAT_S

    assert REPEAT_S < 1.0  # the repeat comes as late as a second Ctrl-C would
    assert SUBREAPER, 'Linux refused PR_SET_CHILD_SUBREAPER'
    said = tmp_path / 'said.txt'
    said.touch()
    ros2_run = tmp_path / 'ros2'
    ros2_run.write_text(_THREADED_ROS2)
    command = [sys.executable, str(ros2_run), 'run', _STOPPING_NODE, str(said)]
    subprocess.run(command, cwd=tmp_path, timeout=30, check=True)  # the installed desk_ros
    pid, asked = said.read_text().split()[:2]
    assert asked == 'True'  # its parent is a ros2 run
    assert exit_code_of_orphan(int(pid), timeout=15.0) == 0
    assert said.read_text().splitlines()[1:] == ['stopped in order']


def started(env: dict, *arguments: str, group: bool = False) -> subprocess.Popen:
    """Start a ros2 command as a terminal would (Ctrl-C reaches it; ``group``: its own group)."""

    def restore_ctrl_c():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if group:
            os.setpgrp()

    return subprocess.Popen(
        ['ros2', *arguments],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=restore_ctrl_c,
    )


def sigterm_to_parent(env: dict, *arguments: str) -> tuple:
    """Start ``ros2 ARGUMENTS``, SIGTERM it once its node answers; (node's exit code, output).

    The exit code is None when the node outlived its parent by 15 s.
    """
    import psutil

    # conftest made this process the subreaper: the node, orphaned, is handed to it
    assert SUBREAPER, 'Linux refused PR_SET_CHILD_SUBREAPER'
    parent = started(env, *arguments)
    try:
        parameter(env, '/recognizer', 'model')  # up and answering
        (node,) = psutil.Process(parent.pid).children()
        parent.send_signal(signal.SIGTERM)
        output, _ = parent.communicate(timeout=30)
        return exit_code_of_orphan(node.pid, timeout=15.0), output
    finally:
        with contextlib.suppress(psutil.NoSuchProcess):
            for child in psutil.Process(parent.pid).children():
                child.kill()
        parent.kill()


@pytest.mark.parametrize(
    'arguments',
    [('run', 'desk_ros', 'recognizer'), ('launch', 'desk_ros', 'recognizer.launch.py')],
    ids=['ros2 run', 'ros2 launch'],
)
def test_sigterm_to_ros2_run_or_launch_stops_its_node_cleanly(ros2_env, arguments):
    """ros2 run does not pass SIGTERM on; ros2 launch exits on it, leaving its nodes.

    Before, the node ran on, orphaned ("using SIGTERM can result in orphaned processes").
    """
    code, output = sigterm_to_parent(ros2_env, *arguments)
    said = 'outlived its parent' if code is None else f'exited {code}'
    assert code == 0, f'the node {said}:\n{output}'
    assert 'Traceback' not in output and 'Failed to publish' not in output, output


def test_ctrl_c_of_ros2_run_stops_the_node_cleanly(ros2_env):
    """A terminal's Ctrl-C goes to the whole foreground group: ros2 run and its node."""
    run = started(ros2_env, 'run', 'desk_ros', 'recognizer', group=True)
    try:
        parameter(ros2_env, '/recognizer', 'model')
        os.killpg(run.pid, signal.SIGINT)
        output, _ = run.communicate(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(run.pid, signal.SIGKILL)
    assert run.returncode == 0 and 'Traceback' not in output, output


def test_the_running_node_has_neither_the_message_generator_nor_openssl_loaded(ros2_env):
    """About 7 MB of resident memory a running node does not use (ros/type_support, core/digest).

    The generator's parser imports ``hashlib``, so Python's OpenSSL module would show either.
    """
    import psutil

    runtime = 'import sys, numpy, onnxruntime, rclpy; print("_hashlib" in sys.modules)'
    if subprocess.check_output([sys.executable, '-c', runtime], text=True).strip() == 'True':
        # numpy 1.26 (Ubuntu 24.04's) imports numpy.random, whose secrets imports hmac, hashlib
        pytest.skip('the runtime libraries load OpenSSL themselves here')
    run = started(ros2_env, 'run', 'desk_ros', 'recognizer', group=True)
    try:
        parameter(ros2_env, '/recognizer', 'model')
        (node,) = psutil.Process(run.pid).children()
        loaded = {Path(m.path).name for m in node.memory_maps()}
        os.killpg(run.pid, signal.SIGINT)
        run.communicate(timeout=30)
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(run.pid, signal.SIGKILL)
    assert any(name.startswith('onnxruntime_pybind11_state') for name in loaded), sorted(loaded)
    assert not [name for name in loaded if name.startswith('_hashlib')]
