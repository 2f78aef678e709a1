# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Launch the recognizer with config/recognizer.yaml, in a namespace, on a robot's topics.

    ros2 launch desk_ros recognizer.launch.py [robot:=desk|dvrk|taurus] [namespace:=robot1]
        [model:=PATH] [params_file:=YAML]

Input names are relative, so ``namespace:=robot1`` moves inputs and outputs
alike (``/robot1/desk/left/pose`` ... ``/robot1/recognizer/surgeme``). The
robots are the rows of ``desk_ros.core.inputs.ROBOTS``, the table ``train``
and ``evaluate`` read bags by: ``robot:=`` remaps the inputs onto the row's topics and sets
its gripper range where that is not 0 .. 1 (taurus: 30 closed, 100 open). The model: ``model:=``
when given; else the robot's own (``ROBOT_MODELS``: taurus runs the shipped Taurus model);
else the params file's, else the shipped YuMi model. A model trained from a lab's bags names
its topics and gripper range itself: ``model:=`` alone deploys it.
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

from desk_ros.core.inputs import ROBOT_MODELS, ROBOTS, launch_gripper_range, remappings
from launch import LaunchDescription

# Per robot, the node's input names mapped onto that robot's topics (relative: resolved in the
# namespace). DESK's dVRK convention: PSM1 is the right arm, PSM2 the left.
REMAPPINGS = {robot: remappings(mapping) for robot, mapping in ROBOTS.items()}


def robot_parameters(robot: str, model_given: bool) -> list:
    """Return the parameters ``robot:=`` sets over the params file's: gripper range, model."""
    gripper = launch_gripper_range(robot)
    parameters = [{'gripper_closed': gripper[0], 'gripper_open': gripper[1]}] if gripper else []
    if model_given:
        parameters.append({'model': LaunchConfiguration('model')})
    elif robot in ROBOT_MODELS:
        share = FindPackageShare('desk_ros')
        parameters.append({'model': PathJoinSubstitution([share, 'models', ROBOT_MODELS[robot]])})
    return parameters


def recognizer(robot: str, model_given: bool) -> Node:
    """Return the recognizer on ``robot``'s topics, started if robot:= says so.

    ``model_given``: the variant started when model:= is given, which sets the model over the
    params file's; without model:= the robot's own model, else the params file's (else the
    shipped one), stands.
    """
    model = LaunchConfiguration('model')
    return Node(
        package='desk_ros',
        executable='recognizer',
        name='recognizer',
        namespace=LaunchConfiguration('namespace'),
        parameters=[LaunchConfiguration('params_file'), *robot_parameters(robot, model_given)],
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
                description="input topics: 'desk' (desk/<arm>/pose, desk/<arm>/gripper), "
                "'dvrk' (PSM2 = left, PSM1 = right) or 'taurus' (taurus/<arm>/tool_pose, "
                'taurus/<arm>/gripper 30..100; the shipped Taurus model unless model:= names one)',
            ),
            DeclareLaunchArgument(
                'namespace',
                default_value='',
                description='namespace of the node, its inputs and outputs (e.g. robot1)',
            ),
            DeclareLaunchArgument(
                'model',
                default_value='',
                description="online model manifest (.json); default: the robot's own model "
                "(taurus), else the params file's, else the shipped YuMi one",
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
