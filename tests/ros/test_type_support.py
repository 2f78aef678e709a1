# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Messages go over DDS with ROS's message generator left out, which is then not loaded."""

import os
import subprocess
import sys

from domains import next_domain_id
import pytest

pytestmark = pytest.mark.runtime

# a node that sends itself one pose over DDS; prints the x it got and whether the generator and
# its parser's lark were imported
PROBE = """
import sys, time
from desk_ros.ros.type_support import leave_out_message_generator
if sys.argv[1] == 'left out':
    leave_out_message_generator()
import rclpy
from geometry_msgs.msg import PoseStamped
rclpy.init()
node = rclpy.create_node('type_support_probe')
got = []
node.create_subscription(PoseStamped, 'pose', got.append, 10)
publisher = node.create_publisher(PoseStamped, 'pose', 10)
sent = PoseStamped()
sent.pose.position.x = 1.5
deadline = time.monotonic() + 20
while not got and time.monotonic() < deadline:
    publisher.publish(sent)
    rclpy.spin_once(node, timeout_sec=0.1)
print(
    got[0].pose.position.x if got else None,
    sys.modules.get('rosidl_generator_py.generate_py_impl') is not None,
    'lark' in sys.modules,
)
"""


def probe(how: str) -> str:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    done = subprocess.run(
        [sys.executable, '-c', PROBE, how], env=env, capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


def test_a_node_left_without_the_generator_sends_and_receives_messages_without_loading_it():
    assert probe('left out') == '1.5 False False'


def test_by_default_the_first_message_type_loads_the_generator():
    """What leave_out_message_generator saves (about 7 MB of resident memory)."""
    assert probe('as rclpy does') == '1.5 True True'
