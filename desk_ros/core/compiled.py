# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""The package's compiled modules, or an error that says how to build them.

``_windows`` (desk_ros/core/_windows.c): the interpolation and calibration of windows, for
:mod:`desk_ros.core.features`. ``_task_filter`` (desk_ros/core/_task_filter.c): the task
decoder's forward filter per frame, for :mod:`desk_ros.core.decoder`. ``colcon build``
compiles both (setup.py). In a source checkout that was not built, importing them raises
:class:`NotBuiltError`; a program that does not catch it ends with that one line and exit 2
(a command's usage error), not an import traceback.
"""

import os
import sys

import numpy as np

__all__ = ['NotBuiltError', 'c_array']

NOT_BUILT_EXIT = 2  # desk_ros.errors.NOT_DONE: nothing done


class NotBuiltError(ImportError):
    """The compiled modules are missing: the message names the build command."""


def _say_how_to_build(kind, value, traceback, previous=sys.excepthook) -> None:
    """End a program on an uncaught :class:`NotBuiltError` with its one line and exit 2."""
    if not issubclass(kind, NotBuiltError):
        previous(kind, value, traceback)
        return
    print(f'desk_ros: {value}', file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(NOT_BUILT_EXIT)  # an excepthook cannot choose the exit status otherwise


def c_array(values, dtype: type = np.float64) -> np.ndarray:
    """``values`` as the compiled modules take them: of ``dtype``, C-contiguous and aligned.

    Copied only when they are not. An array read from a buffer at an odd offset (as a Dask
    worker hands one over) is unaligned; the compiled modules refuse it rather than misread it.
    """
    array = np.asarray(values, dtype=dtype)
    if array.ndim and array.flags.c_contiguous and array.flags.aligned:
        return array
    return np.require(np.atleast_1d(array), dtype, ('C', 'A'))


try:
    # re-exported (the `as` says so to the linters)
    from desk_ros.core import _task_filter as _task_filter
    from desk_ros.core import _windows as _windows
except ImportError as exc:  # a source checkout that was not built
    sys.excepthook = _say_how_to_build
    raise NotBuiltError(
        "desk_ros's compiled modules (desk_ros/core/_windows.c, _task_filter.c) are not built: "
        'build the package (colcon build), or in a source checkout run '
        '`python3 setup.py build_ext --inplace`'
    ) from exc
