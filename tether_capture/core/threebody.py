"""The payload after release in the Sun-planet circular restricted three-body problem.

Frame: planet-centred, rotating with the planet's circular heliocentric orbit at
n = sqrt(G (M_sun + m_p) / a^3); the Sun sits at -a x, the planet moves along +y,
z is the heliocentric orbit normal. The payload is a massless particle:

    rho'' = -2 n z x rho' + n^2 (rho_xy + c x) - mu_p rho/|rho|^3 - mu_s (rho + a x)/|rho + a x|^3,

c = a M_sun / (M_sun + m_p) the planet's distance from the barycentre. Its first
integral, the Jacobi constant

    C = n^2 |rho_xy + c x|^2 + 2 mu_p/|rho| + 2 mu_s/|rho + a x| - |rho'|^2,

is evaluated without its large constant part (C - n^2 c^2 - 2 mu_s / a) so that its
conservation can be checked to many digits. Internally lengths are in units of the
payload's periapsis radius and time in sqrt(r_p^3 / mu_p); the equations are core/crtbp.py's,
integrated through the solver
seam (core/ode.py, the integrator by its name) at rtol = atol = 1e-12.

Outcomes: "escaped" (the payload passes ESCAPE_HILL_RADII Hill radii), "impacted" (below
the planet's radius plus its atmosphere margin, core.hill.Heliocentric.clearance_radius), or
"bound" for the whole span.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import errors, ode, schema
from .crtbp import RHS, crtbp_rhs, jacobi_reduced  # noqa: F401  (crtbp_rhs imported from here)
from .hill import Heliocentric

ESCAPE_HILL_RADII = 3.0
DEFAULT_ORBITS = 10
THREEBODY_TOLERANCE = 1e-12

@dataclass
class Propagation:
    """A propagated payload: samples (SI), outcome and the invariant's drift."""

    t: np.ndarray              # s, every accepted step
    position: np.ndarray       # m, (n, 3), planet-centred rotating frame
    velocity: np.ndarray       # m/s, rotating frame
    outcome: str               # escaped | impacted | bound
    t_end: float               # s, when the outcome was decided (or the span's end)
    orbits_requested: float    # the span in two-body periods of the released orbit
    period: float              # s, two-body period at release (inf when unbound)
    hill_radius: float         # m
    jacobi: np.ndarray         # reduced Jacobi constant at the samples (nondimensional)
    periapsis_passages: int
    max_distance: float        # m
    min_distance: float        # m

    @property
    def jacobi_drift(self) -> float:
        """max |C - C0| / max(|C0|, 1) over the samples."""
        c0 = self.jacobi[0]
        return float(np.max(np.abs(self.jacobi - c0)) / max(abs(c0), 1.0))

    @property
    def stays_bound(self) -> bool:
        return self.outcome == "bound"

    @property
    def orbits_completed(self) -> float:
        return self.t_end / self.period if math.isfinite(self.period) else 0.0

    def as_dict(self) -> dict:
        return {"outcome": self.outcome, "t_end_s": self.t_end, "t_end_days": self.t_end / 86400.0,
                "orbits_requested": self.orbits_requested,
                "period_days": self.period / 86400.0 if math.isfinite(self.period) else None,
                "orbits_completed": self.orbits_completed, "periapsis_passages": self.periapsis_passages,
                "max_distance_hill": self.max_distance / self.hill_radius,
                "min_distance_km": self.min_distance / 1e3, "jacobi_drift": self.jacobi_drift}


def inertial_to_rotating_velocity(position, velocity, n):
    """rho' = v - n z x rho (the frames coincide at the release instant)."""
    p = np.asarray(position, float)
    v = np.asarray(velocity, float)
    return v - n * np.array([-p[1], p[0], 0.0])


def two_body_period(position, velocity, mu) -> float:
    r = float(np.linalg.norm(position))
    v2 = float(np.dot(velocity, velocity))
    energy = 0.5 * v2 - mu / r
    if energy >= 0.0:
        return math.inf
    a = -mu / (2.0 * energy)
    return 2.0 * math.pi * math.sqrt(a ** 3 / mu)


def propagate(position, velocity, planet_mu: float, helio: Heliocentric, orbits: float = DEFAULT_ORBITS,
              duration: float | None = None, rtol: float = THREEBODY_TOLERANCE,
              atol: float = THREEBODY_TOLERANCE, escape_hill_radii: float = ESCAPE_HILL_RADII,
              sun: bool = True, integrator: str = "compiled") -> Propagation:
    """Propagate a payload released at ``position``/``velocity`` (m, m/s; planet-centred,
    inertial axes that coincide with the rotating frame's at release).

    The span is ``orbits`` two-body periods of the released orbit, or ``duration`` s.
    ``sun=False`` switches the Sun off (a two-body check of the same code).
    """
    ode.check_args(integrator, rtol, atol)
    mu_p = errors.positive("planet_mu_m3_s2", planet_mu)
    pos = np.asarray(position, float)
    vel = np.asarray(velocity, float)
    period = two_body_period(pos, vel, mu_p)
    requested = orbits
    if duration is None:
        errors.positive("orbits", orbits)
        if not math.isfinite(period):
            period_for_span = 2.0 * math.pi * math.sqrt(helio.hill_radius ** 3 / mu_p)
            duration = orbits * period_for_span
        else:
            duration = orbits * period
    else:
        requested = duration / period if math.isfinite(period) else 0.0
    errors.positive("duration_s", duration)
    # units: the released orbit's periapsis radius and sqrt(r_p^3 / mu_p)
    h = np.cross(pos, vel)
    e_vec = np.cross(vel, h) / mu_p - pos / float(np.linalg.norm(pos))
    e = float(np.linalg.norm(e_vec))
    slr = float(h @ h) / mu_p
    rp = slr / (1.0 + e)
    T = math.sqrt(rp ** 3 / mu_p)
    V = rp / T
    mu_s = helio.sun_mu if sun else 0.0
    a = helio.semi_major_axis
    n = math.sqrt((helio.sun_mu + mu_p) / a ** 3) if sun else 0.0
    c = a * helio.sun_mu / (helio.sun_mu + mu_p) if sun else 0.0
    q = np.array([n * T, c / rp, a / rp, mu_s * T * T / rp ** 3, 1.0])
    y0 = np.concatenate([pos / rp, inertial_to_rotating_velocity(pos, vel, n) / V])
    rh = helio.hill_radius
    r_escape = escape_hill_radii * rh / rp
    r_impact = helio.clearance_radius / rp

    def escape(t, y):
        return y[0] * y[0] + y[1] * y[1] + y[2] * y[2] - r_escape * r_escape
    escape.terminal = True
    escape.direction = 1

    def impact(t, y):
        return y[0] * y[0] + y[1] * y[1] + y[2] * y[2] - r_impact * r_impact
    impact.terminal = True
    impact.direction = -1

    def periapsis(t, y):
        return y[0] * y[3] + y[1] * y[4] + y[2] * y[5]
    periapsis.direction = 1

    res = ode.solve_span(integrator, RHS, 0.0, duration / T, y0, (q, q, q), rtol, atol,
                         events=(escape, impact, periapsis))
    if res.status != ode.FINISHED:
        raise RuntimeError(f"three-body propagation failed: {res.message}")
    outcome = "bound"
    if len(res.t_events[0]):
        outcome = "escaped"
    elif len(res.t_events[1]):
        outcome = "impacted"
    ys = res.ys
    r = np.sqrt(np.sum(ys[:, :3] ** 2, axis=1))
    jac = np.array([jacobi_reduced(y, q) for y in ys])
    return Propagation(res.ts * T, ys[:, :3] * rp, ys[:, 3:] * V, outcome, float(res.ts[-1] * T),
                       float(requested), period, rh, jac, int(len(res.t_events[2])), float(r.max() * rp), float(r.min() * rp))


def flyby_plane_rotation(eccentricity: float, v_inf_along_planet_velocity: bool) -> float:
    """Angle (rad) about z that turns the flyby's perifocal frame (periapsis +x) into the
    rotating frame so that the incoming asymptote's velocity points along +y (the planet's
    heliocentric velocity; a Hohmann arrival at an inner planet, which the spacecraft
    overtakes) or along -y (an outer planet, which catches the spacecraft up)."""
    schema.ARGUMENTS["hyperbolic_eccentricity"].within(eccentricity, "eccentricity")
    # velocity direction on the incoming asymptote, f -> -acos(-1/e): (sqrt(1 - 1/e^2), e - 1/e)
    vin = math.atan2(eccentricity - 1.0 / eccentricity, math.sqrt(1.0 - 1.0 / eccentricity ** 2))
    target = 0.5 * math.pi if v_inf_along_planet_velocity else -0.5 * math.pi
    return target - vin


def rotate_z(vec, angle):
    c, s = math.cos(angle), math.sin(angle)
    v = np.asarray(vec, float)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def orientations_check(position, velocity, planet_mu: float, helio: Heliocentric, first_rotation: float,
                       orbits: float = DEFAULT_ORBITS, orientations: int = 12, integrator: str = "compiled") -> list:
    """``propagate`` the released payload in ``orientations`` evenly spaced rotations of its apse
    line about z, the first by ``first_rotation`` (rad): [(rotation from the first, deg; Propagation)]."""
    n = errors.integer_at_least("orientations", orientations, 1)
    runs = []
    for k in range(n):
        extra = 2.0 * math.pi * k / n
        psi = first_rotation + extra
        runs.append((math.degrees(extra), propagate(rotate_z(position, psi), rotate_z(velocity, psi), planet_mu,
                                                    helio, orbits=orbits, integrator=integrator)))
    return runs


def survival_of(runs: list, orbits: float):
    """core.capture.Survival of orientations_check's runs."""
    from .capture import Survival

    outcomes = [pr.outcome for _, pr in runs]
    return Survival(len(runs), float(orbits), outcomes.count("escaped"), outcomes.count("impacted"))
