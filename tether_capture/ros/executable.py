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


def check_command_line_parameters(args) -> None:
    """Every ``-p name:=value`` of ``args``' --ros-args sections that names a parameter of the
    suite, checked as the node would check it (InputError). rcl drops an override whose type
    differs from the params file's value for that name, so without this a mistyped
    ``-p step_s:=fast`` beside ``--params-file`` ran silently with the file's value."""
    import yaml

    from ..scenario import ALL_SCHEMA, check_value
    in_ros_args = False
    tokens = list(args)
    for i, tok in enumerate(tokens):
        if tok == "--ros-args":
            in_ros_args = True
        elif tok == "--":
            in_ros_args = False
        elif in_ros_args and tok in ("-p", "--param") and i + 1 < len(tokens) and ":=" in tokens[i + 1]:
            name, _, text = tokens[i + 1].partition(":=")
            if name not in ALL_SCHEMA:
                continue
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError:
                value = text
            check_value(name, value)


def run_node(make, args=None, *, until_finished: bool = False, successor=None) -> int:
    """Run the node ``make()`` builds; returns the exit status (the console scripts exit with it).
    ``successor(node)``: when an ``until_finished`` node has finished, what builds the node that
    takes its place once it is gone (tether_dynamics after LoadWorld), or None to end."""
    args = sys.argv if args is None else args
    rclpy.init(args=args)
    node = None
    try:
        try:
            check_command_line_parameters(args)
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
