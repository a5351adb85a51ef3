"""Input validation for the core: one exception type, one line per problem.

Every public entry point of the core checks its inputs with these helpers, so
that the command line, the ROS nodes and the analyses all report a bad value
the same way: the parameter's name, what it was, and the allowed range.
"""
from __future__ import annotations

import math


class InputError(ValueError):
    """A parameter outside its allowed range. ``str()`` is one line."""

    def __init__(self, parameter: str, value, allowed: str):
        self.parameter = parameter
        self.value = value
        self.allowed = allowed
        super().__init__(f"{parameter} = {value!r} is invalid: allowed {allowed}")


def finite(name: str, value) -> float:
    """Return ``value`` as a float, refusing non-numbers, NaN and infinities."""
    if isinstance(value, bool):
        raise InputError(name, value, "a finite real number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(name, value, "a finite real number") from None
    if not math.isfinite(x):
        raise InputError(name, value, "a finite real number")
    return x


def positive(name: str, value) -> float:
    x = finite(name, value)
    if x <= 0.0:
        raise InputError(name, value, "> 0")
    return x


def non_negative(name: str, value) -> float:
    x = finite(name, value)
    if x < 0.0:
        raise InputError(name, value, ">= 0")
    return x


def in_range(name: str, value, low: float, high: float, *, low_open=False,
             high_open=False) -> float:
    x = finite(name, value)
    too_low = x <= low if low_open else x < low
    too_high = x >= high if high_open else x > high
    if too_low or too_high:
        lb = "(" if low_open else "["
        hb = ")" if high_open else "]"
        raise InputError(name, value, f"{lb}{low:g}, {high:g}{hb}")
    return x


def at_least(name: str, value, low: float) -> float:
    x = finite(name, value)
    if x < low:
        raise InputError(name, value, f">= {low:g}")
    return x


def integer_at_least(name: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int,)) and not (
            isinstance(value, float) and value.is_integer()):
        raise InputError(name, value, f"an integer >= {low}")
    n = int(value)
    if n < low:
        raise InputError(name, value, f"an integer >= {low}")
    return n
