# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The core: trials, features, decoder, segments, scores, the model format, the recognizer.

Also the vocabularies of classes and the robot table of input topics. Plain Python over numpy
(and onnxruntime for the model's graph): what the node runs and what training and evaluation
compute on. It imports nothing of :mod:`desk_ros.io`, :mod:`desk_ros.ros` or
:mod:`desk_ros.study`; only :mod:`desk_ros.errors` beside it.
"""
