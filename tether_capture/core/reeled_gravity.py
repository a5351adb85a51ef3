"""A tether reeled from m1 under exact gravity (optimize-control --gravity exact).

The paper's eqs (13)-(15) are written for a tether deployed from m1 (its assumption 5), with the
second-order gravity gradient. Their vector form, with the gravity terms kept general:

    m dV/dt = F,   dw/dt = (G - (G.u) u) / I - |w|^2 u - 2 Phi2 (l'/l) w,   I = m* l^2,
    l'' = -Phi3 l'^2 / l + Phi2 (m* l |w|^2 + G.u / l) / M - T / M,   M = m1 (m2 + mt) / m,

G.u / l being the generalised force of gravity on l (every element at x = s l moves with s l').
With the second-order F = -mu m R / R^3 and G = mu I (3 (u.R) R / R^2 - u) / R^3 this is eqs
(13)-(15) (Phi2 m* = Phi4 M); with exact F and G it is the same deployment model under exact
point-mass gravity, its centre of mass free. The tether's mass mt stays spread over l. T is the
length mode's (kernels.control_input_from_free on the nominal conic's true anomaly at the same
time, the schedule the commanded length is written in): eq (43)'s law, a held tension, or the
elastic tether's spring (MODE_ELASTIC, core/elastic.py: a tether strained in place, Phi2 = Phi4 = 1,
Phi3 = 0 and M = m*, as kernels.set_tether_mass puts them into the parameter vector).
State y = [R (3), V (3), u (3), w (3), l, dl/dt], nondimensional as core/exact_gravity.py's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import ode
from .jitarg import RightHandSide
from .conic import true_anomaly_at
from .dense_search import dense_extremum
from .flyby import Flyby
from .kernels import (BODY_MAIN, BODY_PAYLOAD, conic_anomaly_rate, conic_of, control_input_from_free,
                      distances_from_masses, eccentricity_vector, nominal_length, tension_scale)
from .rod_gravity import EXACT_TOLERANCE, GL_POINTS, GRAVITY_EXACT, Units, _g, attitude_state, gauss_legendre, \
    gravity_model, libration_of, rod_moments

RQ_MU, RQ_M1, RQ_M2, RQ_MT, RQ_MASS, RQ_MSTAR, RQ_PHI2, RQ_PHI3, RQ_MODEL = range(9)
RQ_TIME_UNIT, RQ_LENGTH_UNIT, RQ_T_START, RQ_GL = 9, 10, 11, 12
RQ_M_AXIAL = 13    # eq (15)'s axial mass M (kernels.set_tether_mass's): m1 (m2 + mt) / m reeled from m1, m* strained
N_RQ = 14


@njit(cache=True)
def _reeled_geometry(y, q):
    """(l, r1, r2, line density mt/l, I = m* l^2), nondimensional."""
    l = y[12]
    r1, r2 = distances_from_masses(l, q[RQ_M1], q[RQ_M2], q[RQ_MT])
    return l, r1, r2, q[RQ_MT] / l, q[RQ_MSTAR] * l * l


@njit(cache=True)
def _reeled_gravity(y, q, glx, glw):
    """(F, G) on the reeled dumbbell: exact, or the second-order model's (full G, for G.u too)."""
    l, r1, r2, rhoa, I = _reeled_geometry(y, q)
    mu = q[RQ_MU]
    m1 = q[RQ_M1]
    m2 = q[RQ_M2]
    ux, uy, uz = y[6], y[7], y[8]
    if int(q[RQ_MODEL]) == GRAVITY_EXACT:
        F1x, F1y, F1z, G1x, G1y, G1z = rod_moments(y, rhoa, mu, glx, glw, -r1, 0.0)
        F2x, F2y, F2z, G2x, G2y, G2z = rod_moments(y, rhoa, mu, glx, glw, 0.0, r2)
        ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
        bx, by, bz = _g(y[0], y[1], y[2], ux, uy, uz, r2, mu)
        return (F1x + F2x + m1 * ax + m2 * bx, F1y + F2y + m1 * ay + m2 * by, F1z + F2z + m1 * az + m2 * bz,
                G1x + G2x - r1 * m1 * ax + r2 * m2 * bx, G1y + G2y - r1 * m1 * ay + r2 * m2 * by,
                G1z + G2z - r1 * m1 * az + r2 * m2 * bz)
    R2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
    R = math.sqrt(R2)
    k = -mu * q[RQ_MASS] / (R2 * R)
    c = mu * I / (R2 * R)
    cu = 3.0 * (ux * y[0] + uy * y[1] + uz * y[2]) / R2
    return k * y[0], k * y[1], k * y[2], c * (cu * y[0] - ux), c * (cu * y[1] - uy), c * (cu * y[2] - uz)


@njit(cache=True)
def _reeled_terms(t, y, q, glx, glw, p, node_f, node_lambda):
    """(F (3), G (3), the free length acceleration, the control tension T): nondimensional."""
    Fx, Fy, Fz, Gx, Gy, Gz = _reeled_gravity(y, q, glx, glw)
    l = y[12]
    ld = y[13]
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    gu = Gx * y[6] + Gy * y[7] + Gz * y[8]
    m_axial = q[RQ_M_AXIAL]
    free = -q[RQ_PHI3] * ld * ld / l + q[RQ_PHI2] * (q[RQ_MSTAR] * l * w2 + gu / l) / m_axial
    # eq (43) in SI on the nominal conic's clock: u0 makes lambda'' = 0 (in f), l'' = l' f''/f'
    tu = q[RQ_TIME_UNIT]
    lu = q[RQ_LENGTH_UNIT]
    ecc, mu_si, slr = conic_of(p)
    f = true_anomaly_at(q[RQ_T_START] + t * tu, ecc, mu_si, slr)
    fd = conic_anomaly_rate(f, ecc, mu_si, slr)
    fdd_over_fd = -2.0 * ecc * math.sin(f) * fd / (1.0 + ecc * math.cos(f))
    scale = tension_scale(f, p)
    big_l = nominal_length(p)
    ld_si = ld * lu / tu
    u0 = m_axial * (free * lu / (tu * tu) - ld_si * fdd_over_fd) / scale
    y6 = np.zeros(6)
    y6[4] = l * lu / big_l
    y6[5] = ld_si / (big_l * fd)
    tension = control_input_from_free(f, y6, p, node_f, node_lambda, u0) * scale / (lu / (tu * tu))
    return Fx, Fy, Fz, Gx, Gy, Gz, free, tension


@njit(cache=True)
def reeled_rhs(t, y, q, glx, glw, p, node_f, node_lambda):
    """d/dt of y = [R, V, u, w, l, l'] for the reeled tether (model in q[RQ_MODEL])."""
    out = np.empty(14)
    _reeled_derivative(t, y, q, glx, glw, p, node_f, node_lambda, out)
    return out


@njit(cache=True, error_model="numpy")
def reeled_rhs_into(t, y, packed, p, nodes, out):
    """``reeled_rhs`` into ``out`` with its data as the solver seam passes it: packed = [q, glx, glw]
    (q[RQ_GL] nodes each), p the flyby's kernel parameters, nodes = [node_f, node_lambda]."""
    n = int(packed[RQ_GL])
    m = nodes.shape[0] // 2
    _reeled_derivative(t, y, packed[:N_RQ], packed[N_RQ:N_RQ + n], packed[N_RQ + n:N_RQ + 2 * n], p, nodes[:m],
                       nodes[m:], out)


RHS = RightHandSide(reeled_rhs_into)


@njit(cache=True)
def _reeled_derivative(t, y, q, glx, glw, p, node_f, node_lambda, out):
    Fx, Fy, Fz, Gx, Gy, Gz, free, tension = _reeled_terms(t, y, q, glx, glw, p, node_f, node_lambda)
    l = y[12]
    ld = y[13]
    I = q[RQ_MSTAR] * l * l
    m = q[RQ_MASS]
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = Fx / m
    out[4] = Fy / m
    out[5] = Fz / m
    ux, uy, uz = y[6], y[7], y[8]
    wx, wy, wz = y[9], y[10], y[11]
    gu = Gx * ux + Gy * uy + Gz * uz
    w2 = wx * wx + wy * wy + wz * wz
    cor = 2.0 * q[RQ_PHI2] * ld / l
    out[6] = wx
    out[7] = wy
    out[8] = wz
    out[9] = (Gx - gu * ux) / I - w2 * ux - cor * wx
    out[10] = (Gy - gu * uy) / I - w2 * uy - cor * wy
    out[11] = (Gz - gu * uz) / I - w2 * uz - cor * wz
    out[12] = ld
    out[13] = free - tension / q[RQ_M_AXIAL]


@njit(cache=True)
def reeled_body(y, q, body):
    """(position, velocity) of an end mass of the reeled tether (nondimensional), with dx/dt = x l'/l."""
    _, r1, r2, _, _ = _reeled_geometry(y, q)
    x = -r1 if body == BODY_MAIN else r2
    xd = x * y[13] / y[12]
    pos = np.empty(3)
    vel = np.empty(3)
    for i in range(3):
        pos[i] = y[i] + x * y[6 + i]
        vel[i] = y[3 + i] + xd * y[6 + i] + x * y[9 + i]
    return pos, vel


@njit(cache=True)
def reeled_tension_cm(t, y, q, glx, glw, p, node_f, node_lambda):
    """Eq (29)'s tension at the centre of mass on the reeled tether (nondimensional force), as
    tension_cm: Newton's law on the segment m1 ... centre of mass, without an l'' term (as eq 29)."""
    l, r1, r2, rhoa, _ = _reeled_geometry(y, q)
    mu = q[RQ_MU]
    m1 = q[RQ_M1]
    ux, uy, uz = y[6], y[7], y[8]
    d = reeled_rhs(t, y, q, glx, glw, p, node_f, node_lambda)
    F1x, F1y, F1z, _, _, _ = rod_moments(y, rhoa, mu, glx, glw, -r1, 0.0)
    ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
    Fsu = (F1x + m1 * ax) * ux + (F1y + m1 * ay) * uy + (F1z + m1 * az) * uz
    ms = m1 + rhoa * r1
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    return ms * (d[3] * ux + d[4] * uy + d[5] * uz) + (m1 * r1 + 0.5 * rhoa * r1 * r1) * w2 - Fsu


@dataclass
class ReeledSolution:
    """A dense solution of the reeled tether under exact (or second-order) gravity."""

    sol: object
    ts: np.ndarray
    q: np.ndarray
    glx: np.ndarray
    glw: np.ndarray
    p: np.ndarray          # the flyby's kernel parameters (conic, masses, the control law)
    node_f: np.ndarray
    node_lambda: np.ndarray
    units: Units
    flyby: Flyby
    nfev: int

    def _args(self):
        return self.q, self.glx, self.glw, self.p, self.node_f, self.node_lambda

    def true_anomaly(self, t: float) -> float:
        y = self.sol(t)
        return math.atan2(y[1], y[0])

    def body_elements(self, t: float, body: int = BODY_PAYLOAD) -> dict:
        from .flyby import point_elements
        pos, vel = reeled_body(self.sol(t), self.q, body)
        return point_elements(pos * self.units.length, vel * self.units.velocity, self.units.mu)

    def eccentricity(self, t: float, body: int = BODY_PAYLOAD) -> float:
        pos, vel = reeled_body(self.sol(t), self.q, body)
        ex, ey, ez = eccentricity_vector(pos[0], pos[1], pos[2], vel[0], vel[1], vel[2], self.q[RQ_MU])
        return math.sqrt(ex * ex + ey * ey + ez * ez)

    def libration(self, t: float):
        """(theta, phi) of the tether against the local vertical of the actual centre of mass."""
        return libration_of(self.sol(t))

    def length(self, t: float) -> float:
        return float(self.sol(t)[12]) * self.units.length

    def reel_rate(self, t: float) -> float:
        return float(self.sol(t)[13]) * self.units.velocity

    def control_tension(self, t: float) -> float:
        return float(_reeled_terms(t, self.sol(t), *self._args())[7]) * self.units.force()

    def tension(self, t: float) -> float:
        return float(reeled_tension_cm(t, self.sol(t), *self._args())) * self.units.force()

    def strained_tension(self, t: float) -> float:
        """The tension at the centre of mass of a tether strained in place (N): ``tension`` (eq 29)
        less the axial inertia (m1 r1 + rho A r1^2 / 2) l''/l of the segment m1 ... centre of mass,
        as core.elastic.cm_tension for the paper's gravity."""
        y = self.sol(t)
        d = reeled_rhs(t, y, *self._args())
        l, r1, _, rhoa, _ = _reeled_geometry(y, self.q)
        axial = r1 * (self.q[RQ_M1] + 0.5 * rhoa * r1) * d[13] / l
        return float(reeled_tension_cm(t, y, *self._args()) - axial) * self.units.force()

    def extremum(self, fun, sign: float, t_end: float | None = None):
        """Global (value, t) of fun over [0, t_end] (the whole span by default), dense output."""
        ts = self.ts if t_end is None else np.append(self.ts[self.ts < t_end], t_end)
        return dense_extremum(fun, ts, sign)


def solve_reeled(flyby: Flyby, gravity: str = "exact", rtol: float = EXACT_TOLERANCE,
                 atol: float = EXACT_TOLERANCE, gl_points: int = GL_POINTS,
                 integrator: str = "compiled", params=None) -> ReeledSolution:
    """The flyby with its length mode (eq 43's law, a held tension, none, or the elastic spring)
    under ``gravity``, from f_start to the time of f_end on the nominal conic, through the solver
    seam; ``params``: the kernel parameter vector when the flyby's own (``flyby.params()``) is not
    it (core.elastic.elastic_flyby's)."""
    from .flyby import MAX_STEPS, IntegrationError
    from .kernels import MODE_ELASTIC, mass_parameters

    ode.check_args(integrator, rtol, atol)
    model = gravity_model(gravity)
    conic = flyby.conic
    units = Units.of(conic)
    s = flyby.system
    m, mstar, _, phi2, phi3, _ = mass_parameters(s.main_mass, s.payload_mass, s.tether_mass)
    m_axial = s.main_mass * (s.payload_mass + s.tether_mass) / m
    if flyby.control.mode == MODE_ELASTIC:   # strained in place: kernels.set_tether_mass's coefficients
        phi2, phi3, m_axial = 1.0, 0.0, mstar
    p = flyby.params() if params is None else params
    q = np.zeros(N_RQ)
    q[RQ_MU], q[RQ_M1], q[RQ_M2], q[RQ_MT], q[RQ_MASS], q[RQ_MSTAR] = 1.0, s.main_mass, s.payload_mass, \
        s.tether_mass, m, mstar
    q[RQ_PHI2], q[RQ_PHI3], q[RQ_MODEL] = phi2, phi3, model
    q[RQ_TIME_UNIT], q[RQ_LENGTH_UNIT] = units.time, units.length
    q[RQ_T_START], q[RQ_GL] = conic.time_from_periapsis(flyby.f_start), gl_points
    q[RQ_M_AXIAL] = m_axial
    glx, glw = gauss_legendre(gl_points)
    nf, nl = flyby.nodes()
    ic = flyby.initial
    y0 = np.concatenate([attitude_state(flyby, units),
                         [ic.length_ratio * s.length / units.length, ic.length_rate / units.velocity]])
    t_span = (conic.time_from_periapsis(flyby.f_end) - q[RQ_T_START]) / units.time
    d = ode.solve_span(integrator, RHS, 0.0, t_span, y0, (np.concatenate([q, glx, glw]), p, np.concatenate([nf, nl])),
                       rtol, atol, MAX_STEPS)
    if d.status != ode.FINISHED:
        raise IntegrationError(f"exact-gravity integration failed: {d.message}")
    return ReeledSolution(d, d.ts, q, glx, glw, p, nf, nl, units, flyby, int(d.nfev))


def controlled_summary(flyby: Flyby, gravity: str = "exact", rtol: float = 1e-10, atol: float = 1e-10) -> dict:
    """What the control optimiser reads of one controlled flyby (analysis/control.py evaluate):
    min e2 and its point (the release), and up to the release the reel rate's, control tension's,
    eq (29) tension's and length's extremes (SI), the payload's elements at the release."""
    s = solve_reeled(flyby, gravity, rtol, atol)
    e2, t_rel = s.extremum(s.eccentricity, -1.0)
    out = {"e2_min": e2, "t_release": t_rel, "f_release": s.true_anomaly(t_rel), "solution": s,
           "payload": s.body_elements(t_rel, BODY_PAYLOAD)}
    for name, fun in (("reel_rate", s.reel_rate), ("control_tension", s.control_tension),
                      ("tension_cm", s.tension), ("length", s.length)):
        out[name + "_max"] = s.extremum(fun, +1.0, t_rel)[0]
        out[name + "_min"] = s.extremum(fun, -1.0, t_rel)[0]
    return out
