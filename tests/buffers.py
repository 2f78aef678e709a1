# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Arrays as other processes hand them over: a test's copy in an unaligned buffer."""

import numpy as np


def unaligned(array: np.ndarray) -> np.ndarray:
    """Return a copy of ``array`` in a buffer one byte off alignment (as Dask may hand one)."""
    buffer = bytearray(array.nbytes + 1)
    moved = np.frombuffer(buffer, dtype=array.dtype, offset=1).reshape(array.shape)
    moved[...] = array
    assert not moved.flags.aligned
    return moved
