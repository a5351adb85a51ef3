"""Fixed-step (in time) flyby propagation with a zero-order-hold tension input.

This is what the dynamics node runs, one step of the closed loop (core/loop.py) at a
time: step k+1 integrates eqs (13)-(15) from the state at step k with the tension
commanded for step k held constant (or with a rigid length when nobody controls the
tension). After a release the tether is cut and both end masses fly their own
Keplerian orbits.
"""
from __future__ import annotations

import math
import operator
from dataclasses import dataclass, field, make_dataclass

import numpy as np

from . import errors, kernels as K, ode, schema
from .actuator import Actuator
from .faults import FaultSchedule
from .loop import MAX_STEPS_PER_INTERVAL, span_accepted, step_timing
from .conic import KeplerBody, true_anomaly_at
from . import msgdefs
from .flyby import DEFAULT_TOLERANCE, Flyby

# The fault codes are TetherState's FAULT_* constants (the .msg file is the one definition).
_FAULTS = msgdefs.constants("TetherState", "FAULT_")
FAULT_NONE = _FAULTS["FAULT_NONE"]
FAULT_SLACK_TETHER = _FAULTS["FAULT_SLACK_TETHER"]
FAULT_INTEGRATION = _FAULTS["FAULT_INTEGRATION"]
FAULT_BAD_COMMAND = _FAULTS["FAULT_BAD_COMMAND"]
FAULT_COMMAND_TIMEOUT = _FAULTS["FAULT_COMMAND_TIMEOUT"]
FAULT_START_TIMEOUT = _FAULTS["FAULT_START_TIMEOUT"]   # the participants never all appeared: nothing was integrated

# the TetherState.FAULT_* constant of each code, and what it means (short; the .msg comment for a
# code added there alone)
FAULT_NAMES = {code: name for name, code in _FAULTS.items()}
_SHORT = {"FAULT_NONE": "none", "FAULT_SLACK_TETHER": "slack tether (tension <= 0)",
          "FAULT_INTEGRATION": "integration failed", "FAULT_BAD_COMMAND": "bad tension command",
          "FAULT_COMMAND_TIMEOUT": "controller silent (watchdog)",
          "FAULT_START_TIMEOUT": "participants missing at the start"}
FAULT_DESCRIPTIONS = {code: _SHORT.get(name) or msgdefs.constant_comments("TetherState", "FAULT_")[name]
                      for name, code in _FAULTS.items()}

MAX_RUN_STEPS = 10_000_000   # the cost guard: a step of 1e-9 s would be a hang, not a run


class BadCommand(ValueError):
    """A tension command that must not reach the integrator."""


@dataclass(frozen=True)
class BodyState:
    """An end mass's osculating elements and inertial state (SI)."""

    semi_major_axis: float
    eccentricity: float
    inclination: float
    periapsis_radius: float
    apoapsis_radius: float
    specific_energy: float
    position: tuple
    velocity: tuple

    @classmethod
    def from_array(cls, a, at):
        return cls(float(a[at]), float(a[at + 1]), float(a[at + 2]), float(a[at + 3]), float(a[at + 4]),
                   float(a[at + 5]), (float(a[at + 7]), float(a[at + 8]), float(a[at + 9])),
                   (float(a[at + 10]), float(a[at + 11]), float(a[at + 12])))

    def as_dict(self) -> dict:
        return elements_summary(self)


def elements_summary(b) -> dict:
    """The JSON summary of an orbit: a BodyState, or an OrbitalElements message (rclpy's or rosbags')."""
    return {"a_m": b.semi_major_axis, "e": b.eccentricity, "i_deg": math.degrees(b.inclination),
            "periapsis_m": b.periapsis_radius,
            "apoapsis_m": b.apoapsis_radius if math.isfinite(b.apoapsis_radius) else None,
            "specific_energy_j_kg": b.specific_energy}


def _state_fields(message: str = "TetherState") -> list:
    """StepState's fields: the message's (``msgdefs.state_attribute``: the header is ``sim_time``,
    ``length_mode`` is ``tension_controlled``, an OrbitalElements a BodyState), in the .msg's order."""
    out = []
    for kind, name in msgdefs.fields(message):
        attr, typ = msgdefs.state_attribute(kind, name)
        out.append((attr, BodyState if typ is None else typ))
    # (theta, theta', phi, phi', lambda, lambda'): the integrator's state, not published
    return out + [("nondimensional", tuple, field(repr=False, default=()))]


# Everything the dynamics node publishes for one step (SI units): TetherState.msg's fields, read
# from the .msg file (a field added there is a field here, and of every state the steppers make)
StepState = make_dataclass("StepState", _state_fields(), frozen=True)
StepState.__module__ = __name__
StepState.__doc__ = "Everything the dynamics node publishes for one step (SI units): TetherState.msg's fields."


class FlybyStepper:
    """Advance a flyby in steps of ``step_s`` seconds of simulation time: each step one step of the
    closed loop (core/loop.py), its span integrated by ``integrator`` through the solver seam."""

    def __init__(self, flyby: Flyby, step_s: float, tension_controlled: bool,
                 rtol: float = DEFAULT_TOLERANCE, atol: float = DEFAULT_TOLERANCE, integrator: str = "compiled"):
        self.flyby = flyby
        self.step_s = schema.SCENARIO["step_s"].within(step_s)
        self.tension_controlled = bool(tension_controlled)
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.integrator = integrator   # the solver seam's name (core/ode.py) of each step's span
        self.p = flyby.params()
        K.set_mode(self.p, K.MODE_HELD_TENSION if self.tension_controlled else K.MODE_RIGID)
        self.nf = np.zeros(0)
        self.nl = np.zeros(0)
        c = flyby.conic
        self._ecc, self._mu, self._slr = c.eccentricity, c.mu, c.semi_latus_rectum
        self.t_start, self.duration, self.n_steps = step_timing(flyby, self.step_s)
        errors.cost("step_s", step_s, self.duration / self.step_s, MAX_RUN_STEPS, "steps")
        self.k = 0
        self.f = flyby.f_start
        self.y = flyby.initial_state()
        self._h = 0.0
        self.rhs_evaluations = 0
        self.fault = FAULT_NONE
        self.stale_commands = 0
        self.rejected_commands = 0
        self.released = False
        self.release_step = None
        self._bodies = None
        self._release_time = 0.0
        self._snap = np.empty(K.N_SNAPSHOT)
        self._frozen = None
        self.longest_length = flyby.system.length * flyby.initial.length_ratio   # m, up to the release
        # before any command, the tension that holds the length
        self.applied_tension = float(K.length_acceleration_free(self.f, self.y, self.p)
                                     * K.tension_scale(self.f, self.p))
        self.commanded_tension = self.applied_tension   # the law's, held until the next command
        self.actuator = Actuator()          # between the command and the held tension (core/actuator.py)
        self.actuator.state[1] = self.applied_tension
        self.faults = FaultSchedule(step_s=self.step_s)   # none; scenario.make_stepper sets the scenario's
        self._prepared = None               # prepare_next's step: (inputs, the step's values, its state)

    # --- time ---------------------------------------------------------------
    def sim_time(self, k: int | None = None) -> float:
        k = self.k if k is None else k
        return min(k * self.step_s, self.duration)

    def step_at_time(self, sim_time: float) -> int:
        """The step index whose simulation time is ``sim_time`` (as published on /clock): the
        nearest step's, the last one (shorter when the duration is not a whole number of steps)
        at the end of the flyby."""
        k = min(int(round(sim_time / self.step_s)), self.n_steps)
        if k < self.n_steps and abs(self.duration - sim_time) < abs(self.sim_time(k) - sim_time):
            return self.n_steps
        return k

    def true_anomaly_of_step(self, k: int) -> float:
        return true_anomaly_at(self.t_start + self.sim_time(k), self._ecc, self._mu, self._slr)

    @property
    def done(self) -> bool:
        return self.k >= self.n_steps or self.fault != FAULT_NONE

    @property
    def expects_tension(self) -> bool:
        """The next step needs a tension command: the length is tension-controlled and the tether
        not yet cut."""
        return self.tension_controlled and not self.released

    # --- state --------------------------------------------------------------
    def state(self) -> StepState:
        t = self.sim_time()
        if not self.released:
            K.snapshot(self.f, self.y, self.p, self.nf, self.nl, self._snap)
            s = self._snap
            if not self.tension_controlled:
                control = float(s[K.S_CONTROL_TENSION])
            else:
                control = self.applied_tension
            payload = BodyState.from_array(s, K.S_PAYLOAD)
            main = BodyState.from_array(s, K.S_MAIN)
        else:
            s = self._frozen
            control = 0.0
            payload = self._body_now(0, t)
            main = self._body_now(1, t)
        fd = K.conic_anomaly_rate(self.f, self._ecc, self._mu, self._slr)
        return StepState(
            step=self.k, sim_time=t, true_anomaly=self.f, time_from_periapsis=self.t_start + t,
            radius=K.conic_radius(self.f, self._ecc, self._slr),
            radial_rate=K.conic_radial_rate(self.f, self._ecc, self._mu, self._slr), true_anomaly_rate=fd,
            theta=float(self.y[0]), theta_rate=float(s[K.S_THETA_RATE]), phi=float(self.y[2]),
            phi_rate=float(s[K.S_PHI_RATE]), length=float(s[K.S_LENGTH]), length_rate=float(s[K.S_LENGTH_RATE]),
            nominal_length=float(K.nominal_length(self.p)), control_tension=control,
            tension_cm=0.0 if self.released else float(s[K.S_TENSION_CM]),
            zero_acceleration_tension=0.0 if self.released else float(s[K.S_ZERO_ACCEL_TENSION]),
            tension_per_unit_u=float(s[K.S_TENSION_PER_U]), payload=payload, main_spacecraft=main,
            released=self.released, tension_controlled=self.tension_controlled, fault=self.fault,
            stale_commands=self.stale_commands, rejected_commands=self.rejected_commands,
            finished=self.done, nondimensional=tuple(float(v) for v in self.y))

    def _body_now(self, which: int, t: float) -> BodyState:
        pos, vel = self._bodies[which].state_after(t - self._release_time)
        el = np.empty(7)
        K.orbital_elements(pos, vel, self._mu, el)
        arr = np.concatenate([el, pos, vel])
        return BodyState.from_array(arr, 0)

    # --- commands -----------------------------------------------------------
    @staticmethod
    def check_tension(tension, tension_max: float = math.inf) -> float:
        """A usable tension command (N) or BadCommand: finite, > 0, <= tension_max."""
        try:
            t = float(tension)
        except (TypeError, ValueError):
            raise BadCommand(f"tension = {tension!r} is not a number") from None
        if not math.isfinite(t) or t <= 0.0 or t > tension_max:
            raise BadCommand(f"tension = {t!r} N is invalid: allowed (0, {tension_max:g}] N")
        return t

    # --- stepping -------------------------------------------------------------
    def _span(self, f: float, f_next: float, y, h: float):
        """The span of one step, from (f, y) to f_next with the initial step h, on the stepper's
        parameter vector as it is: (y_next, h_next, nfev, accepted), y_next None when the span
        was not accepted (``span_accepted``). Mutates nothing of the stepper."""
        ts, ys, nfev, status, h_next = ode.integrate_span(self.integrator, K.rhs_for(self.p), f, f_next, y,
                                                          (self.p, self.nf, self.nl), self.rtol, self.atol, h,
                                                          MAX_STEPS_PER_INTERVAL)
        accepted = span_accepted(status, ys)
        return (ys[-1].copy() if accepted else None), h_next, int(nfev), accepted

    def _inputs(self) -> tuple:
        """Everything the next step and its state depend on, as values (bytes for the arrays): a
        step prepared on these inputs is the step ``advance`` would take while they are unchanged."""
        return (self.k, self.f, self._h, self.y.tobytes(), self.p.tobytes(), self.nf.tobytes(), self.nl.tobytes(),
                self.rtol, self.atol, self.integrator, self.released, self.fault, self.stale_commands,
                self.rejected_commands)

    # what a step of a run that prepares changes of the stepper (its snapshot buffer is scratch:
    # every reader fills it first); the arrays are replaced by a step, never written in place
    _STEP_FIELDS = ("k", "f", "y", "_h", "rhs_evaluations", "fault", "longest_length")
    _step_values = property(operator.attrgetter(*_STEP_FIELDS))

    def _set_step_values(self, values: tuple):
        self.__dict__.update(zip(self._STEP_FIELDS, values))

    def prepare_next(self) -> bool:
        """Take the next step now and keep it, with its state, for ``advance`` to return if nothing
        it depends on changes first; the stepper itself stays at step k. The lockstep's dynamics
        node calls this while its state is being answered, so that the step and its state are
        ready when the answer comes. Only a run that needs no tension prepares (rigid or
        released; a controlled step needs its command) whose fault schedule has nothing left to
        fire (a fault may change the model). The span's evaluations count when ``advance`` takes
        it. True: prepared."""
        self._prepared = None
        if self.done or self.expects_tension or self.faults.pending:
            return False
        inputs, before = self._inputs(), self._step_values
        try:
            state = self._step(None)
            self._prepared = (inputs, self._step_values, state)
        finally:
            self._set_step_values(before)
        return True

    def advance(self, tension: float | None = None) -> StepState:
        """Integrate to the next step; ``tension`` (N) is held over it when tension-controlled."""
        if self.done:
            raise RuntimeError("the flyby is over")
        prepared, self._prepared = self._prepared, None
        if prepared is not None and prepared[0] == self._inputs():
            self._set_step_values(prepared[1])
            return prepared[2]
        return self._step(tension)

    def _step(self, tension: float | None) -> StepState:
        """The one step: ``advance``'s, or ``prepare_next``'s ahead of it."""
        k_next = self.k + 1
        if not self.released:
            if self.tension_controlled:
                if tension is not None:
                    self.commanded_tension = self.check_tension(tension)
                self.applied_tension = self.actuator.deliver(self.k, self.commanded_tension)
                if not self.applied_tension > 0.0:
                    self.fault = FAULT_SLACK_TETHER   # the actuator delivers no tension (as run_steps)
                    return self.state()
                K.set_held_tension(self.p, self.applied_tension)
            f_next = self.true_anomaly_of_step(k_next)
            y_next, h, nfev, accepted = self._span(self.f, f_next, self.y, self._h)
            self.rhs_evaluations += nfev
            if not accepted:
                self.fault = FAULT_INTEGRATION
                return self.state()
            self._h = h
            self.y = y_next
        else:
            f_next = self.true_anomaly_of_step(k_next)
        self.f = f_next
        self.k = k_next
        if not self.released:
            K.snapshot(self.f, self.y, self.p, self.nf, self.nl, self._snap)
            self.longest_length = max(self.longest_length, float(self._snap[K.S_LENGTH]))
            held = self.applied_tension if self.tension_controlled else self._snap[K.S_CONTROL_TENSION]
            if held <= 0.0 or self._snap[K.S_TENSION_CM] <= 0.0:
                self.fault = FAULT_SLACK_TETHER
        return self.state()

    def reject(self, fault: int | None = None):
        """Count a refused command; with ``fault`` the run ends with that fault."""
        self.rejected_commands += 1
        if fault is not None:
            self.fault = fault

    def stop(self, fault: int):
        self.fault = fault

    def verdict(self, threshold: float, helio, release: StepState | None = None):
        """core.capture.run_verdict of the run so far: released or not (``release``: the state at the
        cut, as release() returned it), its fault, and once released its validity up to the cut: the
        longest length flown, the payload's periapsis; a tension that reached 0 faulted the run
        (advance), so none below it remains to report."""
        from .capture import run_verdict
        from .flyby import run_validity

        validity = ecc = None
        if release is not None:
            ecc = release.payload.eccentricity
            validity = run_validity(self.flyby, release.true_anomaly, helio, 0.0,
                                    release.payload.periapsis_radius, self.longest_length)
        return run_verdict(ecc, threshold, self.fault, validity, FAULT_DESCRIPTIONS.get(self.fault, "a fault"),
                           self.fault == FAULT_SLACK_TETHER)

    def release(self) -> StepState:
        """Cut the tether at the current step: from now on two Keplerian bodies.

        Returns the state at the cut (tether still attached, its tension included).
        """
        if self.released:
            return self.state()
        at_cut = self.state()
        K.snapshot(self.f, self.y, self.p, self.nf, self.nl, self._snap)
        s = self._snap
        self._bodies = (KeplerBody(s[K.S_PAYLOAD + 7:K.S_PAYLOAD + 10], s[K.S_PAYLOAD + 10:K.S_PAYLOAD + 13], self._mu),
                        KeplerBody(s[K.S_MAIN + 7:K.S_MAIN + 10], s[K.S_MAIN + 10:K.S_MAIN + 13], self._mu))
        self._frozen = s.copy()
        self._release_time = self.sim_time()
        self.released = True
        self.release_step = self.k
        return at_cut
