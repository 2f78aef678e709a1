# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The study: training rows, classifiers, experiments, nested selection, segment study, report.

Offline only (scikit-learn, skl2onnx, matplotlib): what reproduces the DESK experiments and
writes the models the node loads. It may import :mod:`desk_ros.core` and :mod:`desk_ros.io`,
nothing of :mod:`desk_ros.ros`.
"""
