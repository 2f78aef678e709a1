"""Offline replay: a bag's messages pushed through the OnlineRecognizer as fast as it goes."""
from __future__ import annotations

import numpy as np

from desk_ros.bag import BagContents
from desk_ros.recognizer import OnlineRecognizer


def replay(contents: BagContents, recognizer: OnlineRecognizer) -> tuple[np.ndarray, np.ndarray]:
    """Stamps and predicted class indices of every recognition, in log order."""
    stamps, labels = [], []
    for msg in contents.messages:
        if msg.kind == 'gripper':
            recognizer.push_gripper(msg.arm, msg.stamp, msg.values[0])
            continue
        result = recognizer.push_pose(msg.arm, msg.stamp, msg.values[:3], msg.values[3:])
        if result is not None:
            stamps.append(result.stamp)
            labels.append(result.index)
    return np.asarray(stamps), np.asarray(labels, dtype=np.int64)
