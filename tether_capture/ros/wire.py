"""The lockstep hot path's messages as serialized bytes.

Building a TetherState with rclpy's checked setters and serializing it costs more than the
step itself; so does decoding it again in every in-process reader. Here the messages a step
publishes (TetherState, /clock, StepAck, TensionCommand, LengthCommand) are written straight
as CDR (little-endian, the layout rmw gives them: the encapsulation header, then each field at
its natural alignment counted from the end of that header, padding bytes zero) by one
``struct`` call each (TetherState's layout and the values it takes from a core state are read
from TetherState.msg through core/msgdefs.py: a field added there is written here), and the in-process readers that are wired to the dynamics node
(guards.wire) take the dynamics node's own state object instead of decoding its bytes.
The bytes are those ``rclpy.serialization.serialize_message`` gives for the same message
(test_golden_stream.py::test_packed_messages_are_rclpys_bytes checks every one against it, and
the golden stream the whole run). Unit-free copying only, as in convert.py.
"""
from __future__ import annotations

import struct
from collections import namedtuple

from . import environment  # noqa: F401  (before rclpy)
from rclpy.serialization import deserialize_message

from ..core import msgdefs
from .convert import FRAME_ID

_ENCAPSULATION = b"\x00\x01\x00\x00"   # CDR, little endian, no options


def _cdr_string(text: str) -> bytes:
    raw = text.encode("utf-8") + b"\x00"
    return struct.pack("<I", len(raw)) + raw


_FRAME = _cdr_string(FRAME_ID)
_HEADER_END = 8 + len(_FRAME)               # body offset after header.stamp and header.frame_id
_PAD_TO_U64 = (-_HEADER_END) % 8            # the step (uint64) that follows every header here
_BODY_AT_STEP = _HEADER_END + _PAD_TO_U64


def _fmt(after_header: str) -> struct.Struct:
    return struct.Struct(f"<4siI{len(_FRAME)}s{_PAD_TO_U64}x" + after_header)


# CDR of each primitive: (struct code, size = alignment)
_PRIMITIVES = {"float64": ("d", 8), "uint64": ("Q", 8), "int64": ("q", 8), "float32": ("f", 4),
               "uint32": ("I", 4), "int32": ("i", 4), "uint16": ("H", 2), "int16": ("h", 2),
               "uint8": ("B", 1), "int8": ("b", 1), "bool": ("B", 1), "byte": ("B", 1), "char": ("B", 1)}
_LENGTH_MODES = msgdefs.constants("TetherState", "LENGTH_MODE_")
LENGTH_MODE_RIGID, LENGTH_MODE_TENSION = _LENGTH_MODES["LENGTH_MODE_RIGID"], _LENGTH_MODES["LENGTH_MODE_TENSION"]


def _packer(message: str):
    """(struct format after the header, value expressions of a core state ``s``) of ``message``,
    laid out from its .msg file (core/msgdefs.py; the header is the one written by _fmt): every
    primitive at its natural alignment, nested messages flattened in place."""
    fmt, exprs = [], []
    at = _HEADER_END

    def walk(kind, holder):
        nonlocal at
        for ftype, name in msgdefs.message_fields(kind):
            if ftype == msgdefs.HEADER:
                continue
            attr, typ = msgdefs.state_attribute(ftype, name)
            if ftype == msgdefs.VECTOR3:
                for i, (vtype, _) in enumerate(msgdefs.VECTOR3_FIELDS):
                    add(vtype, f"{holder}.{attr}[{i}]")
            elif typ is None:
                walk(ftype, f"{holder}.{attr}")
            elif name in msgdefs.STATE_ALIASES:
                add(ftype, f"_LENGTH_MODE[bool({holder}.{attr})]")
            else:
                add(ftype, f"bool({holder}.{attr})" if ftype == "bool" else f"{holder}.{attr}")

    def add(ftype, expr):
        nonlocal at
        code, size = _PRIMITIVES[ftype]
        pad = (-at) % size
        fmt.append(f"{pad}x{code}" if pad else code)
        exprs.append(expr)
        at += pad + size

    walk(message, "s")
    return "".join(fmt), exprs


_STATE_AFTER_HEADER, _STATE_VALUES = _packer("TetherState")
_STATE = struct.Struct(f"<4siI{len(_FRAME)}s" + _STATE_AFTER_HEADER)
_LENGTH_MODE = (LENGTH_MODE_RIGID, LENGTH_MODE_TENSION)
_CLOCK = struct.Struct("<4siI")
_LENGTH = _fmt("Qd")
# TensionCommand: step, tension, saturated, (pad to 8), unsaturated, length_command, k1, k2, min, max
_TENSION = _fmt(f"QdB{(-(_BODY_AT_STEP + 17)) % 8}x6d")
_ACK_HEAD = _fmt("Q")


# What the dynamics node reads of an in-process answer delivered directly (guards.wire)
Ack = namedtuple("Ack", "step participant")
Tension = namedtuple("Tension", "step tension saturated length_command")


def stamp_parts(sim_time: float) -> tuple:
    """(sec, nanosec) of a simulation time, as convert.stamp gives them."""
    ns = int(round(sim_time * 1e9))
    return ns // 1_000_000_000, ns % 1_000_000_000


# state_bytes(s): one struct call on the fields in the .msg's order, written out once at import
# (as namedtuple writes its methods) so that the hot path reads each field directly
exec(compile("def state_bytes(s):\n"
             "    sec, nsec = stamp_parts(s.sim_time)\n"
             f"    return _STATE.pack(_ENCAPSULATION, sec, nsec, _FRAME, {', '.join(_STATE_VALUES)})\n",
             __file__, "exec"))
state_bytes.__doc__ = "The serialized TetherState of a core StepState (what convert.state_msg would give)."


def clock_bytes(sim_time: float) -> bytes:
    return _CLOCK.pack(_ENCAPSULATION, *stamp_parts(sim_time))


def clock_bytes_ns(ns: int) -> bytes:
    """A /clock tick at exactly ``ns`` nanoseconds (a bag's time stamp)."""
    return _CLOCK.pack(_ENCAPSULATION, ns // 1_000_000_000, ns % 1_000_000_000)


def length_bytes(sec: int, nanosec: int, step: int, length: float) -> bytes:
    return _LENGTH.pack(_ENCAPSULATION, sec, nanosec, _FRAME, step, length)


def tension_bytes(sec: int, nanosec: int, step: int, tension: float, saturated: bool, unsaturated: float,
                  length_command: float, k1: float, k2: float, tension_min: float, tension_max: float) -> bytes:
    return _TENSION.pack(_ENCAPSULATION, sec, nanosec, _FRAME, step, tension, bool(saturated), unsaturated,
                         length_command, k1, k2, tension_min, tension_max)


def ack_bytes(sec: int, nanosec: int, step: int, participant: bytes) -> bytes:
    """``participant``: the name as _cdr_string gives it (encoded once by the caller)."""
    return _ACK_HEAD.pack(_ENCAPSULATION, sec, nanosec, _FRAME, step) + participant


cdr_string = _cdr_string
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_STEP_AND_LENGTH = struct.Struct("<Qd")


def length_fields(data: bytes):
    """(step, length) of a serialized LengthCommand, any frame_id; None when the bytes are not one."""
    try:
        if data[:4] != _ENCAPSULATION:
            return None
        n = _U32.unpack_from(data, 12)[0]
        at = 12 + n                       # body offset after the frame_id
        at += (-at) % 8
        return _STEP_AND_LENGTH.unpack_from(data, 4 + at)
    except struct.error:
        return None


def state_reader(*fields):
    """A reader of a serialized TetherState in the suite's frame that unpacks it by one struct call
    (what decoding it with rclpy costs tens of times): ``read(data)`` gives ``(sec, nanosec, *values)``
    of the named ``fields`` (named as state_bytes writes them: ``"s.step"``, ``"bool(s.released)"``,
    ``"s.payload.eccentricity"``), or None when the bytes are not such a message (another frame_id
    or layout: decode them instead)."""
    at = [4 + _STATE_VALUES.index(f) for f in fields]

    def read(data: bytes):
        v = _state_values(data)
        return None if v is None else (v[1], v[2], *[v[i] for i in at])
    return read


def _state_values(data: bytes):
    """The unpacked values of a serialized TetherState in the suite's frame (the encapsulation,
    sec, nanosec, frame_id, then _STATE_VALUES' fields), or None when the bytes are not one."""
    if not _STATE.size <= len(data) < _STATE.size + 4 or data[12:12 + len(_FRAME)] != _FRAME \
            or data[:4] != _ENCAPSULATION:
        return None
    return _STATE.unpack_from(data)


def _state_maker_source() -> str:
    """read_state's body, written out from _STATE_VALUES (each value's expression names the core
    state's attribute it was written from): the core StepState of the unpacked values."""
    top, bodies = [], {}
    for i, expr in enumerate(_STATE_VALUES):
        v = f"v[{4 + i}]"
        if expr.startswith("_LENGTH_MODE[bool(s."):
            top.append(f"{expr[len('_LENGTH_MODE[bool(s.'):-2]}={v} == {LENGTH_MODE_TENSION}")
        elif expr.startswith("bool(s."):
            top.append(f"{expr[len('bool(s.'):-1]}=bool({v})")
        elif expr.count(".") == 1:
            top.append(f"{expr[2:]}={v}")
        else:
            body, attr = expr[2:].split(".")
            name, _, index = attr.partition("[")
            fields = bodies.setdefault(body, {})
            if index:
                fields.setdefault(name, []).append(v)
            else:
                fields[name] = v
    for body, fields in bodies.items():
        args = ", ".join(f"{k}=({', '.join(v)},)" if isinstance(v, list) else f"{k}={v}" for k, v in fields.items())
        top.append(f"{body}=BodyState({args})")
    return ("def read_state(data):\n"
            "    v = _state_values(data)\n"
            "    if v is None:\n"
            "        return None\n"
            f"    return v[1], v[2], StepState(sim_time=v[1] + v[2] * 1e-9, {', '.join(top)})\n")


_read_state = None


def read_state(data: bytes):
    """``(sec, nanosec, state)`` of a serialized TetherState in the suite's frame, ``state`` the core
    StepState of its fields (its sim_time from the stamp; not the integrator's ``nondimensional``),
    read by one struct call: what a controller's law takes without rclpy's decoding, tens of times
    dearer. None when the bytes are not such a message (decode them instead)."""
    global _read_state
    if _read_state is None:
        from ..core.stepper import BodyState, StepState   # the core only where a state is read
        scope = {"_state_values": _state_values, "BodyState": BodyState, "StepState": StepState}
        exec(compile(_state_maker_source(), __file__, "exec"), scope)
        _read_state = scope["read_state"]
    return _read_state(data)


def ack_fields(data: bytes):
    """``Ack(step, participant)`` of a serialized StepAck in the suite's frame; None when the bytes
    are not such a message (decode them instead)."""
    head = _ACK_HEAD.size
    if data[:4] != _ENCAPSULATION or data[12:12 + len(_FRAME)] != _FRAME or len(data) < head + 5:
        return None
    n = _U32.unpack_from(data, head)[0]
    end = head + 4 + n
    if n < 1 or not end <= len(data) < end + 4 or data[end - 1] != 0 or any(data[end:]):
        return None
    try:
        return Ack(_U64.unpack_from(data, head - 8)[0], data[head + 4:end - 1].decode("utf-8"))
    except UnicodeDecodeError:
        return None


def tension_fields(data: bytes):
    """``Tension(step, tension, saturated, length_command)`` of a serialized TensionCommand in the
    suite's frame; None when the bytes are not such a message (decode them instead)."""
    size = _TENSION.size
    if not size <= len(data) < size + 4 or data[12:12 + len(_FRAME)] != _FRAME or data[:4] != _ENCAPSULATION:
        return None
    v = _TENSION.unpack_from(data)
    return Tension(v[4], v[5], bool(v[6]), v[8])


def decode(data: bytes, msgtype):
    """The message of raw bytes, or None when they are not one of ``msgtype`` (bytes published raw)."""
    try:
        return deserialize_message(data, msgtype)
    except Exception:     # rclpy's RMWError and whatever a crafted buffer gives
        return None


def clock_stamp(data: bytes):
    """(sec, nanosec) of a serialized /clock message; None when the bytes are not one."""
    if len(data) < 12 or data[:4] != _ENCAPSULATION:
        return None
    return _CLOCK.unpack_from(data)[1:]
