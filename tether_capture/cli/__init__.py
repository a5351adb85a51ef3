"""The ``tether-capture`` command line: parse, validate, call the core, print.

One module per command (``cli/<command>.py``): each has ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``main(args)``; a new flag is one ``add_argument``
line in that module and its use in ``main``. What several commands share
(exit statuses, the strict parser, ``--json`` output, signals, the flyby and
grid option groups) is in ``cli/_common.py``.

Every command takes ``--json`` and then prints exactly one JSON object on
stdout. Bad input prints one line ``tether-capture: error: ...`` naming the
parameter and its allowed range on stderr and exits with status 2.

Start-up: this package and the command modules import only the standard
library at load time; numpy, numba, rclpy and the analyses are imported inside
the command that needs them (``tether-capture --help`` stays fast).
"""
from __future__ import annotations

import os
import signal
import sys

from . import (arrival, bag, campaign, elastic, map, montecarlo, optimize_control, replay, report, run, search,
               simulate, size, sweep_length, threebody)
from ._common import (EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED, EXIT_NOT_STARTED, EXIT_OK,
                      Interrupted, Parser, UsageError, fail, json_safe, strict_number)

_json_safe = json_safe   # the name the tests know

__all__ = ["main", "build_parser", "COMMANDS", "COMMAND_MODULES", "EXIT_OK", "EXIT_FAILED", "EXIT_BAD_INPUT",
           "EXIT_NOT_STARTED", "EXIT_INTERRUPTED", "UsageError", "strict_number", "json_safe"]

# The order `tether-capture --help` lists them in.
COMMAND_MODULES = (arrival, simulate, size, run, bag, search, sweep_length, map, optimize_control, elastic,
                   threebody, montecarlo, campaign, report, replay)

# command name -> handler(args) -> exit status (tests replace entries)
COMMANDS = {mod.NAME: mod.main for mod in COMMAND_MODULES}


def build_parser():
    ap = Parser(prog="tether-capture", description="Tethered planetary capture: simulation, sizing, ROS 2 node suite.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=Parser)
    for mod in COMMAND_MODULES:
        mod.add_arguments(sub.add_parser(mod.NAME, help=mod.HELP))
    return ap


def leaf_commands(parser=None, words=()):
    """(command words, parser) of every command of the command line (``map contour`` is
    ("map", "contour")), read from the parser itself: what the tests generate their cases from."""
    import argparse
    parser = build_parser() if parser is None else parser
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield words, parser
        return
    for name, p in subs[0].choices.items():
        yield from leaf_commands(p, words + (name,))


def _split_ros_args(argv):
    """(the command's own arguments, everything from the first --ros-args on)."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


PATH_OPTIONS = ("out", "record", "outdir", "bag", "scenario", "case", "tension_from", "length_from", "scheduler")


def _check_paths(args):
    """An empty path (``--record ""``) means nothing: refuse it instead of silently doing nothing."""
    for name in PATH_OPTIONS:
        v = getattr(args, name, None)
        if v is not None and (not str(v).strip() or "\0" in str(v)):
            from ..core import InputError
            raise InputError(name, v, "a non-empty path" if name != "scheduler" else "a scheduler address")


def _raise_interrupted(signum, _frame):
    raise Interrupted(signum)


def _stdout_is_the_json(argv) -> None:
    """With ``--json`` stdout holds the one JSON object: what libraries write to file descriptor 1
    themselves (Fast DDS's error lines) goes to stderr instead, and Python's stdout keeps the
    real one. Only for the console script (a caller's own stdout is left alone)."""
    if "--json" not in argv:
        return
    try:
        if sys.stdout.fileno() != 1:
            return
        sys.stdout.flush()
        kept = os.dup(1)
        os.dup2(2, 1)
    except (OSError, ValueError, AttributeError):
        return
    sys.stdout = os.fdopen(kept, "w", buffering=1)


def main(argv=None) -> int:
    if argv is None:
        _stdout_is_the_json(sys.argv[1:])
    code = _main(sys.argv[1:] if argv is None else list(argv))
    if argv is None and code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
        # the console script after a signal: the outputs are closed and the JSON printed; leave
        # at once (tearing down the DDS participants and the compiled modules can take longer
        # than the stop itself)
        sys.stdout.flush()
        sys.stderr.flush()
        import multiprocessing
        for child in multiprocessing.active_children():   # search workers: never left behind
            child.terminate()
        for child in multiprocessing.active_children():
            child.join(1.0)
        os._exit(code)
    return code


def _core_error(exc, name: str) -> bool:
    """Is ``exc`` the core's error class ``name`` (InputError, IntegrationError) or a subclass? Asked
    without importing the core: ``--help`` and the light commands stay free of numpy and numba."""
    return any(c.__name__ == name and c.__module__.startswith("tether_capture.core") for c in type(exc).__mro__)


def _main(argv: list) -> int:
    want_json = "--json" in argv
    saved = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:   # a command's own handler (StopOnSignal) takes over while it runs
            saved[sig] = signal.signal(sig, _raise_interrupted)
        except ValueError:   # not the main thread (tests call main from threads too)
            pass
    try:
        ap = build_parser()
        argv, ros_args = _split_ros_args(list(argv))
        args = ap.parse_args(argv)
        if ros_args and args.command != "run":
            raise UsageError("--ros-args: only `run` passes ROS arguments to its nodes")
        args.ros_args = ros_args
        _check_paths(args)
        return int(COMMANDS[args.command](args))
    except UsageError as exc:
        return fail(f"tether-capture: error: {exc}", EXIT_BAD_INPUT, want_json)
    except (KeyboardInterrupt, Interrupted) as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        return fail(f"tether-capture: interrupted by {signal.Signals(signum).name}", 128 + signum, want_json,
                    interrupted=True)
    except OSError as exc:
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        return fail(f"tether-capture: error: cannot read or write{where}: {exc.strerror or exc}",
                    EXIT_BAD_INPUT, want_json)
    except (MemoryError, RecursionError) as exc:
        return fail(f"tether-capture: error: input too large or too deeply nested ({type(exc).__name__})",
                    EXIT_BAD_INPUT, want_json)
    except Exception as exc:   # noqa: BLE001 - the last line of defence: never a traceback
        if _core_error(exc, "InputError"):
            return fail(f"tether-capture: error: {exc}", EXIT_BAD_INPUT, want_json)
        if _core_error(exc, "IntegrationError"):
            return fail(f"tether-capture: integration failed: {exc}", EXIT_FAILED, want_json)
        if os.environ.get("TETHER_CAPTURE_DEBUG"):
            raise
        return fail(f"tether-capture: internal error (TETHER_CAPTURE_DEBUG=1 shows the traceback): "
                    f"{type(exc).__name__}: {exc}", EXIT_FAILED, want_json)
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)
