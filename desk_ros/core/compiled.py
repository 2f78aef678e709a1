# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The package's compiled modules, or an error that says how to build them.

``_windows`` (desk_ros/core/_windows.c): the interpolation and calibration of windows, for
:mod:`desk_ros.core.features`. ``_task_filter`` (desk_ros/core/_task_filter.c): the task
decoder's forward filter per frame, for :mod:`desk_ros.core.decoder`. ``colcon build``
compiles both (setup.py).
"""

try:
    # re-exported (the `as` says so to the linters)
    from desk_ros.core import _task_filter as _task_filter
    from desk_ros.core import _windows as _windows
except ImportError as exc:  # a source checkout that was not built
    raise ImportError(
        "desk_ros's compiled modules (desk_ros/core/_windows.c, _task_filter.c) are not built: "
        'build the package (colcon build), or in a source checkout run '
        '`python3 setup.py build_ext --inplace`'
    ) from exc
