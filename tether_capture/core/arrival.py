"""Interplanetary arrival conditions and the chemical alternative, eqs (35)-(37)."""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import errors


@dataclass(frozen=True)
class Arrival:
    """A hyperbolic approach: planet's mu, excess speed and periapsis radius (SI)."""

    mu: float                 # m^3/s^2
    v_infinity: float         # m/s
    periapsis_radius: float   # m

    def __post_init__(self):
        object.__setattr__(self, "mu", errors.positive("mu_m3_s2", self.mu))
        object.__setattr__(self, "v_infinity", errors.positive("v_inf_m_s", self.v_infinity))
        object.__setattr__(self, "periapsis_radius", errors.positive("periapsis_radius_m", self.periapsis_radius))

    @property
    def eccentricity(self) -> float:
        """Eq (35): e = r_p v_inf^2 / mu + 1."""
        return self.periapsis_radius * self.v_infinity ** 2 / self.mu + 1.0

    @property
    def conic(self):
        """The approach hyperbola (core/conic.py, imported here: the arrival table needs no numba)."""
        from .conic import Conic
        return Conic(self.mu, self.eccentricity, self.periapsis_radius)

    @property
    def capture_delta_v(self) -> float:
        """Eq (36): the periapsis burn from the hyperbola to a parabola (e = 1), m/s.

        The tether case asks for e2 < 0.995 instead: the paper's modelling choice.
        """
        v_esc2 = 2.0 * self.mu / self.periapsis_radius
        return math.sqrt(v_esc2 + self.v_infinity ** 2) - math.sqrt(v_esc2)

    def propellant_mass(self, payload_mass: float, specific_impulse: float,
                        standard_gravity: float) -> float:
        """Eq (37): m_prop = m2 (exp(dv / (Isp g)) - 1), kg."""
        errors.positive("payload_mass_kg", payload_mass)
        errors.positive("specific_impulse_s", specific_impulse)
        errors.positive("standard_gravity_m_s2", standard_gravity)
        return payload_mass * math.expm1(self.capture_delta_v / (specific_impulse * standard_gravity))
