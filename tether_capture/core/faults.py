"""Faults injected into a run: what breaks, when, and what the run does from then on.

A scenario's ``faults:`` (checked by core/schema.py's FAULT table, ``check_faults``) is a list of
``{kind, trigger, value}``. ``FaultSchedule`` holds them for one run; the lockstep coordinator
(tether_capture/lockstep.py), which both the dynamics node and the in-core runner drive, calls
``before_step`` with the stepper at state k (published and answered), before step k+1 is
integrated, and ``request_release`` when the release monitor decides. A fault fires at the first
such state whose simulation time has reached ``at_s``, or whose tension at the centre of mass
(eq 29) is above ``tension_above_n`` N or ``tension_above_break_fraction`` of the break load
sigma_ut A; it acts from the step that follows, and it is listed in ``fired`` as
``{"kind", "t_s", "step"}`` (the owner announces it: the dynamics node on /diagnostics).

- ``tether_severed``: the tether is cut there, unplanned, by the release's own mechanism (the
  stepper's ``release``: both bodies fly their own conics from their states at the cut), and the
  payload's orbit is judged as a release's would be (core/capture.py's verdict).
- ``reel_jam``: the reel's rate is stuck at its value: from then on the length follows the
  rigid model's eq (15) with lambda'' = 0 (the length rate d lambda / df it had is kept; dl/dt
  = L lambda' df/dt), the tension being what those dynamics need; the law's commands no longer
  act (the state says the length is no longer tension-controlled).
- ``tension_bias``, ``tension_lag``, ``tension_saturation``, ``tension_dropout``: the actuator
  (core/actuator.py) takes the value from then on (a dropout holds its last output).
- ``release_delay``: a decision after it is cut ``delay_s`` later (whole steps, as the scenario's
  ``release_time_s``, which it replaces); ``release_failure``: a decision after it never cuts.
- ``clock_jitter`` (free run only): each step's wall-clock due time is moved by a normal draw of
  ``sigma_s`` (seeded by ``noise_seed``); lockstep has no wall clock to jitter.
"""
from __future__ import annotations

import numpy as np

from . import actuator as A, errors, kernels as K
from .release import delay_steps

# how a run's release went (the run's result says it)
RELEASE_COMMANDED, RELEASE_DELAYED, RELEASE_FAILED, RELEASE_SEVERED = "commanded", "delayed", "failed", "severed"


def break_load(material, tether_mass_kg: float, length_m: float) -> float:
    """sigma_ut A (N) of a tether of ``material`` (core.Material): A = m_t / (rho L)."""
    return material.strength * tether_mass_kg / (material.density * length_m)


class FaultSchedule:
    """The faults of one run (checked entries of ``faults:``), the cutter's delay ``release_time_s``
    (s) and the run's step; ``values``: the scenario's (its mode, the noise seed), ``break_load_n``
    its tether's sigma_ut A (``break_load``)."""

    def __init__(self, faults=(), step_s: float = 1.0, release_time_s: float = 0.0, values=None,
                 break_load_n: float = 0.0):
        self.step_s = float(step_s)
        self.pending = list(faults)
        self.fired: list = []
        self.delay = delay_steps(release_time_s, self.step_s)
        self.fails = False
        self.release: str | None = None         # RELEASE_*, once the monitor decided or the tether was severed
        self.decided_step: int | None = None
        self.cut_state = None                   # the state at the cut (the stepper's release()), once cut
        self._cut_at: int | None = None
        self.jitter_s = 0.0
        self._rng = None
        self._break = None
        for i, f in enumerate(self.pending):
            if "tension_above_break_fraction" in f:
                load = float(break_load_n)
                if not load > 0.0:
                    raise errors.InputError(f"faults[{i}].tension_above_break_fraction",
                                            f["tension_above_break_fraction"],
                                            "a tether with a mass (tether_mass_kg > 0: the break load is sigma_ut A)")
                self._break = load
            if f["kind"] == "clock_jitter":
                if values is not None and values.get("mode") != "free_run":
                    raise errors.InputError(f"faults[{i}].kind", "clock_jitter", "with mode: free_run")
                self._rng = np.random.default_rng(0 if values is None else values["noise_seed"])

    def _triggered(self, f, stepper) -> bool:
        if "at_s" in f:
            return stepper.sim_time() >= f["at_s"] - 1e-9 * self.step_s
        if stepper.released:
            return False
        t = stepper.state().tension_cm
        if "tension_above_n" in f:
            return t > f["tension_above_n"]
        return t > f["tension_above_break_fraction"] * self._break

    def before_step(self, stepper):
        """State k of ``stepper`` is answered and step k+1 is next: a delayed cut that is due
        happens, the faults whose trigger is met fire."""
        if self._cut_at is not None and stepper.k >= self._cut_at and not stepper.released:
            self._cut_at = None
            self.cut_state = stepper.release()
        if not self.pending:
            return
        keep = []
        for f in self.pending:
            if self._triggered(f, stepper):
                self._fire(f, stepper)
            else:
                keep.append(f)
        self.pending = keep

    def _fire(self, f, stepper):
        kind = f["kind"]
        self.fired.append({"kind": kind, "t_s": float(stepper.sim_time()), "step": int(stepper.k)})
        act = getattr(stepper, "actuator", None)
        if kind == "tether_severed":
            if not stepper.released:
                self._cut_at = None
                self.cut_state = stepper.release()
                self.release = RELEASE_SEVERED
        elif kind == "reel_jam":
            if stepper.expects_tension:
                K.set_mode(stepper.p, K.MODE_RIGID)
                stepper.tension_controlled = False
        elif kind == "tension_bias" and act is not None:
            act.a[A.A_BIAS] = f["bias_n"]
        elif kind == "tension_lag" and act is not None:
            act.a[A.A_ALPHA] = A.lag_alpha(self.step_s, f["lag_s"])
        elif kind == "tension_saturation" and act is not None:
            act.a[A.A_SATURATION] = f["saturation_n"]
        elif kind == "tension_dropout" and act is not None:
            act.a[A.A_DROPOUT] = 1.0
        elif kind == "release_delay":
            self.delay = delay_steps(f["delay_s"], self.step_s)
        elif kind == "release_failure":
            self.fails = True
        elif kind == "clock_jitter":
            self.jitter_s = f["sigma_s"]

    def request_release(self, stepper):
        """The release monitor decided at the current state: the cut now (the state at it), or
        None (the cutter is delayed, or fails)."""
        if stepper.released:
            return self.cut_state
        self.decided_step = stepper.k
        if self.fails:
            self.release = RELEASE_FAILED
            return None
        if self.delay > 0:
            self.release = RELEASE_DELAYED
            self._cut_at = stepper.k + self.delay
            return None
        self.release = RELEASE_COMMANDED
        self.cut_state = stepper.release()
        return self.cut_state

    def jitter(self) -> float:
        """Free run: this step's wall-clock jitter (s), 0 without a clock_jitter fault in force."""
        return float(self.jitter_s * self._rng.standard_normal()) if self.jitter_s > 0.0 else 0.0

    def summary(self) -> dict:
        """What a run's result says of its faults and its release."""
        return {"faults_fired": [dict(f) for f in self.fired], "release_kind": self.release,
                "release_decided_step": self.decided_step}
