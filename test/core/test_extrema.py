"""The global extremum search (core/extrema.py) never misses a peak of the dense output.

Reference: the same dense output sampled at 200,001 equally spaced points (an
independent brute force over the integrator's own interpolant). The reported
max tension of eq (29) and min e2 must never be worse than that by more than
1e-9 relative (unsafe side: tension lower, e2 higher), nor claim more than the
dense output reaches.
"""
import math

import numpy as np
import pytest
from numba import njit

from suite_helpers import paper_flyby
from tether_capture import data
from tether_capture.core import Flyby, InitialConditions, dop853, extrema, size_tether, solve, summarize
from tether_capture.core import kernels as K

DENSE_POINTS = 200_001
REL = 1e-9


@njit(cache=False)
def _all_dense(ts, ys, Fs, have, p, nf, nl):
    for k in range(ts.shape[0] - 1):
        dop853.ensure_dense(K.RHS, k, ts, ys, Fs, have, p, nf, nl)


# serial: a prange loop compiles about twice as long and gains nothing beside another test worker
@njit(cache=False)
def _dense_values(ts, ys, Fs, p, nf, nl, n_points):
    """Tension (eq 29) and e2 at n_points equally spaced over [ts[0], ts[-1]] of the dense output."""
    tension = np.empty(n_points)
    e2 = np.empty(n_points)
    span = ts[-1] - ts[0]
    y = np.empty(ys.shape[1])
    for i in range(n_points):
        f = ts[0] + span * i / (n_points - 1) if i < n_points - 1 else ts[-1]
        k = K.interval_index(ts, f)
        dop853.dense_eval(Fs, k, ts[k], ts[k + 1] - ts[k], ys, f, y)
        tension[i] = K.quantity(K.Q_TENSION_CM, f, y, p, nf, nl)
        e2[i] = K.quantity(K.Q_PAYLOAD_ECC, f, y, p, nf, nl)
    return tension, e2


def brute_force(sol):
    """(max tension, min e2) of the dense output sampled at DENSE_POINTS points."""
    _all_dense(sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda)
    tension, e2 = _dense_values(sol.ts, sol.ys, sol.Fs, sol.p, sol.node_f, sol.node_lambda, DENSE_POINTS)
    return float(tension.max()), float(e2.min())


def random_cases(n, seed=20260611):
    """All planets, theta0 0-360 deg, rates 0-0.5 deg/s, lengths 80-160 km, a quarter out of plane."""
    rng = np.random.default_rng(seed)
    cases = []
    for i in range(n):
        planet = data.PLANETS[i % len(data.PLANETS)]
        out_of_plane = rng.random() < 0.25
        cases.append(dict(planet=planet, theta0_deg=float(rng.uniform(0.0, 360.0)),
                          rate_deg_s=float(rng.uniform(0.0, 0.5)), length_m=float(rng.uniform(80e3, 160e3)),
                          tether_mass=float(rng.uniform(0.0, 160.0)),
                          phi0_deg=float(rng.uniform(-15.0, 15.0)) if out_of_plane else 0.0,
                          phi_rate_deg_s=float(rng.uniform(-0.02, 0.02)) if out_of_plane else 0.0))
    return cases


def check_case(case, integrator="compiled"):
    sol = solve(paper_flyby(**case), integrator)
    s = summarize(sol)
    tmax, e2min = brute_force(sol)
    problems = []
    if s.tension_max < tmax * (1.0 - REL):
        problems.append(f"tension_max {s.tension_max!r} < dense {tmax!r}")
    if s.e2_min > e2min * (1.0 + REL):
        problems.append(f"e2_min {s.e2_min!r} > dense {e2min!r}")
    # and no claim beyond the dense output: the value is the dense output's at the reported f
    if s.tension_max > tmax * (1.0 + 1e-6) or s.e2_min < e2min * (1.0 - 1e-6):
        problems.append(f"beyond the dense output: {s.tension_max!r} vs {tmax!r}, {s.e2_min!r} vs {e2min!r}")
    assert sol.quantity(K.Q_TENSION_CM, s.f_at_tension_max) == pytest.approx(s.tension_max, rel=1e-13)
    assert sol.quantity(K.Q_PAYLOAD_ECC, s.f_at_e2_min) == pytest.approx(s.e2_min, rel=1e-13)
    return problems


FAST_CASES = 120
FULL_CASES = 2000


@pytest.mark.compiles     # its own brute-force reference, compiled
def test_random_initial_conditions_fast_subset():
    bad = {i: p for i, c in enumerate(random_cases(FAST_CASES)) if (p := check_case(c))}
    assert not bad


@pytest.mark.slow
def test_random_initial_conditions_2000():
    cases = random_cases(FULL_CASES)
    assert len({c["planet"] for c in cases}) == 7
    assert sum(c["phi0_deg"] != 0.0 for c in cases) > 300
    bad = {i: p for i, c in enumerate(cases) if (p := check_case(c))}
    assert not bad, f"{len(bad)} of {len(cases)} missed: {dict(list(bad.items())[:5])}"


def test_scipy_reference_path_through_the_same_search():
    for c in random_cases(6, seed=7):
        assert not check_case(c, "scipy")


# --- three cases a step-point search gets wrong -----------------------------------------
def test_jupiter_peak_inside_a_step_is_found():
    # Jupiter 230 deg, 0.27 deg/s, 110 km: the step-point search reported 1949.5 N at f = +23.4 deg
    # (78.00 kg) while the trajectory peaks at about 1958.9 N at f = -13.4 deg (about 78.4 kg)
    fb = paper_flyby("jupiter", 230.0, 0.27, length_m=110e3)
    r = size_tether(fb, data.paper_system().material)
    tmax, _ = brute_force(r.solution)
    assert r.tension_max >= tmax * (1 - REL)
    assert math.degrees(r.f_at_tension_max) == pytest.approx(-13.4, abs=0.2)
    assert r.tension_max > 1958.9   # the peak at the 78.0-kg tether's line density
    assert r.tether_mass == pytest.approx(78.4, abs=0.05)
    # the sizing is self-consistent at the true peak: A = F Tmax / sigma (eq 30)
    ps = data.paper_system()
    assert r.area == pytest.approx(ps.material.area_for(tmax), rel=1e-6)


def test_jupiter_min_e2_inside_a_step_is_found():
    # Jupiter 165 deg, 0.333 deg/s, 129.3 km: reported 0.97176, the trajectory reaches 0.96960
    fb = paper_flyby("jupiter", 165.0, 0.333, length_m=129.3e3)
    r = size_tether(fb, data.paper_system().material)
    _, e2min = brute_force(r.solution)
    assert r.e2_min <= e2min * (1 + REL)
    assert r.e2_min == pytest.approx(0.96960, abs=2e-5)


@pytest.mark.parametrize("planet, theta_deg, rate, worse_theta_deg", [
    ("saturn", 25.0, 0.28, 330.0), ("uranus", 225.0, 0.33, 100.0)])
def test_table3_false_near_ties_are_gone(planet, theta_deg, rate, worse_theta_deg):
    # the old search made Saturn 330 deg and Uranus 100 deg look lighter than the paper's optima;
    # correctly evaluated they are heavier (67.34 and 95.73 kg)
    mat = data.paper_system().material
    paper = size_tether(paper_flyby(planet, theta_deg, rate), mat)
    other = size_tether(paper_flyby(planet, worse_theta_deg, rate), mat)
    for r in (paper, other):
        tmax, _ = brute_force(r.solution)
        assert r.tension_max >= tmax * (1 - REL)
    assert other.tether_mass > paper.tether_mass
    assert other.tether_mass == pytest.approx({"saturn": 67.34, "uranus": 95.73}[planet], abs=0.02)


# --- the search itself on functions with a known answer -------------------------------------
def test_every_step_is_examined_and_refined_to_xtol():
    sol = solve(paper_flyby("venus", 95.0, 0.16, tether_mass=37.1))
    fs, states = sol.dense_samples()
    assert len(fs) == (len(sol.ts) - 1) * extrema.SAMPLES_PER_STEP + 1
    assert np.all(np.diff(fs) > 0)
    # the samples are the dense output itself
    for i in (1, 5, len(fs) // 2, len(fs) - 2):
        assert states[i] == pytest.approx(sol.state_at(fs[i]), rel=1e-14, abs=1e-15)
    # the refined f is a stationary point to EXTREMUM_XTOL-level accuracy
    t, f = sol.extremum(K.Q_TENSION_CM, +1.0)
    d = 1e-6
    assert sol.quantity(K.Q_TENSION_CM, f - d) <= t and sol.quantity(K.Q_TENSION_CM, f + d) <= t


def test_state_component_and_sub_span():
    sol = solve(paper_flyby("venus", 95.0, 0.16, tether_mass=37.1))
    th_max, f1 = sol.extremum(extrema.Q_THETA, +1.0)
    th_min, f2 = sol.extremum(extrema.Q_THETA, -1.0)
    fs = np.linspace(sol.f_start, sol.f_end, 20001)
    th = sol.sample(fs)[:, 0]
    assert th_max >= th.max() - 1e-12 and th_min <= th.min() + 1e-12
    # a sub-span: the end points count as candidates
    fa, fb = -0.3, 0.2
    v, f = sol.extremum(K.Q_PAYLOAD_ECC, -1.0, fa, fb)
    assert fa <= f <= fb
    sub = np.linspace(fa, fb, 5001)
    assert v <= min(sol.quantity(K.Q_PAYLOAD_ECC, x) for x in sub) + 1e-12


def test_bound_catches_a_hidden_bump():
    # a bump between two samples, both lower than the best sample elsewhere (x = 1): the
    # curvature bound of the bump's sub-interval still beats the best sample, so it is refined
    xs = np.linspace(0.0, 1.0, 9)
    g = lambda x: 0.6 * x + 0.37 * np.exp(-((x - 0.4375) / 0.12) ** 2)   # noqa: E731
    vs = g(xs)
    bounds = extrema.interval_bounds(xs, vs, extrema.BOUND_SAFETY)
    true_max = g(np.linspace(0.0, 1.0, 100001)).max()
    j = 3   # [0.375, 0.5]
    assert max(vs[j], vs[j + 1]) < vs.max() < true_max
    assert bounds[j] >= true_max > vs.max()
