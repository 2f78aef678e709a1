# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""Message type support without ROS's message generator in the process.

The first message type an rclpy node uses imports ``rosidl_generator_py`` for its
``import_type_support``. That package's ``__init__`` also imports the *generator* (the code
that writes Python message classes at build time: the IDL parser, ``lark``, and through it
OpenSSL), about 7 MB of resident memory that a running node never uses. The ``__init__``
already runs without it when the generator cannot be imported (it logs that at debug level);
:func:`leave_out_message_generator` makes that so for this process.
"""

from __future__ import annotations

import sys

__all__ = ['GENERATOR_MODULE', 'leave_out_message_generator']

GENERATOR_MODULE = 'rosidl_generator_py.generate_py_impl'


def leave_out_message_generator() -> None:
    """Have ``rosidl_generator_py`` load without its generator; call before any node exists.

    Importing the generator by name afterwards raises ImportError. Nothing changes where
    ``rosidl_generator_py`` is imported already.
    """
    if 'rosidl_generator_py' not in sys.modules:
        sys.modules.setdefault(GENERATOR_MODULE, None)  # None: "cannot be imported"
