# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The common kinematic frame: conversions every reader and the node share.

Orientation convention: roll, pitch, yaw are the angles of
``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (extrinsic x-y-z, the ROS ``tf``
convention), unwrapped over time so that they are continuous.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    'ANGLE_COLUMNS',
    'FEATURE_CHANNELS',
    'FRAME_CHANNELS',
    'POSITION_COLUMNS',
    'angle_near',
    'common_frame',
    'matrix_from_quaternion',
    'matrix_from_rpy',
    'normalise_opening',
    'opening_from_reading',
    'quaternion_from_matrix',
    'rpy_from_matrix',
    'rpy_from_quaternion',
    'unwrap_angles',
    'wrap_near',
]

FRAME_CHANNELS = ('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'gripper')
POSITION_COLUMNS = (0, 1, 2)
ANGLE_COLUMNS = (3, 4, 5)
FEATURE_CHANNELS = tuple(f'{arm}_{c}' for arm in ('left', 'right') for c in FRAME_CHANNELS)


def rpy_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (n, 3) of rotation matrices (n, 3, 3)."""
    rot = np.asarray(rot, dtype=float)
    roll = np.arctan2(rot[:, 2, 1], rot[:, 2, 2])
    pitch = np.arcsin(np.clip(-rot[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    return np.stack([roll, pitch, yaw], axis=1)


def matrix_from_rpy(rpy: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of roll, pitch, yaw (n, 3)."""
    rpy = np.asarray(rpy, dtype=float)
    cr, sr = np.cos(rpy[:, 0]), np.sin(rpy[:, 0])
    cp, sp = np.cos(rpy[:, 1]), np.sin(rpy[:, 1])
    cy, sy = np.cos(rpy[:, 2]), np.sin(rpy[:, 2])
    rot = np.empty((len(rpy), 3, 3))
    rot[:, 0, 0] = cy * cp
    rot[:, 0, 1] = cy * sp * sr - sy * cr
    rot[:, 0, 2] = cy * sp * cr + sy * sr
    rot[:, 1, 0] = sy * cp
    rot[:, 1, 1] = sy * sp * sr + cy * cr
    rot[:, 1, 2] = sy * sp * cr - cy * sr
    rot[:, 2, 0] = -sp
    rot[:, 2, 1] = cp * sr
    rot[:, 2, 2] = cp * cr
    return rot


def matrix_from_quaternion(quat: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions (n, 4) ordered x y z w."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rot = np.empty((len(q), 3, 3))
    rot[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rot[:, 0, 1] = 2 * (x * y - z * w)
    rot[:, 0, 2] = 2 * (x * z + y * w)
    rot[:, 1, 0] = 2 * (x * y + z * w)
    rot[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rot[:, 1, 2] = 2 * (y * z - x * w)
    rot[:, 2, 0] = 2 * (x * z - y * w)
    rot[:, 2, 1] = 2 * (y * z + x * w)
    rot[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return rot


def quaternion_from_matrix(rot: np.ndarray) -> np.ndarray:
    """Convert rotation matrices (n, 3, 3) to unit quaternions (n, 4), x y z w with w >= 0."""
    rot = np.asarray(rot, dtype=float)
    # Shepperd's method on the symmetric 4x4 matrix, vectorised by taking
    # its dominant eigenvector: exact for orthonormal input, robust otherwise.
    m = rot
    k = np.empty((len(m), 4, 4))
    k[:, 0, 0] = m[:, 0, 0] - m[:, 1, 1] - m[:, 2, 2]
    k[:, 1, 1] = m[:, 1, 1] - m[:, 0, 0] - m[:, 2, 2]
    k[:, 2, 2] = m[:, 2, 2] - m[:, 0, 0] - m[:, 1, 1]
    k[:, 3, 3] = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    k[:, 0, 1] = k[:, 1, 0] = m[:, 0, 1] + m[:, 1, 0]
    k[:, 0, 2] = k[:, 2, 0] = m[:, 0, 2] + m[:, 2, 0]
    k[:, 1, 2] = k[:, 2, 1] = m[:, 1, 2] + m[:, 2, 1]
    k[:, 0, 3] = k[:, 3, 0] = m[:, 2, 1] - m[:, 1, 2]
    k[:, 1, 3] = k[:, 3, 1] = m[:, 0, 2] - m[:, 2, 0]
    k[:, 2, 3] = k[:, 3, 2] = m[:, 1, 0] - m[:, 0, 1]
    _, vecs = np.linalg.eigh(k / 3.0)
    q = vecs[:, :, -1]
    return q * np.where(q[:, 3:4] < 0, -1.0, 1.0)


def rpy_from_quaternion(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw of one quaternion (normalised first), in plain floats.

    The per-sample path of the node: the same arithmetic, in the same order, as
    ``rpy_from_matrix(matrix_from_quaternion(q))`` (bit-identical, tested), without the cost of
    numpy on one row.
    """
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = math.atan2(2 * (y * z + x * w), 1 - 2 * (x * x + y * y))
    pitch = math.asin(min(max(-(2 * (x * z - y * w)), -1.0), 1.0))
    yaw = math.atan2(2 * (x * y + z * w), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def angle_near(angle: float, reference: float) -> float:
    """``angle`` shifted by whole turns into ``reference`` +- pi (:func:`wrap_near` of one)."""
    return reference + (angle - reference + math.pi) % (2 * math.pi) - math.pi


def wrap_near(angles: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``angles`` shifted by whole turns into ``reference`` +- pi."""
    return reference + np.remainder(angles - reference + np.pi, 2 * np.pi) - np.pi


def unwrap_angles(rpy: np.ndarray) -> np.ndarray:
    """Angles (n, 3) made continuous over time (steps of more than pi removed)."""
    return np.unwrap(rpy, axis=0)


def opening_from_reading(raw: ArrayLike, closed: float, open_: float) -> np.ndarray:
    """Map a gripper reading linearly so that ``closed`` is 0 and ``open_`` is 1 (not clipped).

    A float comes back a float (the node's per-sample path), anything else an array.
    """
    values = raw if isinstance(raw, float) else np.asarray(raw, dtype=float)
    return (values - closed) / (open_ - closed)


def normalise_opening(raw: np.ndarray, closed: float, open_: float) -> tuple[np.ndarray, int]:
    """Map a gripper reading from [closed, open_] to [0, 1].

    Returns the clipped opening and how many readings lay outside the range.
    """
    opening = opening_from_reading(raw, closed, open_)
    outside = int(np.count_nonzero((opening < -1e-9) | (opening > 1 + 1e-9)))
    return np.clip(opening, 0.0, 1.0), outside


def common_frame(position: np.ndarray, rot: np.ndarray, opening: np.ndarray) -> np.ndarray:
    """Build the (n, 7) common frame from positions (m), rotations and openings."""
    rpy = unwrap_angles(rpy_from_matrix(rot))
    return np.column_stack([position, rpy, opening])
