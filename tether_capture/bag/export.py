"""What a person reads from a bag: ``info``, flat state rows and CSV export.

The state rows take TetherState's fields from the message definition (bag/types.py flatten):
a field added to the .msg appears in the CSV, the figures' columns and replay's comparison
without a change here.
"""
from __future__ import annotations

import math
from pathlib import Path

from ..core import InputError
from ..core.capture import DESIGN_MARGIN_ECCENTRICITY, run_verdict
from ..core.stepper import elements_summary
from .reader import read_bag
from .scenario import scenario_of
from .types import flatten


def state_rows(states) -> list:
    """Flat dicts of decoded TetherState messages (rosbags' or rclpy's objects alike), one column
    per field of the definition (nested messages as ``payload_eccentricity``; the header as
    ``sim_time_s``)."""
    return [flatten(m) for m in states]


def message_columns(messages) -> dict:
    """[(stamp_ns, message), ...] of one topic as columns: stamp_ns and the flattened fields."""
    rows = [dict({"stamp_ns": t}, **flatten(m)) for t, m in messages]
    return {k: [r.get(k) for r in rows] for k in rows[0]} if rows else {}


def info(path) -> dict:
    c = read_bag(path)
    out = {"bag": str(c.path), "version": c.version, "duration_s": c.duration_s, "recovered": c.recovered,
           "topics": {t: n for t, n in sorted(c.counts.items())}, "steps": len(c.states),
           "captured": None, "release": None, "fault": c.states[-1].fault if c.states else None}
    if c.release is not None:
        r = c.release
        out["release"] = {"step": r.step, "true_anomaly_deg": math.degrees(r.true_anomaly),
                          "time_from_periapsis_s": r.time_from_periapsis, "tension_cm_n": r.tension_cm,
                          "reason": r.reason, "payload": elements_summary(r.payload),
                          "main": elements_summary(r.main_spacecraft)}
    if c.states:
        v = bag_verdict(c)
        out["captured"], out["verdict"] = v.captured, v.reason
    return out


def bag_verdict(c):
    """core.capture.run_verdict of a recorded run: with its scenario (the threshold, the flyby, the
    planet) the recorded run's validity up to the cut (the longest recorded length, the payload's
    periapsis; a slack tether faulted the run); without it the margin rule alone."""
    from ..core.flyby import run_validity
    from ..core.stepper import FAULT_DESCRIPTIONS, FAULT_SLACK_TETHER
    from ..data import heliocentric

    fault = c.states[-1].fault
    ecc = None if c.release is None else c.release.payload.eccentricity
    threshold, validity = DESIGN_MARGIN_ECCENTRICITY, None
    try:
        scen = scenario_of(c)
        threshold = scen["capture_eccentricity"]
        if c.release is not None:
            longest = max(float(m.length) for m in c.states if m.step <= c.release.step)
            validity = run_validity(scen.flyby(), c.release.true_anomaly, heliocentric(scen["planet"]), 0.0,
                                    c.release.payload.periapsis_radius, longest)
    except InputError:
        pass
    return run_verdict(ecc, threshold, fault, validity, FAULT_DESCRIPTIONS.get(fault, "a fault"),
                       fault == FAULT_SLACK_TETHER)


def export_csv(path, out_dir) -> list:
    """One CSV per topic of interest: tether_state (flattened), commands."""
    from ..outputs import ensure_writable_dir, write_table

    c = read_bag(path)
    out = ensure_writable_dir(Path(out_dir), "out")
    written = []
    rows = state_rows(c.states)
    if rows:
        written.append(write_table(out / "tether_state.csv", {k: [r.get(k) for r in rows] for k in rows[0]}))
    for topic in ("/tension_command", "/length_command"):
        cols = message_columns(c.messages.get(topic, []))
        if cols:
            written.append(write_table(out / f"{topic.lstrip('/')}.csv", cols))
    return [str(p) for p in written]
