"""Core states <-> messages. No physics here: only unit-free copying."""
from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from tether_capture_msgs.msg import OrbitalElements, TetherState

from ..core import msgdefs

if TYPE_CHECKING:   # annotations only: the stepper's module loads numba, which a release monitor does not need
    from ..core.stepper import BodyState, StepState

FRAME_ID = "planet_inertial"


def stamp(sim_time: float) -> Time:
    ns = int(round(sim_time * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_seconds(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


@lru_cache(maxsize=None)
def _plan(kind: str) -> tuple:
    """((type, field, attribute, python type), ...) of message type ``kind``, read once."""
    return tuple((ftype, name, *msgdefs.state_attribute(ftype, name)) for ftype, name in msgdefs.message_fields(kind))


def _fill(m, s, kind: str):
    """Set message ``m``'s fields of type ``kind`` from core state ``s``, field by field in the .msg's
    order (core/msgdefs.py: the header from ``sim_time``, length_mode from ``tension_controlled``,
    nested messages in place)."""
    for ftype, name, attr, typ in _plan(kind):
        value = getattr(s, attr)
        if ftype == msgdefs.HEADER:
            m.header.stamp = stamp(value)
            m.header.frame_id = FRAME_ID
        elif ftype == msgdefs.VECTOR3:
            v = getattr(m, name)
            v.x, v.y, v.z = value
        elif typ is None:
            _fill(getattr(m, name), value, ftype)
        elif name in msgdefs.STATE_ALIASES:
            setattr(m, name, _LENGTH_MODE[bool(value)])
        else:
            setattr(m, name, value)
    return m


_LENGTH_MODE = (TetherState.LENGTH_MODE_RIGID, TetherState.LENGTH_MODE_TENSION)


def elements_msg(b: BodyState, m: OrbitalElements | None = None) -> OrbitalElements:
    return _fill(OrbitalElements() if m is None else m, b, "OrbitalElements")


def state_msg(s: StepState, m: TetherState | None = None) -> TetherState:
    """The message of a state; refills ``m`` when given (cheaper than a new one)."""
    return _fill(TetherState() if m is None else m, s, "TetherState")
