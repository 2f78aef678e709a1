# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The error type of desk_ros: bad input or a request that cannot be met, said in plain words.

Library code raises :class:`DeskError` through its layer's subclass (``desk_ros.core.errors``:
``CoreError``, ``ModelError`` for model files; ``desk_ros.io.errors``: ``InputError``,
``DeskFormatError`` for unreadable files; ``desk_ros.study.errors``: ``StudyError``;
``desk_ros.ros.errors``: ``NodeError``); each
command's ``main()`` maps it to an exit code in one place and prints its message, never a
traceback. Exit codes of every command: 0 done, 1 done in part (some input
skipped or failed, each named), 2 nothing done (bad input or arguments); 130 and 143 stopped
by Ctrl-C or SIGTERM (``desk_ros.io.stopping``).
"""

from __future__ import annotations

DONE, PARTLY_DONE, NOT_DONE = 0, 1, 2
INTERRUPTED, TERMINATED = 130, 143  # 128 + SIGINT, 128 + SIGTERM


class DeskError(ValueError):
    """Input or a request desk_ros cannot use; the message names the file, line or field."""
