# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Live replay: a bag's inputs published over DDS to the installed recognizer process.

The recognizer runs as its own process (``lib/desk_ros/recognizer``), as it
would on a robot; this side publishes the bag's raw CDR messages at a chosen
speed on the recording's schedule and listens to what the node says.
Latency is measured from the moment the triggering pose is published to the
moment its label arrives back here, on one clock (so it includes the DDS
transit of both messages).
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import sys
import threading
import time
from typing import Callable, Optional

from ament_index_python.packages import get_package_prefix
import rclpy
from rclpy.context import Context
from rclpy.node import Node

from desk_ros.io.bag import BagContents
from desk_ros.io.evaluation import LiveResult
from desk_ros.io.replay_status import ReplayStatus
from desk_ros.ros.errors import NodeError
from desk_ros.ros.replay_driver import DISCOVERY_S, LABEL_TOPIC, NODE_NAME, busy_domain, drive

__all__ = [
    'launch_command',
    'live_replay',
    'recognizer_command',
    'recognizer_executable',
    'refuse_a_busy_domain',
    'stop_node',
    'stoppable',
]


def recognizer_executable() -> Path:
    """Return the installed recognizer, where ``ros2 run desk_ros recognizer`` finds it."""
    return Path(get_package_prefix('desk_ros')) / 'lib' / 'desk_ros' / 'recognizer'


def recognizer_command(model: Optional[Path], parameters: dict[str, object]) -> list[str]:
    """Return the command line that starts the installed recognizer with ``parameters``."""
    command = [str(recognizer_executable()), '--ros-args', '-r', f'__node:={NODE_NAME}']
    if model is not None:
        command += ['-p', f'model:={model}']
    for key, value in parameters.items():
        command += ['-p', f'{key}:={value}']
    return command


# resets SIGINT to its default, then becomes the command (the same process: its pid, its exit)
_DEFAULT_SIGINT = (
    'import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); '
    'os.execvp(sys.argv[1], sys.argv[1:])'
)


def stoppable(command: list[str]) -> list[str]:
    """Return ``command`` so that it starts with SIGINT at its default: Ctrl-C can stop it.

    A process started in the background of a shell without job control (``evaluate ... &`` in
    a script, ``nohup``) ignores SIGINT and its children inherit that; the node keeps a SIGINT
    it was started ignoring, as POSIX programs do, so :func:`stop_node`'s Ctrl-C would not
    reach it (it waited 10 s and was killed). Unchanged when this process does not ignore it.
    """
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        return command
    return [sys.executable, '-c', _DEFAULT_SIGINT, *command]


def launch_command(model: Optional[Path], robot: str) -> list[str]:
    """Return the ``ros2 launch`` command that starts the recognizer on ``robot``'s topics."""
    command = ['ros2', 'launch', 'desk_ros', 'recognizer.launch.py', f'robot:={robot}']
    return command + ([f'model:={model}'] if model is not None else [])


def live_replay(
    contents: BagContents,
    model: Optional[Path] = None,
    *,
    speed: float = 1.0,
    domain_id: Optional[int] = None,
    parameters: Optional[dict[str, object]] = None,
    startup_timeout: float = 60.0,
    settle_seconds: float = 3.0,
    launch_robot: Optional[str] = None,
    on_status: Optional[Callable[[ReplayStatus], None]] = None,
) -> LiveResult:
    """Start the recognizer, publish the bag's inputs to it at ``speed`` and collect its labels.

    ``launch_robot``: start it with ``ros2 launch`` on that robot's topics (the ``ros2``
    command line must be installed) instead of its executable with ``parameters``.
    ``on_status``: called with where the replay is every :data:`STATUS_PERIOD_S` while it
    publishes, and once when it is done.
    """
    if speed <= 0:
        raise NodeError('speed must be positive (1.0 is real time)')
    if launch_robot is not None and parameters:
        raise NodeError('parameters go to the executable; the launch file takes robot and model')
    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        refuse_a_busy_domain(context)
    except BaseException:
        rclpy.try_shutdown(context=context)
        raise
    command = (
        recognizer_command(model, parameters or {})
        if launch_robot is None
        else launch_command(model, launch_robot)
    )
    process, output, reader = _start(command, domain_id)
    try:
        result = drive(
            contents,
            process,
            output=output,
            context=context,
            speed=speed,
            startup_timeout=startup_timeout,
            settle_seconds=settle_seconds,
            on_status=on_status,
        )
    finally:
        returncode = stop_node(process)
        reader.join(timeout=5)
        rclpy.try_shutdown(context=context)
    result.returncode = returncode
    result.node_output = ''.join(output)
    return result


def _start(
    command: list[str], domain_id: Optional[int]
) -> tuple[subprocess.Popen, list[str], threading.Thread]:
    """Start the node's ``command`` on ``domain_id`` (localhost discovery unless set).

    Returns the process, the list its output lines are collected into, and their reader.
    """
    env = dict(os.environ)
    if domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    process = subprocess.Popen(
        stoppable(command), env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    output: list[str] = []
    reader = threading.Thread(target=lambda: output.extend(process.stdout), daemon=True)
    reader.start()
    return process, output, reader


def refuse_a_busy_domain(context: Context) -> None:
    """Refuse to replay where another recognizer already publishes labels: they would count."""
    probe = Node('desk_replay_probe', context=context)
    try:
        until = time.monotonic() + DISCOVERY_S
        while time.monotonic() < until:
            if probe.count_publishers(LABEL_TOPIC):
                raise busy_domain(context)
            time.sleep(0.05)
    finally:
        probe.destroy_node()


def stop_node(process: subprocess.Popen) -> int:
    """Ctrl-C the node as a user would; kill it if it does not exit within 10 s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode
