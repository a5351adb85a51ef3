"""A scenario run without ROS: the closed loop of the nodes, with the same stepper (whose step is
core/loop.py's), tension law, release policy and lockstep coordinator (tether_capture/lockstep.py)
as the suite's dynamics node.

The node suite must agree with this, step for step; it is also the fastest way
to evaluate a scenario (no messages).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from .core.stepper import StepState
from .lockstep import Lockstep
from .scenario import (Scenario, commanded_length_ratio, make_release_monitor, make_sensor, make_stepper,
                       make_tension_law)
from .data import heliocentric


MONITOR = "release_monitor"    # the participant's name in the protocol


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
    faults_fired: list = field(default_factory=list)   # {"kind", "t_s", "step"} of each fault (core/faults.py)
    release_kind: str | None = None   # commanded, delayed, failed (never cut), severed; None: no decision
    dropped_measurements: int = 0     # states the sensor model lost (the controller never saw them)


def run_in_core(scen: Scenario, keep_states: bool = False) -> RunResult:
    t0 = time.perf_counter()
    stepper = make_stepper(scen)
    law = make_tension_law(scen, stepper.p) if scen["controller"] else None
    monitor = make_release_monitor(scen)
    profile = scen.length_profile(stepper.flyby)
    # the lockstep protocol of the suite (tether_capture/lockstep.py), the release monitor its one
    # participant and the law its tension source, answering each state at once
    steps = Lockstep(stepper, (MONITOR,))
    sensor = make_sensor(scen)     # what the law reads (core/sensor.py); None: the truth
    state = stepper.state()
    states = [state] if keep_states else []
    while not stepper.done:
        if not stepper.released and monitor.update(state.true_anomaly, state.payload.eccentricity, state.step):
            steps.offer_release(state.step, (MONITOR,))
        else:
            steps.offer_ack(MONITOR, state.step)
        if law is not None and steps.expects_tension:     # attached: answered (a cut delayed or failed too)
            seen = state if sensor is None else sensor.measure(state)
            if seen is None:
                steps.drop_measurement()
            else:
                # the length command as the length_profile node publishes it, the law on the published fields
                l_c = commanded_length_ratio(profile, state.true_anomaly) * scen["tether_length_m"]
                steps.offer_tension(seen.step, law.command(seen, l_c).tension)
        state = steps.advance(steps.tension())
        if keep_states:
            states.append(state)
    release = steps.release_state
    v = stepper.verdict(scen["capture_eccentricity"], heliocentric(scen["planet"]), release)
    f = stepper.faults.summary()
    return RunResult(v.captured, stepper.k, time.perf_counter() - t0, release, state, stepper.fault, states, v.reason,
                     f["faults_fired"], f["release_kind"], 0 if sensor is None else sensor.dropped)
