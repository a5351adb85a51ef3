"""A rigid dumbbell tether under exact point-mass gravity, its centre of mass free.

The paper's eqs (13)-(15) keep the gravity-gradient torque to second order in l/R and fix
the centre of mass on a Keplerian conic. Here the same rigid system (m1 at x = -r1, m2 at
x = +r2, a uniform tether of line density rho A between them; r1, r2 as in the model notes)
moves under the exact point-mass gravity of the planet on every mass element:

    m dV/dt = F = sum_k m_k g(R + x_k u) + rho A  int_{-r1}^{r2} g(R + x u) dx,
    g(r) = -mu r / |r|^3,
    I u x du'/dt = u x G,  G = sum_k x_k m_k g(.) + rho A int x g(.) dx        (torque u x G),

with u the unit vector from m1 to m2 and I = m1 r1^2 + m2 r2^2 + rho A (r1^3 + r2^3)/3 (= m* l^2
of the paper). The rod has no inertia about its own axis, so w = du/dt obeys

    dw/dt = (G - (G.u) u) / I - |w|^2 u.

State (time as the independent variable, lengths in units of the conic's periapsis radius r_p,
time in sqrt(r_p^3 / mu)): y = [R (3), V (3), u (3), w (3)].

``GRAVITY_SECOND_ORDER`` runs the same vector equations with the paper's model: the centre of
mass on F = -mu m R / R^3 (a Keplerian conic) and the torque truncated to the second-order
gravity gradient 3 mu I (u.R) (u x R) / R^5. It reproduces eqs (13)-(14) and is how the
difference between the two gravity models is isolated.

The rod integrals use Gauss-Legendre quadrature (GL_POINTS nodes on each side of the centre
of mass); the integrand is analytic for l << R, so the quadrature error is far below the
integration tolerance (checked in test_gravity.py against twice as many nodes).

Tension at the centre of mass (x = 0, where the paper's eq 29 puts the maximum), from
Newton's law on the segment [-r1, 0]:

    T = m_s (dV/dt . u) + (m1 r1 + rho A r1^2 / 2) |w|^2 - F_s . u,   m_s = m1 + rho A r1,

F_s the exact gravity on that segment. With dV/dt = -mu R / R^3 (second-order mode) this is
eq (29) exactly; in the exact mode dV/dt = F / m.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import errors, schema
from .extrema import BOUND_SAFETY, interval_bounds
from .flyby import Flyby
from .conic import true_anomaly_at
from .kernels import (BODY_MAIN, BODY_PAYLOAD, conic_anomaly_rate, conic_of, control_input_from_free,
                      distances_from_masses, eccentricity_vector, nominal_length, tension_scale)
from .system import Material, diameter_from_area

GRAVITY_MODELS = schema.GRAVITY_MODELS
GRAVITY_SECOND_ORDER = 0
GRAVITY_EXACT = 1
EXACT_TOLERANCE = 1e-12
GL_POINTS = 8
SAMPLES_PER_STEP = 8
SIZING_TOLERANCE = 1e-7

# parameter vector (nondimensional: mu = 1, masses in kg)
Q_MU = 0
Q_M1 = 1
Q_M2 = 2
Q_RHOA = 3     # line density, kg per unit length
Q_R1 = 4
Q_R2 = 5
Q_INERTIA = 6
Q_MASS = 7
Q_MODEL = 8
Q_GL = 9       # number of Gauss-Legendre nodes per half (as float)
N_Q = 10


def gravity_model(name: str) -> int:
    key = str(name).strip().lower().replace("_", "-")
    if key not in GRAVITY_MODELS:
        raise errors.InputError("gravity", name, "one of " + ", ".join(GRAVITY_MODELS))
    return GRAVITY_EXACT if key == "exact" else GRAVITY_SECOND_ORDER


def gauss_legendre(n: int):
    return np.polynomial.legendre.leggauss(int(n))


@njit(cache=True)
def _g(Rx, Ry, Rz, ux, uy, uz, x, mu):
    """Point-mass gravity (per unit mass) at R + x u."""
    px = Rx + x * ux
    py = Ry + x * uy
    pz = Rz + x * uz
    r2 = px * px + py * py + pz * pz
    k = -mu / (r2 * math.sqrt(r2))
    return k * px, k * py, k * pz


@njit(cache=True)
def gravity_moments(y, q, glx, glw, a, b):
    """Exact gravity on the rod part x in [a, b] (no end masses): (F, G = int x g dx) times rho A."""
    return rod_moments(y, q[Q_RHOA], q[Q_MU], glx, glw, a, b)


@njit(cache=True)
def rod_moments(y, rhoa, mu, glx, glw, a, b):
    """gravity_moments for a given line density rhoa (the reeled tether's changes with l)."""
    Fx = Fy = Fz = 0.0
    Gx = Gy = Gz = 0.0
    half = 0.5 * (b - a)
    mid = 0.5 * (b + a)
    for i in range(glx.shape[0]):
        x = mid + half * glx[i]
        wgt = half * glw[i] * rhoa
        gx, gy, gz = _g(y[0], y[1], y[2], y[6], y[7], y[8], x, mu)
        Fx += wgt * gx
        Fy += wgt * gy
        Fz += wgt * gz
        Gx += wgt * x * gx
        Gy += wgt * x * gy
        Gz += wgt * x * gz
    return Fx, Fy, Fz, Gx, Gy, Gz


@njit(cache=True)
def rhs(t, y, q, glx, glw):
    """d/dt of y = [R, V, u, w] for the model in q[Q_MODEL]."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    r2 = q[Q_R2]
    m1 = q[Q_M1]
    m2 = q[Q_M2]
    out = np.empty(12)
    ux, uy, uz = y[6], y[7], y[8]
    wx, wy, wz = y[9], y[10], y[11]
    if int(q[Q_MODEL]) == GRAVITY_EXACT:
        F1x, F1y, F1z, G1x, G1y, G1z = gravity_moments(y, q, glx, glw, -r1, 0.0)
        F2x, F2y, F2z, G2x, G2y, G2z = gravity_moments(y, q, glx, glw, 0.0, r2)
        ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
        bx, by, bz = _g(y[0], y[1], y[2], ux, uy, uz, r2, mu)
        Fx = F1x + F2x + m1 * ax + m2 * bx
        Fy = F1y + F2y + m1 * ay + m2 * by
        Fz = F1z + F2z + m1 * az + m2 * bz
        Gx = G1x + G2x - r1 * m1 * ax + r2 * m2 * bx
        Gy = G1y + G2y - r1 * m1 * ay + r2 * m2 * by
        Gz = G1z + G2z - r1 * m1 * az + r2 * m2 * bz
        m = q[Q_MASS]
        out[3] = Fx / m
        out[4] = Fy / m
        out[5] = Fz / m
    else:
        R2 = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
        R = math.sqrt(R2)
        k = -mu / (R2 * R)
        out[3] = k * y[0]
        out[4] = k * y[1]
        out[5] = k * y[2]
        # second-order gravity gradient: G = 3 mu I (u.R) R / R^5 (its u-component does not matter)
        c = 3.0 * mu * q[Q_INERTIA] * (ux * y[0] + uy * y[1] + uz * y[2]) / (R2 * R2 * R)
        Gx = c * y[0]
        Gy = c * y[1]
        Gz = c * y[2]
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    I = q[Q_INERTIA]
    gu = Gx * ux + Gy * uy + Gz * uz
    w2 = wx * wx + wy * wy + wz * wz
    out[6] = wx
    out[7] = wy
    out[8] = wz
    out[9] = (Gx - gu * ux) / I - w2 * ux
    out[10] = (Gy - gu * uy) / I - w2 * uy
    out[11] = (Gz - gu * uz) / I - w2 * uz
    return out


@njit(cache=True)
def tension_cm(t, y, q, glx, glw):
    """Tension at the centre of mass (nondimensional force), see the module docstring."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    m1 = q[Q_M1]
    rhoa = q[Q_RHOA]
    ux, uy, uz = y[6], y[7], y[8]
    d = rhs(t, y, q, glx, glw)
    F1x, F1y, F1z, _, _, _ = gravity_moments(y, q, glx, glw, -r1, 0.0)
    ax, ay, az = _g(y[0], y[1], y[2], ux, uy, uz, -r1, mu)
    Fsu = (F1x + m1 * ax) * ux + (F1y + m1 * ay) * uy + (F1z + m1 * az) * uz
    ms = m1 + rhoa * r1
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    return ms * (d[3] * ux + d[4] * uy + d[5] * uz) + (m1 * r1 + 0.5 * rhoa * r1 * r1) * w2 - Fsu


@njit(cache=True)
def invariants(y, q, glx, glw):
    """(energy, angular momentum 3-vector) of the exact model (nondimensional): both are
    conserved, since the planet's field is conservative and central."""
    mu = q[Q_MU]
    r1 = q[Q_R1]
    r2 = q[Q_R2]
    m = q[Q_MASS]
    I = q[Q_INERTIA]
    U = 0.0
    for lo, hi in ((-r1, 0.0), (0.0, r2)):
        half = 0.5 * (hi - lo)
        mid = 0.5 * (hi + lo)
        for i in range(glx.shape[0]):
            x = mid + half * glx[i]
            px = y[0] + x * y[6]
            py = y[1] + x * y[7]
            pz = y[2] + x * y[8]
            U -= half * glw[i] * q[Q_RHOA] * mu / math.sqrt(px * px + py * py + pz * pz)
    for x, mk in ((-r1, q[Q_M1]), (r2, q[Q_M2])):
        px = y[0] + x * y[6]
        py = y[1] + x * y[7]
        pz = y[2] + x * y[8]
        U -= mk * mu / math.sqrt(px * px + py * py + pz * pz)
    v2 = y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
    w2 = y[9] * y[9] + y[10] * y[10] + y[11] * y[11]
    energy = 0.5 * m * v2 + 0.5 * I * w2 + U
    h = np.empty(3)
    h[0] = m * (y[1] * y[5] - y[2] * y[4]) + I * (y[7] * y[11] - y[8] * y[10])
    h[1] = m * (y[2] * y[3] - y[0] * y[5]) + I * (y[8] * y[9] - y[6] * y[11])
    h[2] = m * (y[0] * y[4] - y[1] * y[3]) + I * (y[6] * y[10] - y[7] * y[9])
    return energy, h


@njit(cache=True)
def body_eccentricity(y, q, body):
    """Osculating eccentricity (eq 20) of an end mass (nondimensional, mu = 1)."""
    x = -q[Q_R1] if body == BODY_MAIN else q[Q_R2]
    ex, ey, ez = eccentricity_vector(y[0] + x * y[6], y[1] + x * y[7], y[2] + x * y[8],
                                     y[3] + x * y[9], y[4] + x * y[10], y[5] + x * y[11], q[Q_MU])
    return math.sqrt(ex * ex + ey * ey + ez * ez)


# --- problem set-up --------------------------------------------------------------------
@dataclass(frozen=True)
class Units:
    length: float   # m (the conic's periapsis radius)
    time: float     # s
    mu: float       # m^3/s^2

    @property
    def velocity(self) -> float:
        return self.length / self.time

    def force(self) -> float:
        """N per (kg x nondimensional acceleration)."""
        return self.length / self.time ** 2


def parameters(flyby: Flyby, tether_mass: float, model: int, units: Units, gl_points: int = GL_POINTS):
    s = flyby.system
    L = s.length * flyby.initial.length_ratio
    r1, r2 = distances_from_masses(L, s.main_mass, s.payload_mass, tether_mass)
    rhoa = tether_mass / s.length          # the tether's line density (kg/m), fixed material
    q = np.zeros(N_Q)
    q[Q_MU] = 1.0
    q[Q_M1] = s.main_mass
    q[Q_M2] = s.payload_mass
    q[Q_RHOA] = rhoa * units.length
    q[Q_R1] = r1 / units.length
    q[Q_R2] = r2 / units.length
    q[Q_INERTIA] = (s.main_mass * r1 ** 2 + s.payload_mass * r2 ** 2 + rhoa * (r1 ** 3 + r2 ** 3) / 3.0) \
        / units.length ** 2
    q[Q_MASS] = s.main_mass + s.payload_mass + rhoa * L
    q[Q_MODEL] = model
    q[Q_GL] = gl_points
    return q


def _attitude_state(flyby: Flyby, units: Units) -> np.ndarray:
    """[R, V, u, w] at f_start: the centre of mass on the conic, u and du/dt from (theta, phi)."""
    f0 = flyby.f_start
    pos, vel = flyby.conic.state(f0)
    fd = flyby.conic.anomaly_rate(f0)
    ic = flyby.initial
    a = f0 + ic.theta
    ad = fd + ic.theta_rate
    ph, phd = ic.phi, ic.phi_rate
    u = np.array([math.cos(ph) * math.cos(a), math.cos(ph) * math.sin(a), math.sin(ph)])
    w = (ad * math.cos(ph) * np.array([-math.sin(a), math.cos(a), 0.0])
         + phd * np.array([-math.sin(ph) * math.cos(a), -math.sin(ph) * math.sin(a), math.cos(ph)]))
    return np.concatenate([pos / units.length, vel / units.velocity, u, w * units.time])


def initial_state(flyby: Flyby, units: Units) -> np.ndarray:
    """Centre of mass on the conic at f_start; u and du/dt from (theta, phi) and their rates."""
    if flyby.control.varies_length or flyby.initial.length_rate != 0.0:
        raise errors.InputError("length_mode", flyby.control.mode, "rigid (0) for the exact-gravity model")
    return _attitude_state(flyby, units)


@dataclass
class ExactSolution:
    """A dense solution of the vector model and what it needs to evaluate quantities."""

    sol: object            # scipy OdeSolution
    ts: np.ndarray         # accepted step times (nondimensional)
    q: np.ndarray
    glx: np.ndarray
    glw: np.ndarray
    units: Units
    flyby: Flyby
    nfev: int
    integrator: str
    wall_s: float

    def state(self, t: float) -> np.ndarray:
        return self.sol(t)

    def time_s(self, t: float) -> float:
        return self.units.time * t + self.flyby.conic.time_from_periapsis(self.flyby.f_start)

    def true_anomaly(self, t: float) -> float:
        y = self.sol(t)
        return math.atan2(y[1], y[0])

    def eccentricity(self, t: float, body: int = BODY_PAYLOAD) -> float:
        return float(body_eccentricity(self.sol(t), self.q, body))

    def body_elements(self, t: float, body: int = BODY_PAYLOAD) -> dict:
        """Osculating elements of an end mass (SI), as core.flyby.point_elements gives them."""
        from .flyby import point_elements
        y = self.sol(t)
        x = -self.q[Q_R1] if body == BODY_MAIN else self.q[Q_R2]
        pos = (y[0:3] + x * y[6:9]) * self.units.length
        vel = (y[3:6] + x * y[9:12]) * self.units.velocity
        return point_elements(pos, vel, self.units.mu)

    def columns(self, samples: int) -> dict:
        """A trajectory table, uniform in time: what simulate writes for this model."""
        ts = np.linspace(0.0, self.ts[-1], int(samples))
        lib = [self.libration(t) for t in ts]
        return {"time_s": ts * self.units.time, "true_anomaly_deg": [math.degrees(self.true_anomaly(t)) for t in ts],
                "theta_deg": [math.degrees(a) for a, _ in lib], "phi_deg": [math.degrees(b) for _, b in lib],
                "radius_m": [float(np.linalg.norm(self.sol(t)[:3])) * self.units.length for t in ts],
                "payload_e": [self.eccentricity(t, BODY_PAYLOAD) for t in ts],
                "main_e": [self.eccentricity(t, BODY_MAIN) for t in ts],
                "tension_cm_n": [self.tension(t) for t in ts]}

    def tension(self, t: float) -> float:
        """Tension at the centre of mass, N."""
        return float(tension_cm(t, self.sol(t), self.q, self.glx, self.glw)) * self.units.force()

    def libration(self, t: float):
        """(theta, phi) of the tether against the local vertical of the actual centre of mass."""
        y = self.sol(t)
        f = math.atan2(y[1], y[0])
        phi = math.asin(max(-1.0, min(1.0, y[8])))
        return math.remainder(math.atan2(y[7], y[6]) - f, 2.0 * math.pi), phi

    def extremum(self, fun, sign: float):
        """Global (value, t) of max (sign=+1) / min (-1) of fun(t) over the span, on the dense output."""
        return dense_extremum(fun, self.ts, sign)


def dense_extremum(fun, ts, sign: float, samples_per_step: int = SAMPLES_PER_STEP):
    """Global (value, t) of the max (sign=+1) or min (-1) of a continuous fun(t) over [ts[0], ts[-1]].

    The rule of core/extrema.py, for a Python callable: samples inside every
    accepted step, a curvature bound on every sub-interval, and a Brent
    refinement of every sub-interval whose bound can beat the best value found
    (refining only around the best few samples misses peaks inside wide steps).
    """
    from scipy.optimize import minimize_scalar

    grid = np.concatenate([np.linspace(ts[k], ts[k + 1], samples_per_step, endpoint=False)
                           for k in range(len(ts) - 1)] + [ts[-1:]])
    vals = np.array([sign * fun(t) for t in grid])
    k_best = int(np.argmax(vals))
    best_v, best_t = float(vals[k_best]), float(grid[k_best])
    if len(grid) < 2:
        return sign * best_v, best_t
    bounds = interval_bounds(grid, vals, BOUND_SAFETY)
    # the sub-intervals next to the best sample first, so that most others are pruned
    order = sorted(range(len(bounds)), key=lambda j: (abs(j - k_best) > 1, -bounds[j]))
    for j in order:
        if not bounds[j] > best_v:
            continue
        lo, hi = grid[j], grid[j + 1]
        r = minimize_scalar(lambda x: -sign * fun(x), bounds=(lo, hi), method="bounded",
                            options={"xatol": 1e-12 * max(1.0, abs(hi))})
        if -r.fun > best_v:
            best_v, best_t = float(-r.fun), float(r.x)
    return sign * best_v, best_t


def solve_exact(flyby: Flyby, tether_mass: float | None = None, gravity: str = "exact",
                integrator: str = "compiled", rtol: float = EXACT_TOLERANCE, atol: float = EXACT_TOLERANCE,
                gl_points: int = GL_POINTS) -> ExactSolution:
    """Integrate the rigid dumbbell from f_start to the time of f_end on the nominal conic.

    ``integrator``: "compiled" (scipy DOP853 on the numba-compiled right-hand side) or "scipy"
    (the same source run by the Python interpreter, the reference path).
    """
    from scipy.integrate import solve_ivp

    schema.check_solver(integrator, rtol, atol)
    model = gravity_model(gravity)
    mt = flyby.system.tether_mass if tether_mass is None else errors.non_negative("tether_mass_kg", tether_mass)
    conic = flyby.conic
    units = Units(conic.periapsis_radius, math.sqrt(conic.periapsis_radius ** 3 / conic.mu), conic.mu)
    q = parameters(flyby, mt, model, units, gl_points)
    glx, glw = gauss_legendre(gl_points)
    y0 = initial_state(flyby, units)
    t_span = (conic.time_from_periapsis(flyby.f_end) - conic.time_from_periapsis(flyby.f_start)) / units.time
    f = rhs if integrator == "compiled" else rhs.py_func
    t0 = time.perf_counter()
    res = solve_ivp(lambda t, y: f(t, y, q, glx, glw), (0.0, t_span), y0, method="DOP853", rtol=rtol,
                    atol=atol, dense_output=True)
    if res.status != 0:
        from .flyby import IntegrationError
        raise IntegrationError(f"exact-gravity integration failed: {res.message}")
    return ExactSolution(res.sol, res.t, q, glx, glw, units, flyby, int(res.nfev), integrator,
                         time.perf_counter() - t0)


@dataclass(frozen=True)
class ExactSummary:
    gravity: str
    e2_min: float
    t_at_e2_min: float        # s from the start
    f_at_e2_min: float        # rad, the actual centre of mass's true anomaly there
    tension_max: float        # N
    f_at_tension_max: float
    tension_min: float
    tether_mass: float
    diameter: float
    iterations: int
    converged: bool
    rhs_evaluations: int
    wall_s: float
    solution: ExactSolution


def summarize_exact(s: ExactSolution, tether_mass: float, diameter: float = math.nan, iterations: int = 0,
                    converged: bool = True, gravity: str = "exact", t_start: float | None = None) -> ExactSummary:
    e2, te = s.extremum(lambda t: s.eccentricity(t), -1.0)
    tmax, tm = s.extremum(s.tension, +1.0)
    tmin, _ = s.extremum(s.tension, -1.0)
    wall = s.wall_s if t_start is None else time.perf_counter() - t_start
    return ExactSummary(gravity, e2, te * s.units.time, s.true_anomaly(te), tmax, s.true_anomaly(tm), tmin,
                        tether_mass, diameter, iterations, converged, s.nfev, wall, s)


def simulate_exact(flyby: Flyby, gravity: str = "exact", integrator: str = "compiled",
                   rtol: float = EXACT_TOLERANCE, atol: float = EXACT_TOLERANCE) -> ExactSummary:
    """One flyby with the flyby's tether mass: min e2 and the tension extrema."""
    t0 = time.perf_counter()
    s = solve_exact(flyby, None, gravity, integrator, rtol, atol)
    return summarize_exact(s, flyby.system.tether_mass, gravity=gravity, t_start=t0)


def size_exact(flyby: Flyby, material: Material, gravity: str = "exact", integrator: str = "compiled",
               rtol: float = EXACT_TOLERANCE, atol: float = EXACT_TOLERANCE,
               tolerance: float = SIZING_TOLERANCE, max_iterations: int = 50) -> ExactSummary:
    """Eqs (30)-(31) with this model: A <- F T_max(A) / sigma_ut from A = 0. The tether mass
    enters the dynamics here (centre-of-mass force and higher-order torques), so every
    iteration re-integrates."""
    t0 = time.perf_counter()
    area = 0.0
    converged = False
    it = 0
    nfev = 0
    for it in range(1, max_iterations + 1):
        s = solve_exact(flyby, material.density * area * flyby.system.length, gravity, integrator, rtol, atol)
        nfev += s.nfev
        tmax, _ = s.extremum(s.tension, +1.0)
        new_area = material.area_for(tmax)
        if new_area <= 0.0:
            area = new_area
            break
        change = abs(new_area - area) / new_area
        area = new_area
        if change < tolerance:
            converged = True
            break
    area = max(area, 0.0)
    mass = material.density * area * flyby.system.length
    s = solve_exact(flyby, mass, gravity, integrator, rtol, atol)
    out = summarize_exact(s, mass, diameter_from_area(area), it, converged, gravity, t0)
    return ExactSummary(**{**out.__dict__, "rhs_evaluations": nfev + s.nfev})


def exact_sizing_row(flyby: Flyby, material: Material, integrator: str = "compiled") -> dict:
    """One grid point of the search (analysis/search.py FIELDS) sized with exact gravity: the
    mass, min e2 and its true anomaly, the tension extrema, and the payload's apoapsis at min e2."""
    r = size_exact(flyby, material, "exact", integrator)
    s = r.solution
    return {"tether_mass_kg": r.tether_mass, "diameter_mm": r.diameter * 1e3, "e2_min": r.e2_min,
            "f_at_e2_min_deg": math.degrees(r.f_at_e2_min), "tension_max_n": r.tension_max,
            "tension_min_n": r.tension_min, "iterations": float(r.iterations), "converged": float(r.converged),
            "apoapsis_m": s.body_elements(r.t_at_e2_min / s.units.time)["apoapsis_m"]}


# --- a reeled tether under exact gravity (optimize-control --gravity exact) -------------------
# The paper's eqs (13)-(15) are written for a tether deployed from m1 (its assumption 5), with the
# second-order gravity gradient. Their vector form, with the gravity terms kept general:
#
#     m dV/dt = F,   dw/dt = (G - (G.u) u) / I - |w|^2 u - 2 Phi2 (l'/l) w,   I = m* l^2,
#     l'' = -Phi3 l'^2 / l + Phi2 (m* l |w|^2 + G.u / l) / M - T / M,   M = m1 (m2 + mt) / m,
#
# G.u / l being the generalised force of gravity on l (every element at x = s l moves with s l').
# With the second-order F = -mu m R / R^3 and G = mu I (3 (u.R) R / R^2 - u) / R^3 this is eqs
# (13)-(15) (Phi2 m* = Phi4 M); with exact F and G it is the same deployment model under exact
# point-mass gravity, its centre of mass free. The tether's mass mt stays spread over l. T is the
# controller's: eq (43) on the nominal conic's true anomaly at the same time (the schedule the
# commanded length is written in), through kernels.control_input_from_free.
# State y = [R (3), V (3), u (3), w (3), l, dl/dt], nondimensional as above.
RQ_MU, RQ_M1, RQ_M2, RQ_MT, RQ_MASS, RQ_MSTAR, RQ_PHI2, RQ_PHI3, RQ_MODEL = range(9)
RQ_TIME_UNIT, RQ_LENGTH_UNIT, RQ_T_START, RQ_GL = 9, 10, 11, 12
N_RQ = 13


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
    m_axial = q[RQ_M1] * (q[RQ_M2] + q[RQ_MT]) / q[RQ_MASS]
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
    Fx, Fy, Fz, Gx, Gy, Gz, free, tension = _reeled_terms(t, y, q, glx, glw, p, node_f, node_lambda)
    l = y[12]
    ld = y[13]
    I = q[RQ_MSTAR] * l * l
    m = q[RQ_MASS]
    out = np.empty(14)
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
    out[13] = free - tension * q[RQ_MASS] / (q[RQ_M1] * (q[RQ_M2] + q[RQ_MT]))
    return out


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

    def length(self, t: float) -> float:
        return float(self.sol(t)[12]) * self.units.length

    def reel_rate(self, t: float) -> float:
        return float(self.sol(t)[13]) * self.units.velocity

    def control_tension(self, t: float) -> float:
        return float(_reeled_terms(t, self.sol(t), *self._args())[7]) * self.units.force()

    def tension(self, t: float) -> float:
        return float(reeled_tension_cm(t, self.sol(t), *self._args())) * self.units.force()

    def extremum(self, fun, sign: float, t_end: float | None = None):
        """Global (value, t) of fun over [0, t_end] (the whole span by default), dense output."""
        ts = self.ts if t_end is None else np.append(self.ts[self.ts < t_end], t_end)
        return dense_extremum(fun, ts, sign)


def solve_reeled(flyby: Flyby, gravity: str = "exact", rtol: float = EXACT_TOLERANCE,
                 atol: float = EXACT_TOLERANCE, gl_points: int = GL_POINTS) -> ReeledSolution:
    """The flyby with its length mode (eq 43's law, a held tension or none) under ``gravity``,
    from f_start to the time of f_end on the nominal conic (scipy DOP853, compiled right-hand side)."""
    from scipy.integrate import solve_ivp

    from .kernels import mass_parameters

    schema.check_solver("compiled", rtol, atol)
    model = gravity_model(gravity)
    conic = flyby.conic
    units = Units(conic.periapsis_radius, math.sqrt(conic.periapsis_radius ** 3 / conic.mu), conic.mu)
    s = flyby.system
    m, mstar, _, phi2, phi3, _ = mass_parameters(s.main_mass, s.payload_mass, s.tether_mass)
    q = np.zeros(N_RQ)
    q[RQ_MU], q[RQ_M1], q[RQ_M2], q[RQ_MT], q[RQ_MASS], q[RQ_MSTAR] = 1.0, s.main_mass, s.payload_mass, \
        s.tether_mass, m, mstar
    q[RQ_PHI2], q[RQ_PHI3], q[RQ_MODEL] = phi2, phi3, model
    q[RQ_TIME_UNIT], q[RQ_LENGTH_UNIT] = units.time, units.length
    q[RQ_T_START], q[RQ_GL] = conic.time_from_periapsis(flyby.f_start), gl_points
    glx, glw = gauss_legendre(gl_points)
    p = flyby.params()
    nf, nl = flyby.nodes()
    ic = flyby.initial
    y0 = np.concatenate([_attitude_state(flyby, units),
                         [ic.length_ratio * s.length / units.length, ic.length_rate / units.velocity]])
    t_span = (conic.time_from_periapsis(flyby.f_end) - q[RQ_T_START]) / units.time
    res = solve_ivp(lambda t, y: reeled_rhs(t, y, q, glx, glw, p, nf, nl), (0.0, t_span), y0, method="DOP853",
                    rtol=rtol, atol=atol, dense_output=True)
    if res.status != 0:
        from .flyby import IntegrationError
        raise IntegrationError(f"exact-gravity integration failed: {res.message}")
    return ReeledSolution(res.sol, res.t, q, glx, glw, p, nf, nl, units, flyby, int(res.nfev))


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
