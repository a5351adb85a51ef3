"""The capture rule: one place for the thresholds on the payload's eccentricity.

Two readings of "capture" appear in the paper (see the model notes):
- a *bound* orbit, e2 < 1 (Fig. 12a's window, the Fig. 15a text, Fig. 14);
- the sizing's *design margin*, min e2 < 0.995 (eq 38, Table 3).
Everything that decides "captured" calls these functions or reads these constants.
"""
from __future__ import annotations

import math

BOUND_ECCENTRICITY = 1.0            # e2 below this: an elliptic (bound) orbit
DESIGN_MARGIN_ECCENTRICITY = 0.995  # eq (38): min e2 < 0.995


def is_bound(eccentricity: float) -> bool:
    """A bound (elliptic) orbit about the planet: e2 < 1."""
    return math.isfinite(eccentricity) and eccentricity < BOUND_ECCENTRICITY


def meets_design_margin(eccentricity: float, threshold: float = DESIGN_MARGIN_ECCENTRICITY) -> bool:
    """Eq (38)'s capture constraint, min e2 < threshold (0.995 by default)."""
    return math.isfinite(eccentricity) and eccentricity < threshold


# --- which rule decides "captured" ------------------------------------------------
# bound:  e2 < 1 (an ellipse about the planet, ignoring the Sun)
# margin: e2 < 0.995 (eq 38; the paper's Table 3)
# stable: bound, and the apoapsis at most k Hill radii, so that the Sun's tide does not
#         pull the payload away. Default k = 0.5: Hamilton & Burns (1991, Icarus 92, 118;
#         1992, Icarus 96, 43) found prograde orbits about a body on a circular heliocentric
#         orbit stable out to about half the Hill radius (retrograde ones to about the full
#         radius), and orbits launched from periapsis escape once their APOAPSIS exceeds
#         about that distance, which is the right measure for the very eccentric orbits
#         a tether capture gives. Domingos, Winter & Yokoyama (2006, MNRAS 373, 1227) fit
#         a_crit = 0.4895 R_H (1 - 1.0305 e) for prograde satellites, which agrees at e = 0
#         but is fitted for e <~ 0.5 only (it goes to zero at e = 0.97), so it is not used as
#         the default; pass k to make the rule stricter. The payload's sense of motion about
#         the planet is prograde here (the tether spins in the flyby's sense), so the
#         prograde value applies.
CAPTURE_CRITERIA = ("bound", "margin", "stable")
DEFAULT_CAPTURE_CRITERION = "margin"
STABLE_HILL_FRACTION = 0.5   # k: stable when apoapsis <= k r_H


def check_criterion(criterion: str) -> str:
    from .errors import InputError

    c = str(criterion).strip().lower()
    if c not in CAPTURE_CRITERIA:
        raise InputError("capture", criterion, "one of " + ", ".join(CAPTURE_CRITERIA))
    return c


def is_stable(eccentricity: float, apoapsis_hill_ratio: float, k: float = STABLE_HILL_FRACTION) -> bool:
    """Bound, with the apoapsis at most k Hill radii."""
    return is_bound(eccentricity) and math.isfinite(apoapsis_hill_ratio) and apoapsis_hill_ratio <= k


def is_captured(criterion: str, eccentricity: float, apoapsis_hill_ratio: float = math.inf,
                k: float = STABLE_HILL_FRACTION, threshold: float = DESIGN_MARGIN_ECCENTRICITY) -> bool:
    """The single capture rule: ``criterion`` one of CAPTURE_CRITERIA (``threshold``: the margin
    rule's e2 bound, a scenario's or case's capture_eccentricity)."""
    c = check_criterion(criterion)
    if c == "bound":
        return is_bound(eccentricity)
    if c == "margin":
        return meets_design_margin(eccentricity, threshold)
    return is_stable(eccentricity, apoapsis_hill_ratio, k)


def run_captured(release_eccentricity: float | None, threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                 fault: int = 0) -> bool:
    """A simulated run's verdict (the node suite, the in-core runner, a recorded bag): the tether was
    cut (``release_eccentricity``, the payload's e at the cut, is not None), no fault ended the run,
    and the cut met the design margin ``threshold`` (the scenario's capture_eccentricity)."""
    return release_eccentricity is not None and fault == 0 and meets_design_margin(release_eccentricity, threshold)
