# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Online surgeme recognition from robot kinematics, after the DESK study.

Layers, each importing only those before it: :mod:`desk_ros.core` (plain Python the node runs),
:mod:`desk_ros.io` (files, bags, replay), :mod:`desk_ros.ros` (the node and live replay) and
:mod:`desk_ros.study` (training and experiments; never imported by the node). The modules at
this level are the command lines (``convert``, ``evaluate``, ``train``, ``pipeline``,
``generate``) and what every layer shares: :mod:`desk_ros.errors`.
"""
