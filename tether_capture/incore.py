"""A scenario run without ROS: the closed loop of the nodes (core/loop.py's fly_stepper), with the
same stepper, tension law and release policy.

The node suite must agree with this, step for step; it is also the fastest way
to evaluate a scenario (no messages).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from .core.loop import fly_stepper
from .core.stepper import StepState
from .scenario import Scenario, make_release_monitor, make_stepper, make_tension_law
from .data import heliocentric


@dataclass
class RunResult:
    captured: bool
    steps: int
    wall_s: float
    release: StepState | None
    final: StepState
    fault: int
    states: list = field(default_factory=list, repr=False)
    verdict: str = ""   # core.capture's reason: "captured", "not captured: ...", "invalid: ..."


def run_in_core(scen: Scenario, keep_states: bool = False) -> RunResult:
    t0 = time.perf_counter()
    stepper = make_stepper(scen)
    law = make_tension_law(scen, stepper.p) if scen["controller"] else None
    release, state, states = fly_stepper(stepper, law, make_release_monitor(scen),
                                         scen.length_profile(stepper.flyby), keep_states)
    v = stepper.verdict(scen["capture_eccentricity"], heliocentric(scen["planet"]), release)
    return RunResult(v.captured, stepper.k, time.perf_counter() - t0, release, state, stepper.fault, states, v.reason)
