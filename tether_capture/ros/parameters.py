"""The scenario's parameters, declared on a node with descriptors, in one place."""
from __future__ import annotations

import math

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.parameter import Parameter

from ..scenario import SCHEMA, Scenario, scenario_from_dict


def overrides(scen: Scenario) -> list:
    """Parameter overrides that give a node the scenario (what a params file would)."""
    return [Parameter(name, value=scen.values[name]) for name in SCHEMA]


def _descriptor(name):
    kind, _, check, doc = SCHEMA[name]
    kw = {"description": doc}
    if check and check[0] == "range" and math.isfinite(check[1]) and math.isfinite(check[2]):
        if kind is float:
            kw["floating_point_range"] = [FloatingPointRange(from_value=float(check[1]), to_value=float(check[2]))]
        elif kind is int and check[2] < 2**62:
            kw["integer_range"] = [IntegerRange(from_value=int(check[1]), to_value=int(check[2]))]
    if check and check[0] == "choice":
        kw["additional_constraints"] = "one of " + ", ".join(check[1])
    return ParameterDescriptor(**kw)


def declare_scenario(node, scen: Scenario | None = None) -> Scenario:
    """Declare every scenario parameter on ``node`` and return the validated scenario."""
    for name, (kind, default, _, _) in SCHEMA.items():
        value = scen.values[name] if scen is not None else default
        if value is None:
            value = Parameter.Type.STRING if kind is str else Parameter.Type.DOUBLE
        node.declare_parameter(name, value, _descriptor(name))
    values = {name: node.get_parameter(name).value for name in SCHEMA}
    if isinstance(values.get("length_profile"), (tuple,)) or hasattr(values.get("length_profile"), "tolist"):
        values["length_profile"] = list(values["length_profile"])
    return scenario_from_dict(values, scen.source if scen is not None else node.get_name())
