"""Start, spin and stop a node the same way in every executable of the cell."""

from __future__ import annotations

from collections.abc import Callable
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from dualarm_control.nodes.parameters import STARTUP_PARAMETER_ERRORS


def run_node(make_node: Callable[[], Node], name: str, args=None) -> None:
    """Run ``make_node()`` until Ctrl-C / SIGTERM; exit 2 naming a bad parameter at start.

    Ctrl-C racing the executor can raise from inside rclpy (an RCLError 'context is
    invalid' from a callback still publishing, or a RuntimeError from take_message): when
    the context goes down within 0.5 s of such an error, it was the shutdown, not a fault,
    and the exit stays clean; otherwise the error is raised.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except STARTUP_PARAMETER_ERRORS as error:
        rclpy.logging.get_logger(name).fatal(str(error))
        rclpy.try_shutdown()
        sys.exit(2)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:                   # noqa: BLE001 - re-raised unless shutting down
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            time.sleep(0.01)
        if rclpy.ok():
            raise
    finally:
        on_shutdown = getattr(node, 'on_shutdown', None)
        if on_shutdown is not None:
            on_shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
