# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""One bag replayed through the recognizer and scored: offline in this process, live, or both.

Offline pushes the bag through the core (:func:`desk_ros.io.evaluation.offline_run`); live
starts the installed node and publishes the bag to it over DDS
(:func:`desk_ros.ros.live.live_replay`, imported only for a live run: an offline evaluation
needs no rclpy); both compares the two.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Callable, Literal, Optional

from desk_ros.core.confirmed import DEFAULT_LAG_S
from desk_ros.core.inputs import ROBOTS, InputMapping
from desk_ros.core.labelling import SegmentSource
from desk_ros.core.model import read_manifest
from desk_ros.core.reorder import DEFAULT_REORDER_S
from desk_ros.errors import DeskError
from desk_ros.io.bag import read_bag
from desk_ros.io.evaluation import (
    BagEvaluation,
    compare,
    compare_events,
    duration,
    live_run,
    offline_run,
)
from desk_ros.io.recordings import annotation_file, recording_annotations
from desk_ros.io.replay_status import ReplayStatus

__all__ = ['MODES', 'Mode', 'evaluate_bag', 'model_mapping']

# offline: through the core in this process; live: through the installed node over DDS
Mode = Literal['offline', 'live', 'both']
MODES: tuple[Mode, ...] = ('offline', 'live', 'both')


def model_mapping(model: Path) -> InputMapping:
    """Return the input mapping a model was trained with (the node's own topics if none)."""
    return read_manifest(model).inputs or ROBOTS['desk']


def evaluate_bag(
    path: Path,
    model: Path,
    mode: Mode,
    *,
    speed: float = 1.0,
    domain_id: Optional[int] = None,
    mapping: Optional[InputMapping] = None,
    launch: bool = False,
    on_status: Optional[Callable[[ReplayStatus], None]] = None,
    lag_s: float = DEFAULT_LAG_S,
    segments_from: SegmentSource = 'causal',
    reorder_allowance_s: float = DEFAULT_REORDER_S,
) -> BagEvaluation:
    """Score one bag in ``mode``; ``both`` also compares the two runs.

    The annotations are the CSV beside the bag (``<bag>.csv``) if there is one, else the bag's
    own ``/desk/annotations``, as ``train`` reads them.

    ``mapping``: where the bag's inputs are (default: the model's); the live node is given
    it unless it is the model's own. ``launch``: start the node with ``ros2 launch`` and the
    mapping's robot, as on a robot. ``on_status``: the live replay's view (see
    :func:`desk_ros.ros.live.live_replay`). ``lag_s``: how far back both runs confirm labels
    (the node's parameter ``lag``); ``segments_from``: which labels the segment events of both
    follow (the node's parameter); ``reorder_allowance_s``: within how much both take the
    messages in stamp order (the node's ``reorder_allowance``).
    """
    trained = model_mapping(model)
    mapping = mapping or trained
    contents = read_bag(path, mapping)
    # the CSV beside the bag, else its own /desk/annotations: what train reads
    contents = replace(contents, annotations=recording_annotations(path, contents))
    classes = read_manifest(model).classes
    if not contents.segments:
        raise DeskError(
            f'{path}: nothing to score against: the bag has no /desk/annotations messages and '
            f'no {annotation_file(path).name} beside it'
        )
    segments = contents.labelled(classes, path)
    result = BagEvaluation(Path(path), segments, classes, duration(contents), lag_s=lag_s)
    if mode in ('offline', 'both'):
        result.offline = offline_run(
            contents,
            model,
            segments,
            lag_s=lag_s,
            segments_from=segments_from,
            reorder_allowance_s=reorder_allowance_s,
        )
    if mode in ('live', 'both'):
        from desk_ros.ros.live import live_replay  # rclpy: live runs only

        # the launch file sets a robot row's topics and gripper range itself
        launched = launch and mapping.robot and mapping == ROBOTS.get(mapping.robot)
        parameters = _node_parameters(
            mapping,
            trained=mapping if launched else trained,
            lag_s=lag_s,
            segments_from=segments_from,
            reorder_allowance_s=reorder_allowance_s,
        )
        replayed = live_replay(
            contents,
            model,
            speed=speed,
            domain_id=domain_id,
            parameters=parameters or None,
            launch_robot=(mapping.robot or None) if launch else None,
            on_status=on_status,
        )
        result.live = live_run(replayed, segments, classes)
    if mode == 'both':
        _compare_runs(result)
    return result


def _node_parameters(
    mapping: InputMapping,
    *,
    trained: InputMapping,
    lag_s: float,
    segments_from: SegmentSource,
    reorder_allowance_s: float,
) -> dict[str, object]:
    """Return the parameters the live node needs beyond its defaults for this evaluation."""
    parameters = {} if mapping == trained else mapping.node_parameters()
    if lag_s != DEFAULT_LAG_S:
        parameters['lag'] = float(lag_s)
    if segments_from != 'causal':
        parameters['segments_from'] = segments_from
    if reorder_allowance_s != DEFAULT_REORDER_S:
        parameters['reorder_allowance'] = float(reorder_allowance_s)
    return parameters


def _compare_runs(result: BagEvaluation) -> None:
    """Say how far the offline and the live run agree: labels, confirmed labels, events."""
    result.agreement = compare(result.offline.frames, result.live.result)
    if result.offline.confirmed_scores is not None:
        result.confirmed_agreement = compare(
            result.offline.frames, result.live.result, confirmed=True
        )
    result.event_agreement = compare_events(
        result.offline.frames.events, result.live.result.events
    )
