# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
"""``ros2 run desk_ros recognizer``: the live node (:mod:`desk_ros.ros.node`) as a program.

Spins until Ctrl-C or SIGTERM and shuts down cleanly; exit 2 naming what was bad (a ROS
argument, a parameter, the model).
"""

from __future__ import annotations

import gc
import re
import sys
from typing import Optional

import rclpy
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

from desk_ros.errors import DONE, NOT_DONE, DeskError
from desk_ros.ros.node import RecognizerNode
from desk_ros.ros.parameters import usage
from desk_ros.ros.parent import stop_with_ros2_parent
from desk_ros.ros.stop import StopRequest, spin_until_stopped
from desk_ros.ros.type_support import leave_out_message_generator

__all__ = ['main', 'ros_argument_problem']


def ros_argument_problem(exc: Exception) -> str:
    """Return rcl's complaint about the command line without its source location."""
    return re.sub(r'(,? at /\S+)+$', '', str(exc).strip())


def main(args: Optional[list[str]] = None) -> int:
    """Set up, spin until Ctrl-C or SIGTERM, shut down cleanly; exit 2 naming what was bad."""
    try:
        own = remove_ros_args(args if args is not None else sys.argv)[1:]
    except RuntimeError as exc:  # rcl's RCLInvalidROSArgsError: a rule, params file or level
        print(f'recognizer: bad ROS arguments: {ros_argument_problem(exc)}', file=sys.stderr)
        return NOT_DONE
    if any(a in ('-h', '--help') for a in own):
        print(usage())
        return DONE
    if own:
        print(
            f'recognizer: unexpected arguments {own} (parameters go after --ros-args; see --help)',
            file=sys.stderr,
        )
        return NOT_DONE
    leave_out_message_generator()  # ~7 MB that a running node never uses
    node, stop = None, StopRequest()
    try:
        # Ctrl-C and SIGTERM (systemd, docker stop) end the spin between callbacks (ros/stop)
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        stop.install()
        stop_with_ros2_parent(stop)  # they do not pass SIGTERM on
        node = RecognizerNode()
        # the model and libraries are loaded: move them out of the cyclic collector's way so that
        # its full passes do not land inside a frame
        gc.collect()
        gc.freeze()
        spin_until_stopped(node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        if node is not None and not rclpy.ok():
            # the context was shut down from outside while a callback published
            return DONE
        print(f'recognizer: {ros_argument_problem(exc)}', file=sys.stderr)
        return NOT_DONE
    except (DeskError, ParameterException, NameValidationException) as exc:
        print(f'recognizer: {exc}', file=sys.stderr)
        return NOT_DONE
    finally:
        try:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        except KeyboardInterrupt:  # a second Ctrl-C (ros2 launch forwards one) while closing
            pass
    return DONE


if __name__ == '__main__':
    sys.exit(main())
