"""The tension laws a controller can fly, by name: the scenario's ``controller_law`` choices.

Each name is the class of the law (a ``core.loop.TensionLaw``), as ``module:class`` of the core,
imported at first use: the scenario schema checks a name without loading numba. A new law is
its class (its compiled kernel and ``decide``) and one line here; the node suite's controller,
the in-core runner and the Monte Carlo build it through ``scenario.make_tension_law``.
"""
from __future__ import annotations

import importlib

LAWS = {
    "eq43": "control:LengthRateLaw",     # u = u0 + k1 (lambda - lambda_c) + k2 lambda' (the paper's)
}


def law_class(name: str):
    """The class of the law ``name`` (one of LAWS)."""
    module, cls = LAWS[name].split(":")
    return getattr(importlib.import_module(f".{module}", __package__), cls)
