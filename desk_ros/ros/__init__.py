# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS shell: the recognizer node and the live replay that drives it over DDS.

Thin: parameters, topics and messages around :mod:`desk_ros.core`. It may import
:mod:`desk_ros.core` and :mod:`desk_ros.io`, nothing of :mod:`desk_ros.study`.
"""
