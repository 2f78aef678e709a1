# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The recognizer node's parameters: name, default, meaning, range, read-only or settable.

One table (:data:`PARAMETERS`) gives the node its declarations (:func:`declare_parameters`),
``recognizer --help`` its text (:func:`usage`) and the docs their list; a model trained from a
lab's bags sets the defaults of its topics and gripper range (:func:`model_defaults`); the
recognizer takes them under its own names (:data:`RECOGNIZER_KEYWORDS`, the one place they are
mapped).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Optional

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
)
from rclpy.node import Node

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.inputs import input_topic
from desk_ros.core.manifest import Manifest
from desk_ros.core.model import ModelError, RecognitionModel, default_model_path, load_model
from desk_ros.core.recognizer_status import INPUT_KINDS
from desk_ros.core.reorder import DEFAULT_REORDER_S
from desk_ros.core.trial import ARMS
from desk_ros.ros.errors import NodeError

__all__ = [
    'PARAMETERS',
    'RECOGNIZER_KEYWORDS',
    'NodeParameter',
    'declare_parameters',
    'model_defaults',
    'recognizer_options',
    'usage',
]


@dataclass(frozen=True)
class NodeParameter:
    """One parameter: its default, meaning, whether it can change while the node runs, range."""

    name: str
    default: Any
    description: str
    read_only: bool = True
    low: Optional[float] = None
    high: Optional[float] = None

    def descriptor(self) -> ParameterDescriptor:
        text = self.description + (
            ' (read-only: fixed at start)' if self.read_only else ' (can be set at run time)'
        )
        descriptor = ParameterDescriptor(description=text, read_only=self.read_only)
        if isinstance(self.default, float):
            descriptor.type = ParameterType.PARAMETER_DOUBLE
            if self.low is not None:
                descriptor.floating_point_range = [
                    FloatingPointRange(from_value=self.low, to_value=self.high)
                ]
        elif isinstance(self.default, int) and not isinstance(self.default, bool):
            descriptor.type = ParameterType.PARAMETER_INTEGER
            if self.low is not None:
                descriptor.integer_range = [
                    IntegerRange(from_value=int(self.low), to_value=int(self.high))
                ]
        return descriptor


PARAMETERS = (
    (
        NodeParameter(
            'model',
            str(default_model_path()),
            'manifest (.json) of an online model; its ONNX graph lies beside it',
        ),
        NodeParameter(
            'window_seconds',
            0.0,
            "window length; 0 takes the model's, another value must equal it",
            True,
            0.0,
            30.0,
        ),
        NodeParameter(
            'decode',
            True,
            'publish task-decoded labels on ~/surgeme when the model has a task model (the '
            "classifier's own label is always on ~/surgeme_raw)",
        ),
        NodeParameter(
            'confidence_gate',
            False,
            "hold ~/surgeme and the segments until another surgeme's probability reaches the "
            "model's per-class threshold (chosen on training folds; the model must carry them)",
        ),
        NodeParameter(
            'lag',
            DEFAULT_LAG_S,
            'seconds the confirmed labels wait: ~/surgeme_confirmed carries the frame this '
            'long back, smoothed under the task model by every frame since (needs decoding; '
            '0 turns it off)',
            True,
            0.0,
            5.0,
        ),
        NodeParameter(
            'segments_from',
            'causal',
            "which labels ~/segment_events follow: 'causal' (at once) or 'confirmed' (lag "
            'seconds later, surer boundaries; needs a lag above 0 and decoding)',
            True,
        ),
        NodeParameter(
            'trigger',
            'reference',
            "'reference': classify at every reference-arm pose; 'rate': the newest window "
            'at rate_hz, once per window',
        ),
        NodeParameter(
            'rate_hz', 30.0, 'classification rate when trigger is rate', False, 0.1, 1000.0
        ),
        NodeParameter(
            'staleness_limit',
            0.5,
            'an input whose newest sample is older than this (s) stops the labels; '
            'raising it empties the window',
            False,
            0.01,
            10.0,
        ),
        NodeParameter(
            'max_rate_hz',
            1000.0,
            'highest input rate the window buffers are sized for',
            True,
            1.0,
            10000.0,
        ),
        NodeParameter(
            'diagnostics_period',
            1.0,
            'seconds between /diagnostics messages (warnings count this period)',
            False,
            0.1,
            60.0,
        ),
        NodeParameter(
            'input_depth',
            50,
            'queue depth of the four sensor-data subscriptions (50 ms at 1 kHz): a burst beyond '
            "it is lost (and counted from the publisher's sequence numbers); the node takes "
            'all that waits at each wake-up, so a deeper queue holds older messages only while '
            'the node is behind',
            True,
            1,
            1000,
        ),
        NodeParameter(
            'reorder_allowance',
            DEFAULT_REORDER_S,
            'seconds within which messages of the four inputs are put back in stamp order '
            '(DDS delivers different writers in an order of its own): each is held until a '
            'message this much newer arrives or it has waited this long; 0 takes them as '
            'they arrive',
            True,
            0.0,
            0.1,
        ),
        NodeParameter(
            'gripper_closed',
            0.0,
            "position[0] of a closed gripper (default: the model's recordings', if it has them)",
            False,
            -1000.0,
            1000.0,
        ),
        NodeParameter(
            'gripper_open',
            1.0,
            "position[0] of an open gripper (default: the model's recordings', if it has them)",
            False,
            -1000.0,
            1000.0,
        ),
    )
    + tuple(
        NodeParameter(
            f'{arm}_{kind}_topic',
            input_topic(arm, kind),
            f"{arm} arm {kind} input, resolved in the node's namespace (default: the topic "
            "the model's recordings had, if it has them; remap it instead, or set it at start)",
        )
        for arm in ARMS
        for kind in INPUT_KINDS
    )
    + (
        NodeParameter(
            'hardware_id',
            '',
            "hardware_id of the node's diagnostics: the robot it watches (default: the node's "
            "namespace, or 'none' in the root namespace)",
        ),
    )
)


# the parameters the recognizer takes as they are, each under its keyword of
# core/recognizer.OnlineRecognizer (the gripper range and decoding below)
RECOGNIZER_KEYWORDS = {
    'staleness_limit': 'staleness_limit_s',
    'trigger': 'trigger',
    'max_rate_hz': 'max_rate_hz',
    'confidence_gate': 'gate',
    'lag': 'lag_s',
    'segments_from': 'segments_from',
}


def recognizer_options(value: Callable[[str], Any]) -> dict[str, Any]:
    """Return the OnlineRecognizer's keyword arguments from the parameters' ``value(name)``."""
    options = {keyword: value(name) for name, keyword in RECOGNIZER_KEYWORDS.items()}
    options['gripper_range'] = (value('gripper_closed'), value('gripper_open'))
    # decode: whenever the model has a task model
    options['decode'] = None if value('decode') else False
    return options


def declare_parameters(node: Node) -> RecognitionModel:
    """Declare every parameter on ``node`` (the model's defaults in) and load the model.

    Raises:
        ModelError: no such model, or one of other windows than ``window_seconds`` asks for.
        NodeError: the read-only ``classes`` set to other than the model's.
    """

    def value(name: str) -> Any:
        return node.get_parameter(name).value

    model_parameter, *others = PARAMETERS
    node.declare_parameter(
        model_parameter.name, model_parameter.default, model_parameter.descriptor()
    )
    model = load_model(value('model'), row_kind='online')
    defaults = model_defaults(model.manifest)
    for parameter in others:
        node.declare_parameter(
            parameter.name,
            defaults.get(parameter.name, parameter.default),
            parameter.descriptor(),
        )
    window = value('window_seconds')
    if window and abs(window - model.spec.window_seconds) > 1e-9:
        raise ModelError(
            f'{value("model")}: the model was trained on {model.spec.window_seconds:g} '
            f's windows, window_seconds asks for {window:g} s'
        )
    classes = list(model.classes)
    description = "class order of ~/surgeme_probabilities (the model's)"
    node.declare_parameter(
        'classes', classes, ParameterDescriptor(description=description, read_only=True)
    )
    if list(value('classes')) != classes:
        raise NodeError(
            f"classes is read-only, the model's: {','.join(classes)}; the parameters "
            f'set {",".join(map(str, value("classes")))} (remove it from the params file)'
        )
    return model


def model_defaults(manifest: Manifest) -> dict[str, object]:
    """Return the parameter defaults a model sets: the topics and gripper range it was trained on.

    A model trained from a lab's bags records where its inputs were; one trained from DESK
    files records nothing, and the node's own defaults stand.
    """
    return {} if manifest.inputs is None else manifest.inputs.node_parameters()


def usage() -> str:
    """Return what ``recognizer --help`` prints: how to run it and every parameter."""
    lines = [
        'usage: ros2 run desk_ros recognizer [--ros-args -p NAME:=VALUE ... -r FROM:=TO ...]',
        '',
        "Online surgeme recognition: subscribes to both arms' pose (geometry_msgs/PoseStamped)",
        'and gripper (sensor_msgs/JointState), publishes ~/surgeme, ~/surgeme_estimate,',
        '~/surgeme_confirmed (the frame lag seconds back), ~/surgeme_probabilities,',
        '~/surgeme_raw, ~/segment_events (JSON, README: Segment events), ~/surgeme_stamped',
        '(deprecated) and /diagnostics.',
        'Exit codes: 0 done, 2 bad parameters or model.',
        '',
        'parameters:',
    ]
    for s in PARAMETERS:
        bounds = f' [{s.low:g}, {s.high:g}]' if s.low is not None else ''
        lines.append(
            f'  {s.name} (default {s.default!r}{bounds}{", read-only" if s.read_only else ""})'
        )
        lines.append(f'      {s.description}')
    return '\n'.join(lines)
