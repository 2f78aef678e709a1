# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The command-line options that map a bag's topics onto the recognizer's inputs.

``train``, ``evaluate`` and ``annotate`` take them alike: ``--robot`` (a row of the robot
table), ``--topic INPUT=TOPIC`` (repeatable) and ``--gripper-range CLOSED OPEN``.
"""

from __future__ import annotations

import argparse
from typing import Optional

from desk_ros.core.inputs import INPUTS, ROBOTS, InputMapping, parse_topic_option
from desk_ros.io.sources import input_mapping


def topic_option(text: str) -> tuple[str, str]:
    """``--topic`` text, e.g. ``left_pose=/arm_l/measured_cp``, as (input, topic)."""
    try:
        return parse_topic_option(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_mapping_options(
    parser: argparse.ArgumentParser, *, robot_help: Optional[str], default: str
) -> None:
    """Add ``--topic`` and ``--gripper-range`` (and ``--robot``, unless ``robot_help`` is None).

    ``default`` says where the mapping comes from when none is given.
    """
    if robot_help is not None:
        parser.add_argument('--robot', choices=sorted(ROBOTS), help=robot_help)
    parser.add_argument(
        '--topic',
        dest='topics',
        type=topic_option,
        action='append',
        default=[],
        metavar='INPUT=TOPIC',
        help=f'the topic of one input ({", ".join(INPUTS)}), e.g. '
        f"left_pose=/arm_l/measured_cp, beside --robot's (default: {default})",
    )
    parser.add_argument(
        '--gripper-range',
        type=float,
        nargs=2,
        metavar=('CLOSED', 'OPEN'),
        help=f'position[0] of a closed and an open gripper (default: {default})',
    )


def mapping_from(
    args: argparse.Namespace, base: Optional[InputMapping] = None
) -> Optional[InputMapping]:
    """Return the mapping the options ask for, on top of ``base``; None if none was given."""
    robot = getattr(args, 'robot', None)
    if robot is None and not args.topics and args.gripper_range is None:
        return None
    return input_mapping(
        robot, topics=dict(args.topics), gripper_range=args.gripper_range, base=base
    )
