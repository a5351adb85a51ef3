"""The node suite's stepper for the exact-gravity model (scenario ``gravity: exact``).

Same interface as core.stepper.FlybyStepper (what the dynamics node and the in-core
runner call), but the tether is the rigid dumbbell of core/exact_gravity.py: exact
point-mass gravity, centre of mass free. Nothing commands a rigid tether, so the whole
flyby is integrated once (dense output, rtol = atol = 1e-12) and each step reads the
continuous solution at its simulation time; after a release both end masses fly their
own Keplerian orbits, as in FlybyStepper.
"""
from __future__ import annotations

import math

import numpy as np

from . import errors, kernels as K
from .conic import KeplerBody
from .exact_gravity import Q_M1, Q_R1, Q_R2, EXACT_TOLERANCE, solve_exact, tension_cm
from .flyby import Flyby
from .stepper import FAULT_SLACK_TETHER, BodyState, FlybyStepper, StepState


def _body(pos, vel, mu) -> BodyState:
    el = np.empty(7)
    K.orbital_elements(np.asarray(pos, float), np.asarray(vel, float), mu, el)
    return BodyState.from_array(np.concatenate([el, pos, vel]), 0)


class ExactFlybyStepper(FlybyStepper):
    """FlybyStepper on the exact-gravity rigid dumbbell."""

    def __init__(self, flyby: Flyby, step_s: float, tension_controlled: bool,
                 rtol: float = EXACT_TOLERANCE, atol: float = EXACT_TOLERANCE, solution=None):
        """``solution``: the flyby's dense solution when it is another vector model's (the elastic
        tether's, core.elastic.elastic_stepper), else the rigid dumbbell is solved here."""
        if tension_controlled:
            raise errors.InputError("gravity", "exact", "with controller: false (the exact model is rigid)")
        super().__init__(flyby, step_s, False, rtol, atol)
        self.exact = solution if solution is not None else solve_exact(
            flyby, gravity="exact", rtol=min(rtol, EXACT_TOLERANCE), atol=min(atol, EXACT_TOLERANCE))
        self.rhs_evaluations = self.exact.nfev
        self._cut = None
        self._theta_prev = flyby.initial.theta
        self.f = self._true_anomaly(0.0)

    def _tau(self, t: float) -> float:
        return min(t, self.duration) / self.exact.units.time

    def _true_anomaly(self, t: float) -> float:
        return self.exact.true_anomaly(self._tau(t))

    def _bodies_at(self, t: float):
        s = self.exact
        y = s.state(self._tau(t))
        L, V = s.units.length, s.units.velocity
        r1, r2 = s.q[Q_R1], s.q[Q_R2]
        pos2 = (y[0:3] + r2 * y[6:9]) * L
        vel2 = (y[3:6] + r2 * y[9:12]) * V
        pos1 = (y[0:3] - r1 * y[6:9]) * L
        vel1 = (y[3:6] - r1 * y[9:12]) * V
        return (pos2, vel2), (pos1, vel1), y

    def state(self) -> StepState:
        t = self.sim_time()
        s = self.exact
        mu = s.units.mu
        if self.released:
            payload = self._body_now(0, t)
            main = self._body_now(1, t)
            tension = end_tension = 0.0
            y = self._cut
        else:
            (p2, v2), (p1, v1), y = self._bodies_at(t)
            payload = _body(p2, v2, mu)
            main = _body(p1, v1, mu)
            tension = self._tension_cm(y)
            end_tension = self._end_tension(y)
        R = float(np.linalg.norm(y[0:3])) * s.units.length
        rdot = float(np.dot(y[0:3], y[3:6]) / np.linalg.norm(y[0:3])) * s.units.velocity
        h = np.cross(y[0:3], y[3:6])
        fd = float(h[2] / np.dot(y[0:3], y[0:3])) / s.units.time
        f = math.atan2(y[1], y[0])
        theta, phi = s.libration(self._tau(t if not self.released else self._release_time))
        theta = self._theta_prev + math.remainder(theta - self._theta_prev, 2.0 * math.pi)  # continuous, as eq (13)'s
        self._theta_prev = theta
        a_rate = float((y[6] * y[10] - y[7] * y[9]) / max(y[6] ** 2 + y[7] ** 2, 1e-300)) / s.units.time
        phi_rate = float(y[11] / max(math.cos(phi), 1e-300)) / s.units.time
        length, length_rate, lam, lam_rate = self._length(y, fd)
        return StepState(
            step=self.k, sim_time=t, true_anomaly=f, time_from_periapsis=self.t_start + t, radius=R,
            radial_rate=rdot, true_anomaly_rate=fd, theta=theta, theta_rate=a_rate - fd, phi=phi,
            phi_rate=phi_rate, length=length, length_rate=length_rate, nominal_length=self.flyby.system.length,
            control_tension=end_tension, tension_cm=tension, zero_acceleration_tension=end_tension,
            tension_per_unit_u=float(K.tension_scale(f, self.p)), payload=payload, main_spacecraft=main,
            released=self.released, tension_controlled=False, fault=self.fault,
            stale_commands=self.stale_commands, rejected_commands=self.rejected_commands,
            finished=self.done, nondimensional=(theta, (a_rate - fd) / fd, phi, phi_rate / fd,
                                                lam, lam_rate))

    def _tension_cm(self, y) -> float:
        """Tension at the centre of mass (N)."""
        s = self.exact
        return float(tension_cm(0.0, y, s.q, s.glx, s.glw)) * s.units.force()

    def _length(self, y, fd: float):
        """(length, its rate, lambda = l / L, d lambda / df) of the tether (m, m/s; ``fd`` df/dt): the
        rigid dumbbell's, fixed."""
        return self.flyby.system.length * self.flyby.initial.length_ratio, 0.0, self.flyby.initial.length_ratio, 0.0

    def _end_tension(self, y) -> float:
        """Tension at m1's attachment: m1 (dV/dt + r1 |w|^2 u - g1) . u (N)."""
        from .exact_gravity import _g, rhs
        s = self.exact
        d = rhs(0.0, y, s.q, s.glx, s.glw)
        r1 = s.q[Q_R1]
        gx, gy, gz = _g(y[0], y[1], y[2], y[6], y[7], y[8], -r1, s.q[0])
        u = y[6:9]
        w2 = float(np.dot(y[9:12], y[9:12]))
        acc_u = float(np.dot(d[3:6], u)) + r1 * w2
        return s.q[Q_M1] * (acc_u - (gx * u[0] + gy * u[1] + gz * u[2])) * s.units.force()

    def prepare_next(self) -> bool:
        """Nothing to prepare: every step reads the flyby's one solution."""
        return False

    def advance(self, tension: float | None = None) -> StepState:
        if self.done:
            raise RuntimeError("the flyby is over")
        self.k += 1
        if not self.released:
            self.f = self._true_anomaly(self.sim_time())
            st = self.state()
            if st.tension_cm <= 0.0 or st.control_tension <= 0.0:
                self.fault = FAULT_SLACK_TETHER
            return st
        self.f = self.true_anomaly_of_step(self.k)
        return self.state()

    def release(self) -> StepState:
        if self.released:
            return self.state()
        at_cut = self.state()
        t = self.sim_time()
        (p2, v2), (p1, v1), y = self._bodies_at(t)
        mu = self.exact.units.mu
        self._bodies = (KeplerBody(p2, v2, mu), KeplerBody(p1, v1, mu))
        self._cut = y.copy()
        self._release_time = t
        self.released = True
        self.release_step = self.k
        return at_cut
