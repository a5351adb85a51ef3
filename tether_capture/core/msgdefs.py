"""The suite's message definitions (tether_capture_msgs/msg/*.msg), read as text.

The .msg files are the interface contract; what the core needs from them (the fault codes of
TetherState) and what the bag tools need (a message's fields) is taken from here, so that a
constant or a field is written once, in the .msg file. No ROS import: the files are read from
the installed share directory (pip or colcon) or from the checkout's msg_defs/.
"""
from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path

MSG_PACKAGE = "tether_capture_msgs"

_CONSTANT = re.compile(r"^\s*(\w+)\s+([A-Z][A-Z0-9_]*)\s*=\s*([^#]+?)\s*(?:#\s*(.*))?$")
_FIELD = re.compile(r"^\s*([\w/]+(?:\[\d*\])?)\s+([a-z][a-z0-9_]*)\b(?!\s*=)")
_INTEGER_TYPES = ("int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "byte", "char")


def msg_dirs():
    """Where the .msg files may be, in order: this prefix's share, AMENT_PREFIX_PATH's, the checkout."""
    yield Path(sys.prefix) / "share" / MSG_PACKAGE / "msg"
    for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if p:
            yield Path(p) / "share" / MSG_PACKAGE / "msg"
    yield Path(__file__).resolve().parents[2] / "msg_defs" / MSG_PACKAGE / "msg"


@lru_cache(maxsize=None)
def definition(name: str) -> str:
    """The text of ``name``.msg (``TetherState``)."""
    for d in msg_dirs():
        f = d / f"{name}.msg"
        if f.is_file():
            return f.read_text()
    raise FileNotFoundError(f"{MSG_PACKAGE}/msg/{name}.msg not found in " + ", ".join(map(str, msg_dirs())))


@lru_cache(maxsize=None)
def service_definition(name: str) -> tuple:
    """(request, response) texts of ``name``.srv (``StepSimulation``), beside the .msg files."""
    for d in msg_dirs():
        f = d.parent / "srv" / f"{name}.srv"
        if f.is_file():
            request, _, response = f.read_text().partition("\n---\n")
            return request, response
    raise FileNotFoundError(f"{MSG_PACKAGE}/srv/{name}.srv not found beside " + ", ".join(map(str, msg_dirs())))


def constants(name: str, prefix: str = "") -> dict:
    """{constant: value} of ``name``.msg whose names start with ``prefix``, in file order."""
    out = {}
    for line in definition(name).splitlines():
        m = _CONSTANT.match(line)
        if m and m.group(2).startswith(prefix):
            kind, value = m.group(1), m.group(3)
            out[m.group(2)] = int(value, 0) if kind in _INTEGER_TYPES else float(value) if "float" in kind else value
    return out


def constant_comments(name: str, prefix: str = "") -> dict:
    """{constant: its trailing comment} (what the .msg says a fault code means)."""
    out = {}
    for line in definition(name).splitlines():
        m = _CONSTANT.match(line)
        if m and m.group(2).startswith(prefix):
            out[m.group(2)] = (m.group(4) or "").strip()
    return out


def fields(name: str) -> list:
    """[(type, field)] of ``name``.msg in order, constants left out."""
    out = []
    for line in definition(name).splitlines():
        line = line.split("#", 1)[0]
        if "=" in line:
            continue
        m = _FIELD.match(line)
        if m:
            out.append((m.group(1), m.group(2)))
    return out


# --- a message as a core state holds it ----------------------------------------------------------
# A core state (core/stepper.StepState, core/stepper.BodyState) holds a message's fields under their
# own names, with these exceptions: a std_msgs/Header is the simulation time (header.stamp; the frame
# is the one frame, ros/convert.FRAME_ID), TetherState's length_mode (LENGTH_MODE_*) is whether the
# tension is controlled, and a geometry_msgs/Vector3 is a tuple (x, y, z).
HEADER = "std_msgs/Header"
VECTOR3 = "geometry_msgs/Vector3"
VECTOR3_FIELDS = (("float64", "x"), ("float64", "y"), ("float64", "z"))
STATE_ALIASES = {"length_mode": "tension_controlled"}
HEADER_ATTRIBUTE = "sim_time"
PRIMITIVE_TYPES = {"float64": float, "float32": float, "bool": bool, "string": str,
                   **dict.fromkeys(_INTEGER_TYPES, int)}


def message_fields(kind: str) -> list:
    """[(type, field)] of a message type a suite message holds: the suite's own (its .msg file), or
    a geometry_msgs/Vector3."""
    if kind in (VECTOR3, "Vector3"):
        return list(VECTOR3_FIELDS)
    return fields(kind.rsplit("/", 1)[-1])


def state_attribute(kind: str, name: str) -> tuple:
    """(attribute, python type or None for a nested message) under which a core state holds
    field ``name`` of type ``kind``."""
    if kind == HEADER:
        return HEADER_ATTRIBUTE, float
    if name in STATE_ALIASES:
        return STATE_ALIASES[name], bool
    if kind == VECTOR3:
        return name, tuple
    return name, PRIMITIVE_TYPES.get(kind)
