"""The scenario a bag embeds (metadata custom_data and the /tether_capture/scenario topic)."""
from __future__ import annotations

import yaml

from ..core import InputError


def scenario_yaml_text(scen) -> str:
    return yaml.safe_dump(scen.as_params_file(), sort_keys=False)


def scenario_of(contents):
    from ..data import parse_yaml
    from ..scenario import scenario_from_dict

    if not contents.scenario_yaml:
        raise InputError("bag", str(contents.path), "a bag recorded by tether-capture (no scenario embedded)")
    raw = parse_yaml(contents.scenario_yaml, "bag", f"{contents.path} (embedded scenario)")
    block = raw.get("/**") if isinstance(raw, dict) else None
    params = block.get("ros__parameters") if isinstance(block, dict) else None
    if not isinstance(params, dict):
        raise InputError("bag", str(contents.path), "an embedded scenario with a '/**: ros__parameters:' mapping")
    return scenario_from_dict(params, f"{contents.path} (embedded)")
