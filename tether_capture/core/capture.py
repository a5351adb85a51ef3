"""The capture rule: one place for the thresholds on the payload's eccentricity.

Two readings of "capture" appear in the paper (see the model notes):
- a *bound* orbit, e2 < 1 (Fig. 12a's window, the Fig. 15a text, Fig. 14);
- the sizing's *design margin*, min e2 < 0.995 (eq 38, Table 3).
Everything that decides "captured" calls these functions or reads these constants.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .schema import ARGUMENTS, CAPTURE_RULES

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
# survives: bound, and the payload propagated in the Sun-planet circular restricted three-body
#         problem (core/threebody.py) for N orbits in every apse-line orientation neither escapes
#         nor comes below the surface plus the atmosphere margin: the Sun's tide can drive the
#         periapsis of a very eccentric orbit into the planet within a few orbits, so "stable"
#         (apoapsis inside k r_H) is not the same as surviving.
CAPTURE_CRITERIA = CAPTURE_RULES   # core/schema.py
DEFAULT_CAPTURE_CRITERION = "margin"
STABLE_HILL_FRACTION = 0.5   # k: stable when apoapsis <= k r_H


def check_criterion(criterion: str) -> str:
    return ARGUMENTS["capture"].choice(str(criterion))


def is_stable(eccentricity: float, apoapsis_hill_ratio: float, k: float = STABLE_HILL_FRACTION) -> bool:
    """Bound, with the apoapsis at most k Hill radii."""
    return is_bound(eccentricity) and math.isfinite(apoapsis_hill_ratio) and apoapsis_hill_ratio <= k


@dataclass(frozen=True)
class Survival:
    """The released payload propagated in the three-body problem over its apse-line orientations."""

    orientations: int
    orbits: float
    escaped: int
    impacted: int

    @property
    def survives(self) -> bool:
        return self.escaped == 0 and self.impacted == 0


def is_captured(criterion: str, eccentricity: float, apoapsis_hill_ratio: float = math.inf,
                k: float = STABLE_HILL_FRACTION, threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                survival: Survival | None = None) -> bool:
    """The single capture rule: ``criterion`` one of CAPTURE_CRITERIA (``threshold``: the margin
    rule's e2 bound, a scenario's or case's capture_eccentricity; ``survival``: the survives rule's
    propagation, without which that rule cannot say captured)."""
    return _rule_holds(check_criterion(criterion), eccentricity, apoapsis_hill_ratio, k, threshold, survival)


def _rule_holds(c: str, eccentricity: float, apoapsis_hill_ratio: float, k: float, threshold: float,
                survival: Survival | None) -> bool:
    """``is_captured`` for a criterion ``c`` checked already (check_criterion)."""
    if c == "bound":
        return is_bound(eccentricity)
    if c == "margin":
        return meets_design_margin(eccentricity, threshold)
    if c == "survives":
        return is_bound(eccentricity) and survival is not None and survival.survives
    return is_stable(eccentricity, apoapsis_hill_ratio, k)


def run_captured(release_eccentricity: float | None, threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                 fault: int = 0) -> bool:
    """A simulated run's verdict (the node suite, the in-core runner, a recorded bag): the tether was
    cut (``release_eccentricity``, the payload's e at the cut, is not None), no fault ended the run,
    and the cut met the design margin ``threshold`` (the scenario's capture_eccentricity)."""
    return run_verdict(release_eccentricity, threshold, fault).captured


def run_verdict(release_eccentricity: float | None, threshold: float = DESIGN_MARGIN_ECCENTRICITY,
                fault: int = 0, validity=None, fault_text: str = "a fault", slack: bool = False):
    """run_captured's Verdict (core.capture.judge's, with the run's ``validity`` when known): a fault
    ends the run uncaptured, ``slack`` (the fault was a slack tether) invalid."""
    if fault:
        if slack:
            return Verdict(False, "invalid: slack (the run stopped: tension <= 0)", "slack")
        return Verdict(False, f"not captured: the run ended with {fault_text}")
    if release_eccentricity is None:
        bad = None if validity is None else violation(validity)
        return Verdict(False, bad[1], bad[0]) if bad else Verdict(False, "not captured: no release")
    return judge("margin", release_eccentricity, validity, threshold=threshold)


# --- physical validity: what must hold before any rule may say "captured" --------------
# A rule above judges the payload's orbit; it means nothing if the run that produced the orbit
# left the model's validity. ``judge`` checks, in this order, and names the first that fails:
#   1. sphere:    the simulated span starts inside the planet's sphere of influence (the flyby
#                 is the planet's two-body hyperbola only there);
#   2. clearance: no point of the tether can come below the surface plus the atmosphere margin:
#                 the centre of mass's lowest radius less the longest deployed length (whatever
#                 the tether's orientation, so a libration or spin the model gets slightly wrong
#                 cannot put it into the atmosphere);
#   3. slack:     the tension stays >= 0 up to the release (a rigid tether cannot push), or at least
#                 the run's slack threshold where it has one (a controlled capture's tension floor:
#                 a rigid model of a tether slacker than that is a model of a slack tether);
#   4. impact:    the released payload's orbit keeps its periapsis above surface plus margin;
# and then applies the capture rule. ``Validity`` holds what a model measured of its run.
@dataclass(frozen=True)
class Validity:
    """What a run did between its start and the release, against the planet (SI)."""

    start_radius: float           # the centre of mass's distance at the start of the span, m
    sphere_of_influence: float    # m (core.hill.Heliocentric.sphere_of_influence)
    lowest_center_radius: float   # the centre of mass's lowest distance up to the release, m
    longest_length: float         # the longest deployed tether length up to the release, m
    clearance_radius: float       # surface plus atmosphere margin, m
    tension_min: float            # the least tension up to the release, N
    f_slack: float | None         # rad: the first true anomaly with tension < 0 (None: never)
    payload_periapsis: float      # the released payload's periapsis radius, m (nan: not released)
    slack_threshold: float = 0.0  # N: the least tension the run's model holds for taut (a tension floor)

    @property
    def lowest_tether_radius(self) -> float:
        """The lowest radius any point of the tether could reach, m."""
        return self.lowest_center_radius - self.longest_length


@dataclass(frozen=True)
class Verdict:
    """``captured`` and the reason in one line: "captured", "not captured: ..." or "invalid: ..."
    (``condition``: which of VALIDITY_CONDITIONS failed, None when the run was valid)."""

    captured: bool
    reason: str
    condition: str | None = None

    @property
    def valid(self) -> bool:
        return self.condition is None

    def as_dict(self) -> dict:
        return {"captured": self.captured, "verdict": self.reason, "physically_valid": self.valid}


VALIDITY_CONDITIONS = ("sphere", "clearance", "slack", "impact")


def violation(v: Validity):
    """(condition, "invalid: ...") of the first violated condition of ``v``, None when it is valid."""
    if not v.start_radius <= v.sphere_of_influence:
        return "sphere", (f"invalid: the flyby starts outside the sphere of influence (r = "
                          f"{v.start_radius / 1e3:,.0f} km > {v.sphere_of_influence / 1e3:,.0f} km)")
    if not v.lowest_tether_radius >= v.clearance_radius:
        return "clearance", (f"invalid: the tether reaches below surface + atmosphere margin (lowest point "
                             f"{v.lowest_tether_radius / 1e3:,.1f} km < {v.clearance_radius / 1e3:,.1f} km "
                             f"from the centre)")
    if v.f_slack is not None or not v.tension_min >= 0.0:
        where = "" if v.f_slack is None else f" at f = {math.degrees(v.f_slack):.3f} deg"
        return "slack", f"invalid: slack{where} (min tension {v.tension_min:.1f} N: a rigid tether cannot push)"
    if not v.tension_min >= v.slack_threshold:
        return "slack", (f"invalid: slack (min tension {v.tension_min:.2f} N below the {v.slack_threshold:.4g}-N floor "
                         f"up to the release)")
    if math.isfinite(v.payload_periapsis) and v.payload_periapsis < v.clearance_radius:
        return "impact", (f"invalid: the payload's orbit impacts (periapsis {v.payload_periapsis / 1e3:,.1f} km "
                          f"< surface + margin {v.clearance_radius / 1e3:,.1f} km)")
    return None


def judge(criterion: str, eccentricity: float, validity: Validity | None,
          apoapsis_hill_ratio: float = math.inf, k: float = STABLE_HILL_FRACTION,
          threshold: float = DESIGN_MARGIN_ECCENTRICITY, survival: Survival | None = None) -> Verdict:
    """THE verdict: the first violated validity condition, else the capture rule ``criterion``.
    ``validity`` None: the caller has no run to judge (an orbit alone), the rule only."""
    bad = None if validity is None else violation(validity)
    if bad is not None:
        return Verdict(False, bad[1], bad[0])
    c = check_criterion(criterion)
    if _rule_holds(c, eccentricity, apoapsis_hill_ratio, k, threshold, survival):
        if c == "survives":
            return Verdict(True, f"captured: survives {survival.orbits:g} orbits in all {survival.orientations} "
                                 f"orientations")
        return Verdict(True, "captured")
    if not math.isfinite(eccentricity):
        return Verdict(False, "not captured: no release")
    if c == "survives" and is_bound(eccentricity):
        if survival is None:
            return Verdict(False, "not captured: survival not propagated")
        return Verdict(False, f"not captured: in {survival.orbits:g} orbits escapes in {survival.escaped} and hits "
                              f"the planet (surface + margin) in {survival.impacted} of {survival.orientations} "
                              f"orientations")
    if c == "stable" and is_bound(eccentricity):
        return Verdict(False, f"not captured: apoapsis {apoapsis_hill_ratio:.3f} Hill radii > {k:g}")
    limit = threshold if c == "margin" else BOUND_ECCENTRICITY
    return Verdict(False, f"not captured: e2 = {eccentricity:.6f} >= {limit:g}")


def first_negative(xs, vs) -> float | None:
    """The first abscissa where the sampled values ``vs`` go below 0, interpolated linearly
    between the samples that bracket it (None: none is negative)."""
    import numpy as np

    neg = np.flatnonzero(np.asarray(vs) < 0.0)
    if len(neg) == 0:
        return None
    i = int(neg[0])
    if i == 0:
        return float(xs[0])
    a, b = float(vs[i - 1]), float(vs[i])
    return float(xs[i - 1] + (xs[i] - xs[i - 1]) * a / (a - b))


# --- inputs that cannot be a flyby: refused at the boundary ----------------------------------
def periapsis_range(helio) -> tuple:
    """(low, high) of a flyby's periapsis radius, m: above the surface plus the atmosphere margin,
    inside the Hill sphere (outside it the planet holds nothing)."""
    return helio.clearance_radius, helio.hill_radius


def v_infinity_floor(helio, mu: float) -> float:
    """The least hyperbolic excess speed, m/s: the escape speed at the sphere of influence. Slower
    than that the planet's pull at the patch point outweighs the arrival speed, the approach is
    shaped by the Sun over months (a weak-stability, not a hyperbolic, arrival) and eq (35)'s
    e -> 1 leaves no flyby to integrate."""
    return math.sqrt(2.0 * mu / helio.sphere_of_influence)


def length_limit(helio, periapsis_radius: float) -> float:
    """The longest tether a flyby at ``periapsis_radius`` can carry, m: the periapsis altitude above
    the surface plus margin (at any orientation the tether then clears it: rule 2 above)."""
    return periapsis_radius - helio.clearance_radius


def check_flyby(helio, mu: float, v_infinity: float, periapsis_radius: float, length: float,
                names=("periapsis_radius_m", "v_inf_m_s", "tether_length_m"), scale: float = 1.0) -> None:
    """Refuse (InputError, one line) an arrival and tether that cannot be a flyby; ``names`` and
    ``scale`` (SI units per shown unit) let a boundary name its own parameters (km, km/s)."""
    from .errors import in_range

    lo, hi = periapsis_range(helio)
    in_range(names[0], periapsis_radius / scale, lo / scale, hi / scale, high_open=True)
    vmin = v_infinity_floor(helio, mu)
    if not v_infinity >= vmin:
        from .errors import InputError
        raise InputError(names[1], v_infinity / scale, f">= {vmin / scale:.4g} (the escape speed at the "
                                                       f"sphere of influence)")
    lmax = length_limit(helio, periapsis_radius)
    if not 0.0 < length <= lmax:
        from .errors import InputError
        raise InputError(names[2], length / scale, f"(0, {lmax / scale:.6g}] (the periapsis altitude above the "
                                                   f"surface + atmosphere margin)")
