# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""SHA-256 of a model's files, by CPython's own implementation.

``hashlib`` loads OpenSSL (3.6 MB of the node's resident memory, where nothing else loaded it:
numpy 1.26 does) for a digest that start-up computes twice; CPython's built-in SHA-256 gives
the same digest, about 4 ms per MB slower (30 ms for the shipped model's files).
"""

from __future__ import annotations

try:
    from _sha2 import sha256 as _sha256  # CPython 3.12 and later
except ImportError:
    try:
        from _sha256 import sha256 as _sha256  # CPython 3.11
    except ImportError:  # an interpreter without them
        from hashlib import sha256 as _sha256

__all__ = ['sha256_hex']


def sha256_hex(data: bytes) -> str:
    """Return the SHA-256 of ``data`` as 64 lowercase hex digits."""
    return _sha256(data).hexdigest()
