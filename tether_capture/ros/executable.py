"""main() of every node executable: rclpy.init, the node, spin, shutdown.

``-h``/``--help`` (before ``--ros-args``) prints the usage, the node's description and its
parameters, and exits 0. Anything else before ``--ros-args`` is a usage error. A params file
that is not there, ROS arguments rcl refuses (a malformed remap, a params file it cannot
parse) and a bad parameter are one line naming it and what is allowed, and exit status 2,
before anything spins. SIGINT/SIGTERM end the spin (rclpy's handlers) and exit 0.
``until_finished``: the node ends by itself (tether_dynamics, at the end of the run) and its
``exit_status`` is the process's. ``events_executor`` is the executor every node runs on, here
and in the single-process bringup (ros/bringup.py).
"""
from __future__ import annotations

import os
import sys

from . import environment  # noqa: F401  (before rclpy)

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor

from ..core import InputError

EXIT_OK = 0
EXIT_BAD_PARAMETER = 2
HELP_FLAGS = ("-h", "--help")


def events_executor(context):
    """rclpy's EventsExecutor; it enables faulthandler on sys.stderr, which must be a real file."""
    saved = sys.stderr
    try:
        sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):
        sys.stderr = sys.__stderr__
    try:
        return EventsExecutor(context=context)
    finally:
        sys.stderr = saved


def _role(make) -> str:
    return getattr(sys.modules.get(make.__module__), "ROLE", "tether_capture")


def usage(make) -> str:
    """What ``--help`` prints: the usage line, the module's description and the node's parameters."""
    role = _role(make)
    doc = (sys.modules.get(make.__module__).__doc__ or "").strip()
    lines = [f"usage: {role} [-h] [--ros-args [--params-file FILE] [-p NAME:=VALUE ...] [-r FROM:=TO ...]]",
             "", doc, "",
             "ROS arguments: --params-file FILE (a scenario file, config/scenarios/*.yaml), -p NAME:=VALUE,",
             "-r __ns:=NS, -r __node:=NAME, -r TOPIC:=OTHER (docs/interfaces.md)."]
    from ..scenario import ALL_SCHEMA, NODE_PARAMETERS
    names = NODE_PARAMETERS.get(role)
    if names:
        lines += ["", "parameters:"]
        lines += [f"  {name:28s} {ALL_SCHEMA[name].description}" for name in names]
    return "\n".join(lines)


def check_command_line(args, role: str) -> None:
    """Before rclpy.init: what precedes ``--ros-args`` (nothing but the program), and every
    ``--params-file`` given (an existing file). Raises InputError."""
    tokens = list(args)[1:]
    own = tokens[:tokens.index("--ros-args")] if "--ros-args" in tokens else tokens
    if own:
        raise InputError("arguments", " ".join(own), f"none before --ros-args ({role} --help)")
    in_ros_args = False
    for i, tok in enumerate(tokens):
        if tok == "--ros-args":
            in_ros_args = True
        elif tok == "--":
            in_ros_args = False
        elif in_ros_args and tok == "--params-file":
            path = tokens[i + 1] if i + 1 < len(tokens) else ""
            if not os.path.isfile(path):
                raise InputError("params_file", path, "an existing ROS parameters YAML file")


def _init_quietly(args) -> None:
    """rclpy.init; ROS arguments rcl refuses are an InputError naming them and rcl's reason, and
    rcl's own log lines about them (on stderr) are dropped, so that the error is one line."""
    import tempfile
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            rclpy.init(args=args)
            failure = None
        except Exception as exc:   # noqa: BLE001 - rcl's argument errors (RCLError, RCLInvalidROSArgsError)
            failure = exc
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        if failure is None:
            held.seek(0)
            text = held.read()
            if text:
                sys.stderr.flush()
                os.write(2, text)              # what rcl said on a good start goes out as it was
            return
    reason = " ".join(str(failure).split()) or type(failure).__name__
    reason = reason.split("failed to initialize rcl: ")[-1].split(". Error:")[0].split(", at /")[0]
    ros = list(args)[list(args).index("--ros-args"):] if "--ros-args" in args else list(args)[1:]
    raise InputError("--ros-args", " ".join(ros), f"arguments rcl accepts ({reason})") from None


def _error_line(role: str, text: str) -> int:
    from ..core.errors import shorten
    print(shorten(f"{role}: error: {text}", 299), file=sys.stderr, flush=True)
    return EXIT_BAD_PARAMETER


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
    role = _role(make)
    own = args[1:args.index("--ros-args")] if "--ros-args" in args else args[1:]
    if any(a in HELP_FLAGS for a in own):
        print(usage(make))
        return EXIT_OK
    try:
        check_command_line(args, role)
        _init_quietly(args)
    except InputError as exc:
        return _error_line(role, str(exc))
    node = None
    try:
        try:
            check_command_line_parameters(args)
            node = make()
        except InputError as exc:
            rclpy.logging.get_logger(role).error(f"bad parameter: {exc}")
            return EXIT_BAD_PARAMETER
        executor = events_executor(node.context)
        executor.add_node(node)
        target = _spin_target(node, until_finished)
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
                    target = _spin_target(node, until_finished)
                # many events per call (spin_once returns to this loop after every message), until
                # the node finishes; back here at least every SPIN_S
                executor.spin_until_future_complete(target, timeout_sec=SPIN_S)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        executor.shutdown()
        return node.exit_status if until_finished else 0
    finally:
        if node is not None:
            _close(node)
        rclpy.try_shutdown()


SPIN_S = 0.1


def _spin_target(node, until_finished: bool):
    """What run_node spins until: a future done when an ``until_finished`` node ends its run (the
    executable's own node: its ``on_finished`` is nobody else's), else one never done."""
    from rclpy.task import Future
    fut = Future()
    if until_finished:
        node.on_finished = lambda _node: fut.done() or fut.set_result(True)
        if node.finished:
            fut.set_result(True)
    return fut


def _close(node):
    close = getattr(node, "close", None)
    if close is not None:
        close()
    node.destroy_node()
