# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Launch the recognizer with config/recognizer.yaml, in a namespace, on a robot's topics.

    ros2 launch desk_ros recognizer.launch.py [robot:=desk|dvrk] [namespace:=robot1] [model:=PATH]
        [params_file:=YAML]

Input names are relative, so ``namespace:=robot1`` moves inputs and outputs
alike (``/robot1/desk/left/pose`` ... ``/robot1/recognizer/surgeme``). The
robots are the rows of ``desk_ros.core.inputs.ROBOTS``, the table ``train``
and ``evaluate`` read bags by. A model trained from a lab's bags names its
topics and gripper range itself: ``model:=`` alone deploys it.
"""

from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import (
    AndSubstitution,
    EqualsSubstitution,
    LaunchConfiguration,
    NotEqualsSubstitution,
    PathJoinSubstitution,
)
from launch_ros.actions import Node
from launch_ros.substitutions import FindPackageShare

from desk_ros.core.inputs import ROBOTS, remappings
from launch import LaunchDescription

# Per robot, the node's input names mapped onto that robot's topics (relative: resolved in the
# namespace). DESK's dVRK convention: PSM1 is the right arm, PSM2 the left.
REMAPPINGS = {robot: remappings(mapping) for robot, mapping in ROBOTS.items()}


def recognizer(robot: str, model_given: bool) -> Node:
    """Return the recognizer on ``robot``'s topics, started if robot:= says so.

    ``model_given``: the variant started when model:= is given, which sets the model over the
    params file's; without model:= the params file's model (else the shipped one) stands.
    """
    model = LaunchConfiguration('model')
    return Node(
        package='desk_ros',
        executable='recognizer',
        name='recognizer',
        namespace=LaunchConfiguration('namespace'),
        parameters=[LaunchConfiguration('params_file')]
        + ([{'model': model}] if model_given else []),
        remappings=REMAPPINGS[robot],
        output='screen',
        condition=IfCondition(
            AndSubstitution(
                EqualsSubstitution(LaunchConfiguration('robot'), robot),
                NotEqualsSubstitution(model, '') if model_given else EqualsSubstitution(model, ''),
            )
        ),
    )


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                'robot',
                default_value='desk',
                choices=list(REMAPPINGS),
                description="input topics: 'desk' (desk/<arm>/pose, desk/<arm>/gripper) or "
                "'dvrk' (PSM2 = left, PSM1 = right)",
            ),
            DeclareLaunchArgument(
                'namespace',
                default_value='',
                description='namespace of the node, its inputs and outputs (e.g. robot1)',
            ),
            DeclareLaunchArgument(
                'model',
                default_value='',
                description="online model manifest (.json); default: the params file's model, "
                'else the shipped one',
            ),
            DeclareLaunchArgument(
                'params_file',
                default_value=PathJoinSubstitution(
                    [FindPackageShare('desk_ros'), 'config', 'recognizer.yaml']
                ),
                description="the node's parameters (default: the shipped config/recognizer.yaml)",
            ),
            *[recognizer(robot, given) for robot in REMAPPINGS for given in (True, False)],
        ]
    )
