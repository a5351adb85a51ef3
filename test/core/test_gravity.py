"""--gravity second-order|exact: the rigid dumbbell under exact point-mass gravity, its centre of mass free."""
import json
import math

import numpy as np
import pytest

from suite_helpers import paper_flyby
from tether_capture import cli, data
from tether_capture.core import InputError, simulate, size_tether
from tether_capture.core.exact_gravity import (gravity_model, invariants, simulate_exact, size_exact,
                                               solve_exact)

# An independent exact-gravity computation's figures, Venus Table 3 optimum.
INDEPENDENT_E2_EXACT = 0.99388
INDEPENDENT_E2_PAPER = 0.99414
INDEPENDENT_TMAX_EXACT = 1027.5
INDEPENDENT_TMAX_PAPER = 1020.6


@pytest.fixture(scope="module")
def venus():
    return paper_flyby("venus", 95, 0.16, tether_mass=37.1)


def test_second_order_vector_model_is_the_papers(venus):
    # a different formulation (time, Cartesian centre of mass, unit vector along the tether) of
    # eqs (13)-(14) + eq (29) must give the same flyby as the kernels
    _, paper = simulate(venus)
    mine = simulate_exact(venus, "second-order")
    assert mine.e2_min == pytest.approx(paper.e2_min, abs=1e-8)
    assert mine.tension_max == pytest.approx(paper.tension_max, rel=1e-7)
    assert mine.tension_min == pytest.approx(paper.tension_min, rel=1e-7)
    assert mine.f_at_e2_min == pytest.approx(paper.f_at_e2_min, abs=1e-6)


def test_exact_gravity_reproduces_the_issue_figures(venus):
    ex = simulate_exact(venus, "exact")
    assert ex.e2_min == pytest.approx(INDEPENDENT_E2_EXACT, abs=1e-5)
    assert ex.tension_max == pytest.approx(INDEPENDENT_TMAX_EXACT, rel=1e-3)
    _, paper = simulate(venus)
    assert paper.e2_min == pytest.approx(INDEPENDENT_E2_PAPER, abs=1e-5)
    assert paper.tension_max == pytest.approx(INDEPENDENT_TMAX_PAPER, rel=1e-3)


def test_exact_sizing_needs_about_0_7_percent_more_tether(venus):
    material = data.paper_system().material
    paper = size_tether(venus, material)
    ex = size_exact(venus, material, "exact")
    assert ex.converged
    assert ex.tether_mass / paper.tether_mass - 1 == pytest.approx(0.007, abs=0.0005)
    assert ex.e2_min == pytest.approx(INDEPENDENT_E2_EXACT, abs=1e-5)
    assert ex.tension_max == pytest.approx(INDEPENDENT_TMAX_EXACT, rel=1e-3)


def _differences(length_m):
    fb = paper_flyby("venus", 95, 0.16, length_m=length_m, tether_mass=37.1 * length_m / 1e5)
    a = simulate_exact(fb, "second-order")
    b = simulate_exact(fb, "exact")
    ts = np.linspace(0.0, a.solution.ts[-1], 801)
    dth = max(abs(math.remainder(a.solution.libration(t)[0] - b.solution.libration(t)[0], 2 * math.pi))
              for t in ts)
    return abs(b.e2_min - a.e2_min), b.tension_max / a.tension_max - 1, dth


def test_exact_tends_to_the_papers_model_as_length_over_radius_goes_to_zero():
    d100, d50, d25 = (_differences(L) for L in (100e3, 50e3, 25e3))
    # peak tension: first order in l/R (the third-order torque and the tidal force on the CM)
    assert d100[1] / d50[1] == pytest.approx(2.0, rel=0.1)
    assert d50[1] / d25[1] == pytest.approx(2.0, rel=0.1)
    # min e2: the difference falls as (l/R)^2
    assert d100[0] / d50[0] == pytest.approx(4.0, rel=0.15)
    assert d50[0] / d25[0] == pytest.approx(4.0, rel=0.15)
    # the libration angle converges too
    assert d25[2] < d50[2] < d100[2] and d25[2] < 0.01


def test_exact_model_conserves_energy_and_angular_momentum(venus):
    s = solve_exact(venus, gravity="exact")
    E = [invariants(s.state(t), s.q, s.glx, s.glw) for t in np.linspace(0.0, s.ts[-1], 41)]
    energy = np.array([e for e, _ in E])
    h = np.array([hv for _, hv in E])
    assert np.ptp(energy) < 1e-11 * abs(energy[0])
    assert np.max(np.abs(h - h[0])) < 1e-11 * np.linalg.norm(h[0])
    # the second-order model's centre of mass is Keplerian: its own orbital energy is constant,
    # while in the exact model the libration exchanges energy with the orbit
    m = s.q[7]
    orb = [0.5 * m * np.dot(s.state(t)[3:6], s.state(t)[3:6]) - m / np.linalg.norm(s.state(t)[:3])
           for t in np.linspace(0.0, s.ts[-1], 41)]
    assert np.ptp(orb) > 1e3 * np.ptp(energy)


def test_reference_path_and_quadrature_agree(venus):
    a = simulate_exact(venus, "exact")
    b = simulate_exact(venus, "exact", integrator="scipy")
    assert b.e2_min == pytest.approx(a.e2_min, abs=1e-11)
    assert b.tension_max == pytest.approx(a.tension_max, rel=1e-10)
    c = solve_exact(venus, gravity="exact", gl_points=16)
    from tether_capture.core.exact_gravity import summarize_exact
    assert summarize_exact(c, 37.1).e2_min == pytest.approx(a.e2_min, abs=1e-11)


def test_gravity_bad_input():
    with pytest.raises(InputError):
        gravity_model("third-order")
    assert gravity_model("second_order") == gravity_model("second-order")


def test_cli_gravity_flag(capsys):
    base = ["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--json"]
    assert cli.main(base + ["--gravity", "exact"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["gravity"] == "exact"
    assert obj["e2_min"] == pytest.approx(INDEPENDENT_E2_EXACT, abs=1e-5)
    assert obj["apoapsis_hill"] > 2.0
    assert cli.main(base + ["--gravity", "fourth"]) == 2


def test_cli_search_and_map_take_the_gravity_flag(tmp_path, capsys):
    grid = ["--planet", "venus", "--theta-step-deg", "180", "--rate-min-deg-s", "0.16", "--rate-max-deg-s", "0.16",
            "--workers", "1", "--no-progress", "--json"]
    assert cli.main(["search", *grid, "--gravity", "exact", "--out", str(tmp_path / "s")]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["gravity"] == "exact" and obj["points"] == 2
    with np.load(obj["grid_file"]) as g:
        e2 = g["venus__e2_min"]
    paper = size_tether(paper_flyby("venus", 180.0, 0.16), data.paper_system().material).e2_min
    assert e2[0, 1] != paper and abs(e2[0, 1] - paper) < 1e-3     # the exact model's point, not the paper's
    assert cli.main(["map", "sensitivity", "--theta-step-deg", "120", "--rate-step-deg-s", "0.2", "--gravity", "exact",
                     "--out", str(tmp_path / "m"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["gravity"] == "exact"
    assert cli.main(["search", *grid, "--gravity", "fourth", "--out", str(tmp_path / "x")]) == 2


def test_out_of_plane_release_with_exact_gravity_tends_to_the_papers():
    """Fig. 13's point (95 deg, phi0 = 13 deg) under exact gravity: a planar start stays planar, and
    the payload's inclination at release differs from the paper's model by O(l/R) of itself, so the
    difference falls about fourfold each time the tether halves (0.32 deg x 0.6 % at 100 km)."""
    from tether_capture.analysis.maps import release_orbit

    assert release_orbit("venus", 95, 0.16, 0, 37.1, None, "exact")["inclination_rad"] == 0.0
    diffs = []
    for length in (100e3, 50e3, 25e3):
        paper = release_orbit("venus", 95, 0.16, 13, 37.1, length)
        exact = release_orbit("venus", 95, 0.16, 13, 37.1, length, "exact")
        assert exact["inclination_rad"] != paper["inclination_rad"]
        diffs.append(abs(exact["inclination_rad"] - paper["inclination_rad"]))
        assert diffs[-1] < 0.01 * paper["inclination_rad"]
    assert diffs[1] < 0.3 * diffs[0] and diffs[2] < 0.3 * diffs[1]


def test_cli_map_inclination_takes_the_gravity_flag(tmp_path, capsys):
    from tether_capture.analysis.maps import release_orbit

    args = ["map", "inclination", "--theta-step-deg", "180", "--phi-max-deg", "10", "--phi-step-deg", "10", "--out", str(tmp_path), "--json"]
    assert cli.main(args + ["--gravity", "exact"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert obj["gravity"] == "exact"
    assert obj["paper_point"]["e2_min"] == release_orbit("venus", 95, 0.16, 13, 37.1, None, "exact")["e2_min"]
    with np.load(tmp_path / "inclination_map.npz") as m:
        assert m["e2_min"].shape == (2, 2) and np.all(m["inclination_rad"][0] == 0.0)   # phi0 = 0 stays planar
        assert np.all(m["inclination_rad"][1] > 0.0)
    assert cli.main(args + ["--gravity", "fourth"]) == 2


# --- the reeled tether under exact gravity (optimize-control --gravity exact) -------------------
def _case1(**changes):
    from tether_capture.analysis import control as C

    case = C.load_case(data.config_dir() / "control" / "table4_case1.yaml")
    return C.case_from_dict(dict(case.values, **changes), case.source)


NODES = np.linspace(1.0, 0.97, 13)   # a reel-in over the flyby


def test_reeled_model_in_second_order_mode_is_the_papers_controlled_flyby():
    """The vector form of eqs (13)-(15) for a tether reeled from m1 (core/exact_gravity.py) with the
    second-order gravity reproduces the kernel's controlled flyby (eq 43's law) to the tolerances."""
    from tether_capture.analysis import control as C
    from tether_capture.core.reeled_gravity import controlled_summary

    case = _case1()
    paper = C.evaluate(case, NODES)
    r = controlled_summary(case.flyby(NODES), "second-order")
    assert r["e2_min"] == pytest.approx(paper.e2_at_release, abs=1e-8)
    assert r["f_release"] == pytest.approx(paper.release_true_anomaly, abs=1e-6)
    assert max(abs(r["reel_rate_max"]), abs(r["reel_rate_min"])) == pytest.approx(paper.max_reel_rate, rel=1e-6)
    assert r["control_tension_max"] == pytest.approx(paper.tension_max, rel=1e-7)
    assert r["control_tension_min"] == pytest.approx(paper.tension_min, rel=1e-7)
    assert r["length_min"] == pytest.approx(paper.length_min, rel=1e-9)
    # eq (29): the vector form spreads mt over l, the kernel over L (a 1e-5 relative difference here)
    assert r["tension_cm_max"] == pytest.approx(paper.tension_cm_max, rel=1e-5)


def test_reeled_exact_model_not_reeled_is_the_rigid_exact_model(venus):
    """Two formulations of the exact-gravity dumbbell: the reeled one with no length law (l'' = 0 by
    u0) and the rigid one must give the same flyby."""
    from tether_capture.core.reeled_gravity import controlled_summary

    r = controlled_summary(venus, "exact", 1e-12, 1e-12)
    rigid = simulate_exact(venus, "exact")
    assert r["e2_min"] == pytest.approx(rigid.e2_min, abs=1e-10)
    assert r["length_max"] == pytest.approx(venus.system.length, rel=1e-12)
    assert r["length_min"] == pytest.approx(venus.system.length, rel=1e-12)


def test_reeled_exact_model_tends_to_the_papers_as_length_over_radius_goes_to_zero():
    """Table 4 case 1 under a reel-in: min e2 of the exact model minus the paper's shrinks at least
    2.5-fold each time the tether halves (first order in l/R for the spin-up, as for the rigid
    tether), and optimize-control --gravity exact evaluates through it."""
    from tether_capture.analysis import control as C
    from tether_capture.core.reeled_gravity import controlled_summary

    diffs = []
    for length in (100e3, 50e3, 25e3):
        case = _case1(tether_length_m=length)
        exact = C.evaluate(C.case_from_dict(dict(case.values, gravity="exact")), NODES)
        paper = controlled_summary(case.flyby(NODES), "second-order")
        assert exact.e2_at_release == controlled_summary(case.flyby(NODES), "exact")["e2_min"]
        diffs.append(abs(exact.e2_at_release - paper["e2_min"]))
    assert diffs[0] < 1e-3
    assert diffs[1] < diffs[0] / 2.5 and diffs[2] < diffs[1] / 2.5


# --- the node suite with gravity: exact (a scenario parameter) -----------------------------
def test_in_core_run_with_exact_gravity():
    from suite_helpers import scenario
    from tether_capture.incore import run_in_core

    r = run_in_core(scenario("table3_venus", gravity="exact"))
    assert r.captured
    # released at the sampled minimum (1-s steps): within 1e-6 of the continuous minimum
    assert r.release.payload.eccentricity == pytest.approx(INDEPENDENT_E2_EXACT, abs=1e-5)
    assert r.release.tension_cm == pytest.approx(INDEPENDENT_TMAX_EXACT, rel=2e-3)
    with pytest.raises(InputError):
        run_in_core(scenario("table3_venus", gravity="exact", controller=True))


def test_suite_runs_the_exact_model_and_matches_the_in_core_run():
    from suite_helpers import scenario
    from tether_capture.incore import run_in_core
    from tether_capture.ros.bringup import run_suite

    scen = scenario("table3_venus", gravity="exact")
    r = run_suite(scen)
    core = run_in_core(scen)
    assert r.captured and r.release.step == core.release.step
    assert r.release.payload.eccentricity == pytest.approx(core.release.payload.eccentricity, abs=1e-12)


@pytest.mark.parametrize("planet, theta_deg, rate, length_km", [
    ("jupiter", 230, 0.27, 110.0),      # a peak inside a wide step
    ("jupiter", 165, 0.333, 129.3),
])
def test_exact_model_extrema_are_global(planet, theta_deg, rate, length_km):
    # the exact model's search must not miss a peak inside a step either: the reported extrema
    # are never worse than the same dense output sampled finely
    fb = paper_flyby(planet, theta_deg, rate, length_m=length_km * 1e3, tether_mass=78.0)
    s = solve_exact(fb, 78.0, "exact")
    grid = np.linspace(s.ts[0], s.ts[-1], 20001)
    tmax, _ = s.extremum(s.tension, +1.0)
    e2min, _ = s.extremum(lambda t: s.eccentricity(t), -1.0)
    assert tmax >= max(s.tension(t) for t in grid) * (1 - 1e-9)
    assert e2min <= min(s.eccentricity(t) for t in grid) + 1e-9


def test_search_and_maps_take_the_exact_model(tmp_path):
    """--gravity exact reaches the search (and through it the contour / sweep / propellant maps)
    and the Fig. 12 sensitivity: one small grid around the Venus optimum. At 95 deg / 0.16 deg/s
    the grid point is the independent exact figure (min e2 0.99388, +0.7 % tether mass), the other
    points are sized by the exact model too, and the two models' chunks never mix."""
    from tether_capture.analysis import maps, search as S

    kw = dict(theta_step_deg=95.0, rate_step_deg_s=0.1, rate_min_deg_s=0.16, rate_max_deg_s=0.16)
    exact = S.make_grid("venus", gravity="exact", **kw)
    paper = S.make_grid("venus", **kw)
    assert list(exact.thetas_deg) == [0.0, 95.0, 190.0, 285.0] and exact.gravity == "exact"
    ex = S.run_search(exact, tmp_path / "exact", workers=1)["venus"]
    pa = S.run_search(paper, tmp_path / "paper", workers=1)["venus"]
    i = 1
    assert ex["e2_min"][0, i] == pytest.approx(INDEPENDENT_E2_EXACT, abs=1e-5)
    assert pa["e2_min"][0, i] == pytest.approx(INDEPENDENT_E2_PAPER, abs=1e-5)
    assert ex["tether_mass_kg"][0, i] / pa["tether_mass_kg"][0, i] == pytest.approx(1.007, abs=5e-4)
    # every point is the exact model's, not only the optimum
    assert np.all(ex["e2_min"] != pa["e2_min"])
    assert np.all(np.abs(ex["tether_mass_kg"] / pa["tether_mass_kg"] - 1.0) < 0.03)
    assert np.all(np.isfinite(ex["apoapsis_m"][ex["e2_min"] < 1.0]))
    with pytest.raises(InputError):       # a directory of the other model's chunks is refused
        S.run_search(paper, tmp_path / "exact", workers=1)
    with pytest.raises(InputError, match="gravity"):
        S.make_grid("venus", gravity="newtonian")
    # Fig. 12 sensitivity under exact gravity, on a coarse grid (no window edge to bisect)
    res = maps.sensitivity("venus", 95.0, 0.16, 37.1, tmp_path / "sens", theta_step_deg=120.0,
                           rate_step_deg_s=0.2, gravity="exact")
    assert res["gravity"] == "exact"
    e_th = np.loadtxt(tmp_path / "sens" / "e2_vs_theta0.csv", delimiter=",", skiprows=1)
    theta, e2 = e_th[1]
    assert theta == 120.0
    assert e2 == simulate_exact(paper_flyby("venus", theta, 0.16, tether_mass=37.1), "exact").e2_min
    assert e2 != simulate(paper_flyby("venus", theta, 0.16, tether_mass=37.1))[1].e2_min
