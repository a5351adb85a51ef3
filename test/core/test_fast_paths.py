"""The speed paths compute the same bits as the general ones they stand for.

- The extremum searches evaluate min e2 and eq (29) by call-free evaluations (extrema.evaluator):
  the samples, the searches and the refinements equal those of the general dispatch (extrema.VALUE).
- The sizing reads eq (29)'s mass-free part of every sample once (extrema.tension_geometry).
- The bound of core/extrema.py's search against the formula written out here in plain Python, and
  against the maximum of the curvature envelope it stands for (brute force).
- A grid row sized in one compiled call (sizing.size_row, what the Table 3 search runs) is
  size_tether point by point.
"""
import math

import numpy as np
import pytest

from tether_capture import data
from tether_capture.core import InputError, LengthControl, body_elements, extrema, size_tether, solve
from tether_capture.core import kernels as K
from tether_capture.core.flyby import EXTREMUM_XTOL
from tether_capture.core.sizing import size_row


def _solution(planet, theta_deg, rate_deg_s, tether_mass=37.1):
    sol = solve(data.paper_flyby(planet, math.radians(theta_deg), math.radians(rate_deg_s), tether_mass=tether_mass))
    fs, states = sol.dense_samples()
    return sol, fs, states


def _args(sol):
    return sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda


@pytest.mark.parametrize("planet,theta_deg,rate", [("venus", 95, 0.16), ("jupiter", 150, 0.19),
                                                   ("mars", 5, 0.40)])
def test_call_free_searches_are_the_general_dispatch(planet, theta_deg, rate):
    sol, fs, states = _solution(planet, theta_deg, rate)
    a = _args(sol)
    fa, fb = sol.f_start, sol.f_end
    for q, fast in ((K.Q_PAYLOAD_ECC, extrema.PAYLOAD_ECCENTRICITY), (K.Q_TENSION_CM, extrema.TENSION_AT_CM)):
        assert extrema.evaluator(q) is fast
        xs, vs, _ = extrema.samples_of(extrema.VALUE, q, fa, fb, *a, fs, states)
        xs2, vs2, _ = extrema.sample_values(q, fa, fb, *a, fs, states)
        assert xs.tobytes() == xs2.tobytes() and vs.tobytes() == vs2.tobytes()
        for sign in (1.0, -1.0):
            general = extrema.search_of(extrema.VALUE, q, sign, xs, vs, *a, EXTREMUM_XTOL, extrema.BOUND_SAFETY)
            assert extrema.search_samples(q, sign, xs, vs, *a, EXTREMUM_XTOL, extrema.BOUND_SAFETY) == general
            assert general[3] >= 1   # something was refined (the comparison covers Brent's evaluations)
    assert extrema.evaluator(K.Q_REEL_RATE) is extrema.VALUE


def test_tension_from_the_stored_geometry_is_eq_29_at_every_mass():
    sol, fs, states = _solution("saturn", 25, 0.28, tether_mass=0.0)
    a = _args(sol)
    geometry = extrema.tension_geometry(fs, states, sol.p)
    for mass in (0.0, 12.5, 67.3, 400.0):
        K.set_tether_mass(sol.p, mass)
        for fa, fb in ((sol.f_start, sol.f_end), (-0.3, 0.7)):
            xs, vs, _ = extrema.samples_of(extrema.VALUE, K.Q_TENSION_CM, fa, fb, *a, fs, states)
            xs2, vs2, _ = extrema.tension_samples(fa, fb, *a, fs, states, geometry)
            assert xs.tobytes() == xs2.tobytes() and vs.tobytes() == vs2.tobytes()


def _bounds_written_out(xs, vs, safety):
    """The bound of core/extrema.py's module doc, in plain Python floats (IEEE doubles, the same operations)."""
    n = len(xs)
    curv = [0.0] * n
    for i in range(1, n - 1):
        d1 = (vs[i + 1] - vs[i]) / (xs[i + 1] - xs[i])
        d0 = (vs[i] - vs[i - 1]) / (xs[i] - xs[i - 1])
        curv[i] = abs(2.0 * (d1 - d0) / (xs[i + 1] - xs[i - 1]))
    out = []
    for j in range(n - 1):
        c = 0.0
        for i in range(max(j - 1, 1), min(j + 3, n - 1)):
            c = max(c, curv[i])
        dx = xs[j + 1] - xs[j]
        k = 0.5 * safety * c * dx * dx    # the envelope chord + k u (1 - u), u = (t - a) / dx: its maximum
        rise = vs[j + 1] - vs[j]
        if abs(rise) >= k:
            out.append(max(vs[j], vs[j + 1]))
        else:
            out.append(0.5 * (vs[j] + vs[j + 1]) + 0.25 * k + rise * rise / (4.0 * k))
    return np.array(out)


def test_the_envelope_bound_is_the_maximum_of_chord_plus_curvature_term():
    """The bound is max over [a, b] of the chord + C (t - a)(b - t) / 2, by brute force over t, and never
    above the cruder max(end values) + C (b - a)^2 / 8 it replaced."""
    rng = np.random.default_rng(16)
    for _ in range(200):
        a = rng.uniform(-1.0, 1.0)
        dx = rng.uniform(1e-3, 1.0)
        va, vb = rng.normal(0.0, 1.0, 2)
        c = rng.uniform(0.0, 10.0) * rng.integers(0, 2)
        xs = np.array([a, a + dx])
        bound = extrema.bounds_from(xs, np.array([va, vb]), np.array([c]), 1.0)[0]
        t = np.linspace(a, a + dx, 200001)
        envelope = va + (vb - va) * (t - a) / dx + 0.5 * c * (t - a) * (a + dx - t)
        assert bound == pytest.approx(envelope.max(), rel=1e-9, abs=1e-9)
        assert bound <= max(va, vb) + c * dx * dx / 8.0 + 1e-15


def test_the_bound_is_the_formula_and_its_curvature_serves_both_signs():
    rng = np.random.default_rng(15)
    for n in (2, 3, 4, 17, 300):
        xs = np.cumsum(rng.uniform(1e-4, 1e-2, n))
        vs = np.sin(40.0 * xs) * rng.uniform(0.5, 2.0) + rng.normal(0.0, 1e-3, n)
        for sv in (vs, -vs):
            assert extrema.interval_bounds(xs, sv, 3.0).tobytes() == _bounds_written_out(
                xs.tolist(), sv.tolist(), 3.0).tobytes()
        assert extrema.curvature_window(xs, vs).tobytes() == extrema.curvature_window(xs, -vs).tobytes()


def test_a_grid_row_in_one_compiled_call_is_size_tether_point_by_point():
    ps = data.paper_system()
    rate = math.radians(0.19)
    thetas = [math.radians(t) for t in (0.0, 150.0, 290.0)]
    for planet in ("jupiter", "earth"):
        row = size_row(data.paper_flyby(planet, 0.0, rate), thetas, ps.material)
        for i, th in enumerate(thetas):
            r = size_tether(data.paper_flyby(planet, th, rate), ps.material)
            apo = body_elements(r.solution, r.f_at_e2_min, K.BODY_PAYLOAD)["apoapsis_m"]
            got = (row["tether_mass"][i], row["diameter"][i], row["e2_min"][i], row["f_at_e2_min"][i],
                   row["tension_max"][i], row["tension_min"][i], row["iterations"][i], row["converged"][i],
                   row["elements"][i, 4])
            assert got == (r.tether_mass, r.diameter, r.e2_min, r.f_at_e2_min, r.tension_max, r.tension_min,
                           r.iterations, r.converged, apo)


def test_a_grid_row_refuses_a_varying_length():
    fb = data.paper_flyby("venus", 0.0, 0.0)
    law = fb.with_control(LengthControl.law(100.0, 10.0, fb.f_start, fb.f_end, [1.0, 1.01]))
    with pytest.raises(InputError, match="length_mode"):
        size_row(law, [0.0], data.paper_system().material)


def test_the_sizing_in_one_compiled_call_is_the_pieces_called_one_by_one():
    """size_tether's fixed-length path (sizing.size_rigid: integrate, sample, iterate, summarise) against
    solve, dense_samples, rigid_sizing and summarize called from Python, as size_tether did before."""
    from tether_capture.core import summarize
    from tether_capture.core.sizing import MAX_ITERATIONS, SIZING_TOLERANCE, rigid_sizing
    m = data.paper_system().material
    for planet, theta, rate in (("venus", 95, 0.16), ("neptune", 190, 0.21), ("uranus", 10, 0.0)):
        fb = data.paper_flyby(planet, math.radians(theta), math.radians(rate))
        r = size_tether(fb, m)
        sol = solve(fb)
        fs, states = sol.dense_samples()
        area, iterations, converged, summarised, *summary = rigid_sizing(
            *_args(sol), fs, states, m.density, fb.system.length, m.safety_factor, m.strength, SIZING_TOLERANCE,
            MAX_ITERATIONS, sol.f_end, EXTREMUM_XTOL, extrema.BOUND_SAFETY)
        mass = m.density * max(area, 0.0) * fb.system.length
        if not summarised:
            K.set_tether_mass(sol.p, mass)
            s = summarize(sol)
            summary = [s.e2_min, s.f_at_e2_min, s.e1_at_e2_min, s.tension_max, s.f_at_tension_max, s.tension_min]
        assert (r.area, r.tether_mass, r.iterations, r.converged) == (area, mass, iterations, converged)
        assert (r.e2_min, r.f_at_e2_min, r.tension_max, r.f_at_tension_max, r.tension_min) == (
            summary[0], summary[1], summary[3], summary[4], summary[5])
        assert r.solution.ts.tobytes() == sol.ts.tobytes() and r.solution.Fs.tobytes() == sol.Fs.tobytes()


def test_the_summary_sampled_in_one_pass_is_each_search_on_its_own():
    """summarize (both scalars sampled in one pass, with the samples in the same call) against the
    solution's own searches of min e2 and the extrema of eq (29), one by one through the general
    dispatch, bit for bit."""
    from tether_capture.core import summarize
    for planet, theta, rate in (("venus", 95, 0.16), ("neptune", 190, 0.21), ("mars", 5, 0.40)):
        fb = data.paper_flyby(planet, math.radians(theta), math.radians(rate))
        fresh = solve(fb)
        s = summarize(fresh)
        sol = solve(fb)
        assert (s.e2_min, s.f_at_e2_min) == sol.extremum(K.Q_PAYLOAD_ECC, -1.0)
        assert (s.tension_max, s.f_at_tension_max) == sol.extremum(K.Q_TENSION_CM, 1.0)
        assert (s.tension_min, s.f_at_tension_min) == sol.extremum(K.Q_TENSION_CM, -1.0)
        again = summarize(sol)    # the samples already built: the searches alone
        assert [getattr(again, k) for k in FIELDS] == [getattr(s, k) for k in FIELDS]


FIELDS = ("e2_min", "f_at_e2_min", "e1_at_e2_min", "tension_max", "f_at_tension_max", "tension_min",
          "f_at_tension_min")
