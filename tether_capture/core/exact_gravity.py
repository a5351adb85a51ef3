"""A flyby of the rigid dumbbell under exact gravity (core/exact_dumbbell.py): its dense solution
through the solver seam, the summary (min e2, the tension extrema) and the sizing, eqs (30)-(31).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import errors, ode
from .dense_search import SAMPLES_PER_STEP, dense_extremum  # noqa: F401  (imported from here)
from .exact_dumbbell import (N_Q, Q_GL, Q_INERTIA, Q_M1, Q_M2, Q_MASS, Q_MODEL, Q_MU, Q_R1, Q_R2,  # noqa: F401
                             Q_RHOA, RHS, body_eccentricity, gravity_moments, initial_state, invariants,
                             parameters, rhs, rhs_into, tension_cm)
from .flyby import MAX_STEPS, Flyby, IntegrationError, point_elements, solve_args
from .kernels import BODY_MAIN, BODY_PAYLOAD
from .rod_gravity import (EXACT_TOLERANCE, GL_POINTS, GRAVITY_EXACT, GRAVITY_MODELS,  # noqa: F401
                          GRAVITY_SECOND_ORDER, Units, _g, gauss_legendre, gravity_model, libration_of)
from .sizing import SIZING_TOLERANCE, iterate_area
from .system import Material, diameter_from_area


@dataclass
class ExactSolution:
    """A dense solution of the vector model and what it needs to evaluate quantities."""

    sol: ode.DenseSolution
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
        return libration_of(self.sol(t))

    def extremum(self, fun, sign: float):
        """Global (value, t) of max (sign=+1) / min (-1) of fun(t) over the span, on the dense output."""
        return dense_extremum(fun, self.ts, sign)


def solve_exact(flyby: Flyby, tether_mass: float | None = None, gravity: str = "exact",
                integrator: str = "compiled", rtol: float = EXACT_TOLERANCE, atol: float = EXACT_TOLERANCE,
                gl_points: int = GL_POINTS) -> ExactSolution:
    """Integrate the rigid dumbbell from f_start to the time of f_end on the nominal conic, through
    the solver seam (``integrator``: a name of tether_capture/integrators.py)."""
    solve_args(flyby, integrator, rtol, atol)
    model = gravity_model(gravity)
    mt = flyby.system.tether_mass if tether_mass is None else errors.non_negative("tether_mass_kg", tether_mass)
    conic = flyby.conic
    units = Units.of(conic)
    q = parameters(flyby, mt, model, units, gl_points)
    glx, glw = gauss_legendre(gl_points)
    y0 = initial_state(flyby, units)
    t_span = (conic.time_from_periapsis(flyby.f_end) - conic.time_from_periapsis(flyby.f_start)) / units.time
    t0 = time.perf_counter()
    d = ode.solve_span(integrator, RHS, 0.0, t_span, y0, (q, glx, glw), rtol, atol, MAX_STEPS)
    if d.status != ode.FINISHED:
        raise IntegrationError(f"exact-gravity integration failed: {d.message}")
    return ExactSolution(d, d.ts, q, glx, glw, units, flyby, int(d.nfev), integrator,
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
    """Eqs (30)-(31) with this model (core.sizing.iterate_area from A = 0). The tether mass
    enters the dynamics here (centre-of-mass force and higher-order torques), so every
    iteration re-integrates."""
    t0 = time.perf_counter()
    nfev = 0

    def peak_tension(area):
        nonlocal nfev
        s = solve_exact(flyby, material.density * area * flyby.system.length, gravity, integrator, rtol, atol)
        nfev += s.nfev
        return s.extremum(s.tension, +1.0)[0]

    area, it, converged = iterate_area(peak_tension, material, 0.0, tolerance, max_iterations)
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
