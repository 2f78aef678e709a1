# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Where a robot's four inputs are published, and how its grippers read.

The recognizer takes each arm's pose (``geometry_msgs/PoseStamped``) and gripper
(``sensor_msgs/JointState``, ``position[0]``). :data:`ROBOTS` is the one table of robots whose
topic names are known: the launch file remaps the node's inputs by it, ``train`` and
``evaluate`` read a lab's bags by it, and a model trained from bags records the mapping it was
trained with, so that the node subscribes where the training data came from.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Mapping, Optional

from desk_ros.core.errors import CoreError
from desk_ros.core.trial import ARMS

__all__ = [
    'INPUT_TYPES',
    'DEFAULT_ROBOT',
    'INPUTS',
    'InputMapping',
    'KINDS',
    'ROBOTS',
    'ROBOT_MODELS',
    'input_topic',
    'launch_gripper_range',
    'parse_topic_option',
    'remappings',
]

KINDS = ('pose', 'gripper')
# the message type each kind of input takes
INPUT_TYPES = {'pose': 'geometry_msgs/msg/PoseStamped', 'gripper': 'sensor_msgs/msg/JointState'}
# the node's four inputs, as ``<arm>_<kind>`` (its parameters are ``<input>_topic``)
INPUTS = tuple(f'{arm}_{kind}' for arm in ARMS for kind in KINDS)


def input_topic(arm: str, kind: str) -> str:
    """Return an input's topic name relative to the node's namespace: ``desk/<arm>/<kind>``.

    Bags and the tools that feed a node in the root namespace use it with a leading ``/``.
    """
    return f'desk/{arm}/{kind}'


@dataclass(frozen=True)
class InputMapping:
    """Topic of each of the four inputs and the gripper readings of closed and open.

    Topics are relative (resolved in the node's namespace); a bag recorded in the root
    namespace holds them with a leading ``/``.
    """

    topics: Mapping[str, str]
    gripper_closed: float = 0.0
    gripper_open: float = 1.0
    robot: str = ''  # a key of ROBOTS, or '' for a mapping given by hand

    def __post_init__(self):
        missing = [n for n in INPUTS if not self.topics.get(n)]
        unknown = sorted(set(self.topics) - set(INPUTS))
        if missing or unknown:
            raise CoreError(
                'an input mapping names the four inputs '
                + ', '.join(INPUTS)
                + (f'; missing {", ".join(missing)}' if missing else '')
                + (f'; unknown {", ".join(unknown)}' if unknown else '')
            )
        if (
            not (math.isfinite(self.gripper_closed) and math.isfinite(self.gripper_open))
            or self.gripper_closed == self.gripper_open
        ):
            raise CoreError(
                f'gripper_closed ({self.gripper_closed}) and gripper_open ({self.gripper_open}) '
                'must be finite and differ'
            )
        object.__setattr__(self, 'topics', {n: self.topics[n].lstrip('/') for n in INPUTS})

    def topic(self, arm: str, kind: str) -> str:
        """Return the relative topic of one arm's input."""
        return self.topics[f'{arm}_{kind}']

    def bag_topic(self, arm: str, kind: str) -> str:
        """Return the topic as a bag recorded in the root namespace names it."""
        return '/' + self.topic(arm, kind)

    def with_changes(
        self,
        topics: Optional[Mapping[str, str]] = None,
        gripper_range: Optional[tuple[float, float]] = None,
    ) -> 'InputMapping':
        """Return this mapping with some topics and the gripper range replaced.

        A mapping with topics of its own is no longer the robot table's row.
        """
        closed, open_ = gripper_range or (self.gripper_closed, self.gripper_open)
        robot = '' if topics else self.robot
        return InputMapping({**self.topics, **(topics or {})}, closed, open_, robot)

    def node_parameters(self) -> dict[str, object]:
        """Return the node parameters that read this mapping: four topics, the gripper range."""
        parameters: dict[str, object] = {f'{name}_topic': t for name, t in self.topics.items()}
        parameters['gripper_closed'] = float(self.gripper_closed)
        parameters['gripper_open'] = float(self.gripper_open)
        return parameters


def parse_topic_option(text: str) -> tuple[str, str]:
    """Return (input, topic) of a ``--topic INPUT=TOPIC`` option; ValueError saying the form."""
    name, _, topic = text.partition('=')
    if name not in INPUTS or not topic.strip():
        raise CoreError(f'{text!r}: expected INPUT=TOPIC with INPUT one of {", ".join(INPUTS)}')
    return name, topic.strip()


def remappings(mapping: InputMapping) -> list[tuple[str, str]]:
    """Return the node's remapping rules onto ``mapping``'s topics (none where they agree)."""
    return [
        (input_topic(arm, kind), mapping.topic(arm, kind))
        for arm in ARMS
        for kind in KINDS
        if mapping.topic(arm, kind) != input_topic(arm, kind)
    ]


# DESK's dVRK convention: PSM1 is the right arm, PSM2 the left; the jaw reads radians. The SRI
# Taurus II has no ROS interface of its own: the topics are those of a bridge in the node's
# namespace, the gripper as its logs read it (gs, 30 closed to 100 open)
ROBOTS: dict[str, InputMapping] = {
    'desk': InputMapping(
        {f'{a}_{k}': input_topic(a, k) for a in ARMS for k in KINDS}, 0.0, 1.0, 'desk'
    ),
    'dvrk': InputMapping(
        {
            'left_pose': 'PSM2/measured_cp',
            'left_gripper': 'PSM2/jaw/measured_js',
            'right_pose': 'PSM1/measured_cp',
            'right_gripper': 'PSM1/jaw/measured_js',
        },
        0.0,
        1.0,
        'dvrk',
    ),
    'taurus': InputMapping(
        {
            'left_pose': 'taurus/left/tool_pose',
            'left_gripper': 'taurus/left/gripper',
            'right_pose': 'taurus/right/tool_pose',
            'right_gripper': 'taurus/right/gripper',
        },
        30.0,
        100.0,
        'taurus',
    ),
}
DEFAULT_ROBOT = 'desk'
# The model a robot of the table is deployed with when none is named (a file of the package's
# models/ folder); a robot without one gets the node's default, the shipped YuMi model
ROBOT_MODELS: dict[str, str] = {'taurus': 'taurus_online.json'}


def launch_gripper_range(robot: str) -> Optional[tuple[float, float]]:
    """Return the gripper range ``robot:=`` sets on the node: the row's, unless it is 0 .. 1.

    0 .. 1 is the node's own default, which a model trained from bags may replace with its own.
    """
    row = ROBOTS[robot]
    range_ = (float(row.gripper_closed), float(row.gripper_open))
    return None if range_ == (0.0, 1.0) else range_
