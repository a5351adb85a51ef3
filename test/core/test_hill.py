"""Stability against the Sun: Hill radius, apoapsis / Hill radius, the --capture rule."""
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from suite_helpers import TABLE3, paper_flyby
from tether_capture import cli, data
from tether_capture.analysis import search as S
from tether_capture.core import BODY_PAYLOAD, InputError, body_elements, size_tether
from tether_capture.core.capture import (STABLE_HILL_FRACTION, check_criterion, is_captured, is_stable)
from tether_capture.core.hill import apoapsis_over_hill, apoapsis_radius, hill_radius

# Independent figures: the Table 3 payloads' apoapsis in Hill radii.
INDEPENDENT_APOAPSIS_HILL = {"venus": 2.17, "earth": 1.60, "mars": 1.13, "jupiter": 0.54, "saturn": 0.32,
                       "uranus": 0.11, "neptune": 0.09}


def _l1_distance(planet):
    """Distance planet - L1 of the circular restricted problem, by root finding (independent of r_H)."""
    h = data.heliocentric(planet)
    mu = h.mass_ratio

    def dUdx(x):   # x: position on the Sun-planet line (barycentric, units of a), between the two
        return x - (1 - mu) / (x + mu) ** 2 + mu / (x - 1 + mu) ** 2

    x = brentq(dUdx, 0.5, 1 - mu - 1e-9)
    return (1 - mu - x) * h.semi_major_axis


@pytest.mark.parametrize("planet", data.PLANETS)
def test_hill_radius_is_the_l1_distance_to_first_order(planet):
    rh = data.hill_radius(planet)
    l1 = _l1_distance(planet)
    eps = (data.heliocentric(planet).mass_ratio / 3) ** (1 / 3)
    # r_L1 = r_H (1 - eps/3 + ...): the first-order term bounds the difference
    assert abs(l1 / rh - 1) == pytest.approx(eps / 3, rel=0.05)


def test_hill_radius_known_values():
    # Earth's Hill sphere "about 1.5 million km"; Jupiter's about 53 million km
    assert data.hill_radius("earth") == pytest.approx(1.50e9, rel=0.01)
    assert data.hill_radius("jupiter") == pytest.approx(5.3e10, rel=0.01)
    assert hill_radius(3.0, 1.0, 1.0) == pytest.approx(3.0 / 3 ** (1 / 3))
    with pytest.raises(InputError):
        hill_radius(-1.0, 1.0, 1.0)


@pytest.mark.parametrize("planet", list(TABLE3))
def test_table3_payload_apoapsis_in_hill_radii(planet):
    th, rate, _, mt, _ = TABLE3[planet]
    r = size_tether(paper_flyby(planet, th, rate), data.paper_system().material)
    el = body_elements(r.solution, r.f_at_e2_min, BODY_PAYLOAD)
    assert el["apoapsis_m"] == pytest.approx(apoapsis_radius(el["periapsis_m"], el["e"]), rel=1e-9)
    q = apoapsis_over_hill(el["apoapsis_m"], data.hill_radius(planet))
    assert q == pytest.approx(INDEPENDENT_APOAPSIS_HILL[planet], abs=0.006)
    # the inner planets' Table 3 "captures" are not stable ones
    assert is_captured("margin", r.e2_min)
    assert is_captured("stable", r.e2_min, q) == (q <= STABLE_HILL_FRACTION)


def test_capture_rule():
    assert check_criterion(" Stable ") == "stable"
    with pytest.raises(InputError):
        check_criterion("loose")
    assert is_captured("bound", 0.999) and not is_captured("margin", 0.999)
    assert not is_captured("bound", 1.0) and not is_captured("bound", math.nan)
    assert is_captured("stable", 0.999, 0.3) and not is_captured("stable", 0.999, 0.6)
    assert is_captured("stable", 0.999, 0.6, k=1.0)
    assert not is_stable(1.01, 0.1)          # unbound is never stable
    assert apoapsis_over_hill(None, 1.0) == math.inf
    assert apoapsis_radius(1.0, 1.2) == math.inf


def test_search_stable_optimum_on_a_small_grid(tmp_path):
    grid = S.make_grid("venus", theta_step_deg=20.0, rate_step_deg_s=0.02, rate_max_deg_s=0.24, rate_min_deg_s=0.14)
    tables = S.run_search(grid, tmp_path, workers=1)["venus"]
    hill = data.hill_radius("venus")
    stable = S.feasible(tables, "stable", hill)
    margin = S.feasible(tables, "margin", hill)
    assert stable.any() and margin.any()
    q = tables["apoapsis_m"] / hill
    assert np.all(q[stable] <= STABLE_HILL_FRACTION) and np.all(tables["e2_min"][stable] < 1.0)
    # the stable rule is stricter than the design margin at Venus (r_H is small)
    assert not np.any(stable & ~margin)
    row = S.summary(grid, {"venus": tables}, "stable")[0]
    assert row["apoapsis_hill"] <= STABLE_HILL_FRACTION
    m_margin = S.summary(grid, {"venus": tables}, "margin")[0]["tether_mass_kg"]
    assert row["tether_mass_kg"] >= m_margin


def test_search_says_when_no_stable_capture_exists(tmp_path, capsys):
    # Mars at the Table-3 rate: every grid point releases beyond half the Hill radius
    code = cli.main(["search", "--planet", "mars", "--theta-step-deg", "30", "--rate-min-deg-s", "0.40",
                     "--rate-max-deg-s", "0.40", "--capture", "stable", "--out", str(tmp_path / "m"),
                     "--no-progress"])
    out = capsys.readouterr().out
    assert code == 0
    assert "no feasible point on this grid (capture rule: stable)" in out


def test_cli_size_states_apoapsis_over_hill(capsys):
    base = ["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--json"]
    assert cli.main(base + ["--capture", "stable"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["capture"] == "stable" and obj["captured"] is False
    assert obj["apoapsis_hill"] == pytest.approx(2.17, abs=0.01)
    assert cli.main(base) == 0
    assert json.loads(capsys.readouterr().out)["captured"] is True
    assert cli.main(base + ["--capture", "stable", "--hill-fraction", "0"]) == 2
    err = capsys.readouterr().err
    assert "hill_fraction" in err and len(err.strip().splitlines()) == 1


# --- the check by propagation: Sun-planet circular restricted three-body problem ------------
from tether_capture.analysis import beyond  # noqa: E402
from tether_capture.core.conic import KeplerBody  # noqa: E402
from tether_capture.core.threebody import crtbp_rhs, propagate  # noqa: E402


@pytest.mark.compiles     # the right-hand side called from Python, a signature of its own
def test_l1_point_is_an_equilibrium_of_the_rotating_frame_equations():
    h = data.heliocentric("venus")
    mu_p = data.arrival("venus").mu
    d = _l1_distance("venus")
    a = h.semi_major_axis
    # the same nondimensional parameters propagate() builds (unit length d, unit time sqrt(d^3/mu_p))
    mu_p_g = h.gravitational_constant * h.planet_mass   # the L1 root above uses the mass ratio
    T = math.sqrt(d ** 3 / mu_p_g)
    n = math.sqrt((h.sun_mu + mu_p_g) / a ** 3)
    q = np.array([n * T, a * h.sun_mu / (h.sun_mu + mu_p_g) / d, a / d, h.sun_mu * T * T / d ** 3, 1.0])
    acc = crtbp_rhs(0.0, np.array([-1.0, 0, 0, 0, 0, 0]), q)   # at rest at L1 (Sun side)
    assert np.max(np.abs(acc[3:])) < 1e-9 * q[3] / q[2] ** 2
    acc = crtbp_rhs(0.0, np.array([-1.05, 0, 0, 0, 0, 0]), q)   # beyond L1: pulled to the Sun
    assert acc[3] < 0
    assert mu_p == pytest.approx(mu_p_g, rel=2e-3)   # Table 2's mu and the fact-sheet mass agree


def test_two_body_limit_matches_kepler():
    _, el = beyond.released_payload("venus", 240, 0.20)
    mu = data.arrival("venus").mu
    pr = propagate(el["position_m"], el["velocity_m_s"], mu, data.heliocentric("venus"), orbits=3, sun=False)
    assert pr.outcome == "bound" and pr.periapsis_passages == 3
    pk, _ = KeplerBody(el["position_m"], el["velocity_m_s"], mu).state_after(pr.t[-1])
    assert np.linalg.norm(pr.position[-1] - pk) < 1e-6 * np.linalg.norm(pk)


def test_jacobi_constant_is_conserved():
    c = beyond.threebody_check("venus", 240, 0.20, orbits=10, orientations=2)
    assert c["jacobi_drift_max"] < 1e-9
    for _, pr in c["_propagations"]:
        # and it is not trivially constant: the energy about the planet changes under the Sun's tide
        mu = data.arrival("venus").mu
        v_inertial = pr.velocity + np.cross([0, 0, 1.0], pr.position) * math.sqrt(
            (data.heliocentric("venus").sun_mu + mu) / data.heliocentric("venus").semi_major_axis ** 3)
        energy = 0.5 * np.sum(v_inertial ** 2, axis=1) - mu / np.linalg.norm(pr.position, axis=1)
        assert np.ptp(energy) > 1e-3 * abs(energy[0])


def test_venus_table3_payload_leaves_the_planet():
    c = beyond.threebody_check("venus", 95, 0.16, orbits=10, orientations=12)
    assert c["escaped"] == 12                        # every apse-line orientation
    assert max(r["orbits_completed"] for r in c["runs"]) < 2.0


def test_stable_design_stays_within_the_hill_sphere():
    # Venus' stable-capture optimum on the paper's grid (search --capture stable): 240 deg, 0.20 deg/s
    c = beyond.threebody_check("venus", 240, 0.20, orbits=10, orientations=12)
    assert c["apoapsis_hill"] <= STABLE_HILL_FRACTION
    assert c["escaped"] == 0
    assert c["max_distance_hill"] < 1.0
    # the Sun's tide still moves the low periapsis: some orientations hit the planet (reported, not hidden)
    assert c["bound"] + c["impacted"] == 12 and c["bound"] >= 1


def test_cli_threebody(tmp_path, capsys):
    assert cli.main(["threebody", "--planet", "neptune", "--theta0-deg", "190", "--rate0-deg-s", "0.21",
                     "--orbits", "2", "--orientations", "2", "--out", str(tmp_path), "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["escaped"] == 0 and obj["orientations"] == 2
    assert (tmp_path / "threebody_neptune.json").exists() and obj["figure"].endswith(".png")
    assert cli.main(["threebody", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16",
                     "--orbits", "-1", "--out", str(tmp_path)]) == 2


def test_optimize_control_case_takes_the_capture_rule():
    from tether_capture.analysis import control as C

    case = C.load_case(data.config_dir() / "control" / "table4_case1.yaml")
    margin = C.evaluate(case, [1.0] * case["nodes"])
    stable_case = C.case_from_dict(dict(case.values, capture="stable"), case.source)
    ev = C.evaluate(stable_case, [1.0] * case["nodes"])
    assert ev.e2_at_release == margin.e2_at_release
    assert not ev.captured                                  # uncontrolled case 1 is not even bound
    assert C.penalised(stable_case, ev) > C.penalised(case, margin)   # the Hill penalty is added
    with pytest.raises(InputError):
        C.case_from_dict(dict(case.values, capture="loose"), case.source)
    # a bound, stable flyby: the rule is evaluated on the release's apoapsis
    venus = C.case_from_dict(dict(case.values, theta0_deg=240.0, theta_rate0_deg_s=0.20, capture="stable"),
                             case.source)
    ev = C.evaluate(venus, [1.0] * case["nodes"])
    assert ev.apoapsis_hill <= STABLE_HILL_FRACTION and ev.captured


def test_stable_is_not_surviving_and_the_survives_rule_says_why():
    # the stable Venus design: apoapsis inside half the Hill radius, yet the Sun's tide lowers the
    # periapsis of so eccentric an orbit (e2 = 0.974) below the surface + margin within the first
    # orbit in the Hohmann orientation and the opposite one
    from tether_capture.core.capture import judge
    from tether_capture.core.threebody import survival_of

    c = beyond.threebody_check("venus", 240, 0.20, orbits=2, orientations=2)
    assert c["stable"] and not c["survives"]
    assert all(r["stable"] and not r["survives"] and r["outcome"] == "impacted" for r in c["runs"])
    assert c["clearance_radius_km"] == pytest.approx((6051.8 + 150.0), abs=1e-6)
    s = survival_of(c["_propagations"], 2)
    v = judge("survives", c["e2_min"], None, survival=s)
    assert not v.captured and v.reason == ("not captured: in 2 orbits escapes in 0 and hits the planet "
                                           "(surface + margin) in 2 of 2 orientations")
    assert judge("stable", c["e2_min"], None, c["apoapsis_hill"]).captured
    with pytest.raises(InputError, match="capture"):
        from tether_capture.analysis import montecarlo as M
        M.study_from_dict({"base": {"planet": "venus", "theta0_deg": 95.0}, "capture": "survives",
                           "dispersions": {"theta0_deg": {"dist": "uniform", "range": [0.0, 360.0]}}})
