"""The tethered system: end masses, tether length and tether mass or material."""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import errors
from . import schema


@dataclass(frozen=True)
class Material:
    """Tether material: ultimate strength sigma_ut, density rho, safety factor F."""

    strength: float        # Pa
    density: float         # kg/m^3
    safety_factor: float   # >= 1

    def __post_init__(self):
        object.__setattr__(self, "strength", errors.positive("tether_strength_pa", self.strength))
        object.__setattr__(self, "density", errors.positive("tether_density_kg_m3", self.density))
        object.__setattr__(self, "safety_factor", schema.ARGUMENTS["safety_factor_min"].within(
            self.safety_factor, "safety_factor"))

    def area_for(self, tension: float) -> float:
        """Eq (30): A = F T_max / sigma_ut (m^2)."""
        return self.safety_factor * tension / self.strength


def diameter_from_area(area: float) -> float:
    return math.sqrt(4.0 * area / math.pi)


def area_from_diameter(diameter: float) -> float:
    return 0.25 * math.pi * diameter ** 2


@dataclass(frozen=True)
class TetherSystem:
    """m1 (main spacecraft), m2 (payload), nominal length L and tether mass mt."""

    main_mass: float      # m1, kg
    payload_mass: float   # m2, kg
    length: float         # L, m
    tether_mass: float = 0.0   # mt, kg

    def __post_init__(self):
        object.__setattr__(self, "main_mass", errors.positive("main_spacecraft_mass_kg", self.main_mass))
        object.__setattr__(self, "payload_mass", errors.positive("payload_mass_kg", self.payload_mass))
        object.__setattr__(self, "length", errors.positive("tether_length_m", self.length))
        object.__setattr__(self, "tether_mass", errors.non_negative("tether_mass_kg", self.tether_mass))

    @classmethod
    def from_line_density(cls, m1, m2, length, line_density):
        """Tether given by its mass per unit length (kg/m)."""
        errors.non_negative("line_density_kg_m", line_density)
        return cls(m1, m2, length, line_density * errors.positive("tether_length_m", length))

    @classmethod
    def from_diameter(cls, m1, m2, length, diameter, material: Material):
        """Tether given by its diameter (m) and material: eq (31), mt = rho A L."""
        errors.non_negative("tether_diameter_m", diameter)
        return cls(m1, m2, length,
                   material.density * area_from_diameter(diameter) * errors.positive("tether_length_m", length))

    def with_tether_mass(self, tether_mass: float) -> "TetherSystem":
        """This system with another tether mass: only the new mass is checked (the other fields are
        this system's, checked when it was made); a sizing makes one a call."""
        new = object.__new__(TetherSystem)
        object.__setattr__(new, "__dict__", dict(self.__dict__))
        object.__setattr__(new, "tether_mass", errors.non_negative("tether_mass_kg", tether_mass))
        return new

    @property
    def line_density(self) -> float:
        return self.tether_mass / self.length

    def _params(self):
        from .kernels import mass_parameters   # here: the tables of Table 1 need no numba
        return mass_parameters(self.main_mass, self.payload_mass, self.tether_mass)

    @property
    def total_mass(self) -> float:
        return self._params()[0]

    @property
    def reduced_mass(self) -> float:
        """m* = (m1 + mt/2)(m2 + mt/2)/m - mt/6."""
        return self._params()[1]

    @property
    def phi(self):
        """(Phi1, Phi2, Phi3, Phi4) of eqs (7)-(10)."""
        return self._params()[2:]

    def distances(self, length=None):
        """(r1, r2): distances of m1 and m2 from the centre of mass at length l."""
        from .kernels import distances_from_masses
        l = self.length if length is None else length
        return distances_from_masses(l, self.main_mass, self.payload_mass, self.tether_mass)
