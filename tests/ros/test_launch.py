# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The launch file under the real ``ros2 launch``, inspected with the real ``ros2 param``."""

import os
import shutil
import signal
import subprocess
import time

from conftest import TEAM_RUN
import pytest
from rosgraph import next_domain_id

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


def launched_model(env: dict, *arguments: str) -> tuple[str, str]:
    """Launch the recognizer, return (its model parameter, what ros2 launch printed on Ctrl-C)."""
    launch = subprocess.Popen(
        ['ros2', 'launch', 'desk_ros', 'recognizer.launch.py', *arguments],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline, value = time.monotonic() + 60, None
        while value is None and time.monotonic() < deadline and launch.poll() is None:
            got = subprocess.run(
                ['ros2', 'param', 'get', '--no-daemon', '/recognizer', 'model'],
                env=env,
                capture_output=True,
                text=True,
                timeout=30,
            )
            if got.returncode == 0 and 'String value is:' in got.stdout:
                value = got.stdout.split('String value is:', 1)[1].strip()
            else:
                time.sleep(0.5)
    finally:
        launch.send_signal(signal.SIGINT)
        output, _ = launch.communicate(timeout=30)
    assert value is not None, output
    assert launch.returncode == 0 and 'Traceback' not in output, output
    return value, output


def test_the_params_files_model_stands_unless_model_is_given_on_the_command_line(
    ros2_env, tmp_path
):
    shipped = str(default_model_path())
    for path in default_model_path().parent.glob('yumi_online.*'):
        shutil.copy(path, tmp_path / path.name)  # the same model under another name
    copy = tmp_path / 'yumi_online.json'
    params = tmp_path / 'recognizer.yaml'
    params.write_text(f'/**:\n  ros__parameters:\n    model: {copy}\n')
    assert launched_model(ros2_env, f'params_file:={params}')[0] == str(copy)
    assert launched_model(ros2_env, f'params_file:={params}', f'model:={shipped}')[0] == shipped
    assert launched_model(ros2_env)[0] == shipped  # the shipped params file names no model
