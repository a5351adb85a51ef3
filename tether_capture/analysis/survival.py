"""The released payload's survival in the Sun-planet three-body problem: the tether sized at a
grid point, the payload's elements at the release, and its propagation over several
orientations of the flyby plane (core/threebody.py), with the cost guards on the counts.
The search's ``--capture survives`` test (analysis/search.py) and the report's three-body
check (analysis/beyond.py) both use it.
"""
from __future__ import annotations

import math

from .. import data
from ..core import BODY_PAYLOAD, body_elements, schema, size_tether
from ..core.threebody import DEFAULT_ORBITS, flyby_plane_rotation, orientations_check, survival_of

DEFAULT_ORIENTATIONS = 12
# The cost guards: each orientation propagates the payload for ``orbits`` periods, so the work is
# their product (the default 10 orbits x 12 orientations is 120 orbits); a 1-degree turn of the
# apse line (360) is the finest that means anything here.
MAX_ORIENTATIONS = schema.ARGUMENTS["orientations"].high   # core/schema.py
MAX_ORBITS = schema.ARGUMENTS["orbits"].high
MAX_ORBITS_IN_ALL = 10_000


def released_payload(planet: str, theta0_deg: float, rate_deg_s: float, length_m: float | None = None,
                     integrator: str = "compiled"):
    """Size the tether at (theta0, rate) and return (sizing, payload elements at the release, min e2)."""
    fb = data.paper_flyby(planet, math.radians(theta0_deg), math.radians(rate_deg_s), length=length_m)
    r = size_tether(fb, data.paper_system().material, integrator)
    return r, body_elements(r.solution, r.f_at_e2_min, BODY_PAYLOAD)


def hohmann_rotation(planet: str) -> float:
    """Flyby-plane rotation for a Hohmann arrival from Earth's orbit (core.threebody.flyby_plane_rotation)."""
    inner = data.heliocentric(planet).semi_major_axis < data.heliocentric("earth").semi_major_axis
    return flyby_plane_rotation(data.arrival(planet).eccentricity, inner)


def _checked_counts(orbits: float, orientations: int) -> int:
    """The cost guards on a propagation's counts, before any work; the orientations as an int."""
    from ..core import errors
    schema.ARGUMENTS["orbits"].within(orbits)
    n_orient = errors.integer_at_least("orientations", orientations, 1)
    errors.cost("orientations", orientations, n_orient, MAX_ORIENTATIONS, "orientations")
    errors.cost("orbits x orientations", (orbits, n_orient), orbits * n_orient, MAX_ORBITS_IN_ALL, "orbits in all")
    return n_orient


def survival_runs(planet: str, payload: dict, orbits: float = DEFAULT_ORBITS,
                  orientations: int = DEFAULT_ORIENTATIONS, integrator: str = "compiled") -> list:
    """core.threebody.orientations_check of a released payload (body_elements' dict) at ``planet``,
    the first orientation the Hohmann arrival's."""
    n_orient = _checked_counts(orbits, orientations)
    return orientations_check(payload["position_m"], payload["velocity_m_s"], data.arrival(planet).mu,
                              data.heliocentric(planet), hohmann_rotation(planet), orbits, n_orient, integrator)


def survival_for(planet: str, payload: dict, orbits: float = DEFAULT_ORBITS,
                 orientations: int = DEFAULT_ORIENTATIONS):
    """core.capture.Survival of a released payload (the survives rule's evidence)."""
    return survival_of(survival_runs(planet, payload, orbits, orientations), orbits)


def survives_at(planet: str, theta0_deg: float, rate_deg_s: float, length_m: float | None = None,
                orbits: float = DEFAULT_ORBITS, orientations: int = DEFAULT_ORIENTATIONS):
    """Whether the payload sized and released at (theta0, rate) survives ``orbits`` in every one of
    ``orientations``: (survives, orientations propagated); stops at the first that escapes or hits
    the planet, the search's test of a candidate."""
    orientations = _checked_counts(orbits, orientations)
    sizing, el = released_payload(planet, theta0_deg, rate_deg_s, length_m)
    psi0 = hohmann_rotation(planet)
    helio = data.heliocentric(planet)
    mu = data.arrival(planet).mu
    for n in range(orientations):
        (_, pr), = orientations_check(el["position_m"], el["velocity_m_s"], mu, helio,
                                      psi0 + 2.0 * math.pi * n / orientations, orbits, 1)
        if not pr.stays_bound:
            return False, n + 1
    return True, orientations
