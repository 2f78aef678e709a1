# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Input and output: every robot's native files, rosbag2 bags, synthetic recordings, replay.

Readers turn DESK files into :class:`~desk_ros.core.trial.Trial` objects, bags carry them as
ROS messages (through rosbags, no ROS install needed), a lab's own bags and a person's CSV
annotations become trials too (``recordings``, ``annotation_csv``), and the offline replay
pushes a bag through the core's recognizer. It imports :mod:`desk_ros.core` and
:mod:`desk_ros.errors`, nothing of :mod:`desk_ros.ros` or :mod:`desk_ros.study`.
"""
