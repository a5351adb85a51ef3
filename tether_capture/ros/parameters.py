"""Each node's parameters, declared with descriptors, read and checked in one place.

A node declares only the parameters it uses (``scenario.NODE_PARAMETERS``); values come
from ``--ros-args -p name:=value``, ``--params-file`` (``/**:`` or node-keyed blocks) or
constructor overrides, and are checked by the scenario's own rules
(``scenario.check_value``): a bad value is an ``InputError``, one line naming the
parameter and the allowed range. Parameters in ``LIVE_PARAMETERS`` may change while
the node runs (checked the same way); every other one is read-only.
"""
from __future__ import annotations

import math

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from ..core import InputError
from ..scenario import ALL_SCHEMA, LIVE_PARAMETERS, NODE_PARAMETERS, Scenario, check_value, node_scenario


def descriptor(name: str, read_only: bool = True) -> ParameterDescriptor:
    """The descriptor of a parameter: its description, range and whether it is read-only.

    Typing is dynamic so that ``step_s: 20`` (an integer in YAML) is taken as 20.0;
    ``check_value`` enforces the type.
    """
    e = ALL_SCHEMA[name]
    kw = {"description": e.description, "read_only": read_only, "dynamic_typing": True}
    if e.has_range and math.isfinite(e.low) and math.isfinite(e.high):
        kw["additional_constraints"] = "in " + e.range_text()
        if e.kind is float:
            kw["floating_point_range"] = [FloatingPointRange(from_value=float(e.low), to_value=float(e.high))]
        elif e.kind is int and e.high < 2**62:
            kw["integer_range"] = [IntegerRange(from_value=int(e.low), to_value=int(e.high))]
    if e.choices is not None:
        kw["additional_constraints"] = e.allowed()
    return ParameterDescriptor(**kw)


def _plain(value):
    """rclpy hands arrays back as array.array or tuples: lists for the checks."""
    if value is not None and not isinstance(value, (str, bytes, bool, int, float, list)):
        return list(value)
    return value


def declare_node_parameters(node, role: str, defaults: dict | None = None) -> Scenario:
    """Declare ``role``'s parameters on ``node`` and return its checked, partial scenario.

    ``defaults`` replaces a parameter's default (an override from -p or a params file
    still wins). Raises InputError (one line) for a missing, mistyped or out-of-range value.
    """
    live = LIVE_PARAMETERS.get(role, ())
    values = {}
    for name in NODE_PARAMETERS[role]:
        default = ALL_SCHEMA[name].default
        if defaults and name in defaults:
            default = defaults[name]
        try:
            p = node.declare_parameter(name, default, descriptor(name, read_only=name not in live))
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            given = getattr(node, "_parameter_overrides", {}).get(name)
            value = _plain(given.value) if given is not None else default
            check_value(name, value)            # raises the one-line InputError
            raise InputError(name, value, str(exc).split("Reason: ")[-1]) from None
        values[name] = _plain(p.value)
    return node_scenario(role, values, f"node {node.get_fully_qualified_name()}")


def live_update_check(scen: Scenario, role: str):
    """An on-set-parameters callback for ``role``'s live parameters: checks the new values
    by the scenario's rules against the current ones; read-only parameters rclpy refuses."""
    def check(params) -> SetParametersResult:
        merged = dict(scen.values)
        for p in params:
            if p.name in ALL_SCHEMA and p.name in scen.values:
                try:
                    merged[p.name] = check_value(p.name, _plain(p.value))
                except InputError as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
        try:
            node_scenario(role, merged, scen.source)
        except InputError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)
    return check
