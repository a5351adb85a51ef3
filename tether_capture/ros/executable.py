"""main() of every node executable: rclpy.init, the node, spin, shutdown.

A bad parameter is one ERROR log line naming it and its allowed range, and exit
status 2, before anything spins. SIGINT/SIGTERM end the spin (rclpy's handlers)
and exit 0. ``until_finished``: the node ends by itself (tether_dynamics, at the end
of the run) and its ``exit_status`` is the process's.
"""
from __future__ import annotations

import sys

from . import environment  # noqa: F401  (before rclpy)

import rclpy
from rclpy.executors import ExternalShutdownException

from ..core import InputError

EXIT_BAD_PARAMETER = 2


def run_node(make, args=None, *, until_finished: bool = False, successor=None) -> int:
    """Run the node ``make()`` builds; returns the exit status (the console scripts exit with it).
    ``successor(node)``: when an ``until_finished`` node has finished, what builds the node that
    takes its place once it is gone (tether_dynamics after LoadWorld), or None to end."""
    rclpy.init(args=sys.argv if args is None else args)
    node = None
    try:
        try:
            node = make()
        except InputError as exc:
            role = getattr(sys.modules.get(make.__module__), "ROLE", "tether_capture")
            rclpy.logging.get_logger(role).error(f"bad parameter: {exc}")
            return EXIT_BAD_PARAMETER
        from .bringup import events_executor
        executor = events_executor(node.context)
        executor.add_node(node)
        try:
            while rclpy.ok(context=node.context):
                if until_finished and node.finished:
                    build = successor(node) if successor is not None else None
                    if build is None:
                        break
                    executor.remove_node(node)
                    _close(node)
                    node = None
                    node = build()
                    executor.add_node(node)
                executor.spin_once(timeout_sec=0.1)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        executor.shutdown()
        return node.exit_status if until_finished else 0
    finally:
        if node is not None:
            _close(node)
        rclpy.try_shutdown()


def _close(node):
    close = getattr(node, "close", None)
    if close is not None:
        close()
    node.destroy_node()
