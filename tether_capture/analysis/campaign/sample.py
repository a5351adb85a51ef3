"""One campaign sample: the node suite flown on the sample's scenario with one controller (the
built-in, or an outside one started here in the sample's namespace), and its row.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

from ...core import InputError
from ...core.schema import FAULT_KINDS
from ...topics import TOPIC_STATE, controller_state_topic
from ..montecarlo import PARAMETERS, draw
from .plan import PYTHON, Campaign, Controller, break_load, sample_scenario

# a row of a sample: the run's outcome and what the scorecard reads; ``invalid`` 1 where the scenario
# refuses a drawn value (judged, not flown, as the Monte Carlo judges such a sample); ``fired_<kind>`` the simulation
# time a fault of that kind first fired (NaN: it did not); ``x_<dispersion>`` the drawn values
FIELDS = ("sample", "invalid", "captured", "released", "release_step", "release_time_s", "release_timing_error_s",
          "e2_release", "e2_min", "f_release_deg", "tension_max_n", "tension_min_n", "break_load_n",
          "reel_rate_j_m_s", "slack_time_s", "length_max_m", "apoapsis_m", "steps", "fault", "stale_commands",
          "rejected_commands", "saturated_steps", "deadline_misses", "start_failed", "wall_s") \
    + tuple(f"fired_{k}" for k in FAULT_KINDS) + tuple(f"x_{k}" for k in PARAMETERS)

STOP_WAIT_S = 10.0       # an outside controller's wall time to exit after SIGINT before it is killed
MATCH_POLL_S = 0.05


def sample_row(c: Campaign, index: int, drawn: dict, scen, result) -> dict:
    """The row of sample ``index`` from its run (a SuiteResult with its states)."""
    row = _drawn_row(index, drawn)
    row["invalid"] = 0.0
    states = result.states
    rel = result.release
    upto = len(states) if rel is None else next((i + 1 for i, s in enumerate(states) if s.step == rel.step),
                                                len(states))
    flown = states[:upto]
    row.update(captured=float(result.captured), released=float(rel is not None), steps=float(result.steps),
               fault=float(result.fault), stale_commands=float(result.stale_commands),
               rejected_commands=float(result.rejected_commands), saturated_steps=float(result.saturated_steps),
               start_failed=float(result.start_failed), wall_s=result.wall_s, break_load_n=break_load(c, drawn))
    free = result.extra.get("free_run") or {}
    row["deadline_misses"] = float(free.get("deadline_misses", 0))
    if flown:
        e2 = np.array([s.payload.eccentricity for s in flown])
        tcm = np.array([s.tension_cm for s in flown])
        row.update(e2_min=float(np.min(e2)), tension_max_n=float(np.max(tcm)), tension_min_n=float(np.min(tcm)),
                   length_max_m=float(max(s.length for s in flown)),
                   # J: the largest reel rate |dl/dt| up to the release, at the steps
                   reel_rate_j_m_s=float(max(abs(s.length_rate) for s in flown)),
                   # the steps the deployer held the tether at its least tension (the controller's floor)
                   slack_time_s=float(sum(scen["step_s"] for s in flown[1:]
                                          if s.control_tension <= scen["tension_min_n"])))
        if rel is not None:
            t_min = flown[int(np.argmin(e2))].sim_time
            row.update(release_step=float(rel.step), release_time_s=rel.sim_time,
                       release_timing_error_s=rel.sim_time - t_min, e2_release=rel.payload.eccentricity,
                       f_release_deg=math.degrees(rel.true_anomaly), apoapsis_m=rel.payload.apoapsis_radius)
    for f in result.faults_fired:
        key = f"fired_{f['kind']}"
        if key in row and not math.isfinite(row[key]):
            row[key] = float(f["t_s"])
    return row


def _drawn_row(index: int, drawn: dict) -> dict:
    row = {k: math.nan for k in FIELDS}
    row["sample"] = index
    for name, x in drawn.items():
        row[f"x_{name}"] = x
    return row


def _die_with_parent():
    """In the controller's process: SIGTERM when the worker that started it dies (no orphans)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


class OutsideController:
    """An outside controller's process for one sample: started in the sample's namespace, matched
    (its tension_command publisher in the graph), stopped (SIGINT, then SIGKILL) and reaped."""

    def __init__(self, controller: Controller, namespace: str, params_file: str, timeout_s: float,
                 sensor=None):
        self.controller = controller
        self.timeout_s = timeout_s
        cmd = [sys.executable if a == PYTHON else a for a in controller.command]
        cmd += ["--ros-args", "-r", f"__ns:={namespace}", "-r", f"/clock:={namespace}/clock"]
        state_topic = controller_state_topic(sensor)   # the states a controller reads (docs/interfaces.md)
        if state_topic != TOPIC_STATE:
            cmd += ["-r", f"{TOPIC_STATE}:={state_topic}"]
        cmd += ["--params-file", params_file]
        self.log = tempfile.TemporaryFile("w+")
        try:
            self.proc = subprocess.Popen(cmd, cwd=controller.cwd, stdin=subprocess.DEVNULL, stdout=self.log,
                                         stderr=subprocess.STDOUT, preexec_fn=_die_with_parent)
        except OSError as exc:
            self.log.close()
            raise InputError(f"controllers.{controller.name}.command", " ".join(controller.command),
                             f"a program that starts ({exc.strerror or exc})") from None

    def _exited(self) -> InputError:
        self.log.seek(0)
        last = ([line.strip() for line in self.log.read().splitlines() if line.strip()] or [""])[-1]
        return InputError(f"controllers.{self.controller.name}.command", " ".join(self.controller.command),
                          f"a controller that keeps running (it exited with status {self.proc.returncode} "
                          f"before it matched{': ' + last if last else ''})")

    def match(self, dynamics) -> None:
        """Wait until the controller's tension_command publisher is in the graph (the dynamics node
        then waits for its tether_state subscription too); a controller that exits is named."""
        from ...ros import qos
        topic = f"{dynamics.get_namespace().rstrip('/')}/{qos.TOPIC_TENSION}"
        end = time.monotonic() + self.timeout_s
        while time.monotonic() < end:
            if self.proc.poll() is not None:
                raise self._exited()
            if dynamics.count_publishers(topic) >= 1:
                return
            time.sleep(MATCH_POLL_S)
        raise InputError(f"controllers.{self.controller.name}.command", " ".join(self.controller.command),
                         f"a controller whose tension_command publisher appears within start_timeout_s = "
                         f"{self.timeout_s:g} s")

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(STOP_WAIT_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        code = self.proc.wait()
        self.log.close()
        return code


def run_sample(c: Campaign, index: int, controller: Controller, *, extra_nodes=(), keep_result: bool = False):
    """Sample ``index`` flown by ``controller`` through the node suite: its row (and with
    ``keep_result`` the SuiteResult, states included)."""
    from ...ros import guards
    from ...ros.bringup import run_suite

    try:
        scen, drawn = sample_scenario(c, index)
    except InputError:             # a drawn value outside the scenario's range (core/schema.py)
        row = _drawn_row(index, draw(c.study, index))
        row.update(invalid=1.0, captured=0.0, released=0.0)
        return (row, None) if keep_result else row
    ns = guards.run_namespace()
    tmp = tempfile.NamedTemporaryFile("w", suffix=".yaml", prefix="tether_capture_campaign_", delete=False)
    with tmp:
        yaml.safe_dump(scen.as_params_file(), tmp, sort_keys=False)
    outside = None
    try:
        if not controller.builtin:
            outside = OutsideController(controller, ns, tmp.name, c.start_timeout_s, scen["sensor"])
        result = run_suite(scen, params_file=tmp.name, builtin_controller=controller.builtin, keep_states=True,
                           namespace=ns, extra_nodes=extra_nodes,
                           start_timeout_s=c.start_timeout_s + 30.0 if outside else None,
                           on_ready=outside.match if outside else None)
    finally:
        if outside is not None:
            outside.stop()
        os.unlink(tmp.name)
    row = sample_row(c, index, drawn, scen, result)
    return (row, result) if keep_result else row
