"""Stability against the Sun: the planet's Hill radius and the payload's apoapsis in its units.

The Hill radius of a planet of mass m_p on a heliocentric orbit of semi-major axis a_p is
r_H = a_p (m_p / 3 M_sun)^(1/3): the distance of the Sun-planet L1/L2 points to first order
in (m_p / M_sun)^(1/3). A released payload whose apoapsis reaches a sizable fraction of it
is pulled away by the Sun's tide (see core/capture.py for the criterion, core/threebody.py
for the check by propagation).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import errors


def hill_radius(semi_major_axis: float, planet_mass: float, sun_mass: float) -> float:
    """r_H = a_p (m_p / 3 M_sun)^(1/3), m (any consistent mass unit)."""
    a = errors.positive("semi_major_axis_m", semi_major_axis)
    m = errors.positive("planet_mass_kg", planet_mass)
    s = errors.positive("sun_mass_kg", sun_mass)
    return a * (m / (3.0 * s)) ** (1.0 / 3.0)


def apoapsis_over_hill(apoapsis: float | None, hill: float) -> float:
    """The payload's apoapsis in Hill radii: inf when the orbit is unbound (no apoapsis)."""
    errors.positive("hill_radius_m", hill)
    if apoapsis is None or not math.isfinite(apoapsis) or apoapsis < 0.0:
        return math.inf
    return apoapsis / hill


def apoapsis_radius(periapsis: float, eccentricity: float) -> float:
    """r_a = r_p (1 + e) / (1 - e) for e < 1; inf otherwise."""
    if not (math.isfinite(eccentricity) and eccentricity < 1.0):
        return math.inf
    return periapsis * (1.0 + eccentricity) / (1.0 - eccentricity)


def periapsis_radius(apoapsis: float, eccentricity: float) -> float:
    """r_p = r_a (1 - e) / (1 + e), apoapsis_radius inverted; nan when there is no apoapsis."""
    if not (math.isfinite(apoapsis) and math.isfinite(eccentricity) and eccentricity < 1.0):
        return math.nan
    return apoapsis * (1.0 - eccentricity) / (1.0 + eccentricity)


@dataclass(frozen=True)
class Heliocentric:
    """A planet's heliocentric orbit (circular in the three-body check) and masses."""

    semi_major_axis: float   # m
    planet_mass: float       # kg
    sun_mass: float          # kg
    planet_radius: float     # m (mean radius)
    gravitational_constant: float = 6.6743e-11
    atmosphere_margin: float = 0.0   # m above planet_radius that nothing may go below (core/capture.py)

    @property
    def hill_radius(self) -> float:
        return hill_radius(self.semi_major_axis, self.planet_mass, self.sun_mass)

    @property
    def sphere_of_influence(self) -> float:
        """Laplace's sphere of influence a_p (m_p / M_sun)^(2/5), m: inside it the planet's two-body
        hyperbola, perturbed by the Sun, is the better description of the motion (patched conics)."""
        return self.semi_major_axis * (self.planet_mass / self.sun_mass) ** 0.4

    @property
    def clearance_radius(self) -> float:
        """The lowest radius anything may reach: the surface plus the atmosphere margin, m."""
        return self.planet_radius + self.atmosphere_margin

    @property
    def sun_mu(self) -> float:
        return self.gravitational_constant * self.sun_mass

    @property
    def mass_ratio(self) -> float:
        """mu* = m_p / (M_sun + m_p) of the restricted three-body problem."""
        return self.planet_mass / (self.sun_mass + self.planet_mass)
