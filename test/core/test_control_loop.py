"""The closed loop's compiled summary (analysis.control.loop_summary) against the Solution's own
searches, and the optimiser's staging."""
import math

import numpy as np
import pytest

from tether_capture import data
from tether_capture.analysis import control as C
from tether_capture.core import BODY_PAYLOAD, body_elements, kernels as K
from tether_capture.core.control import solve_between_nodes
from tether_capture.core.hill import apoapsis_over_hill

CASES = data.config_dir() / "control"


def _by_solution_searches(case, x):
    """evaluate() written with one Solution.extremum / extrema call per quantity (the path before
    loop_summary fused them): an independent assembly of the same searches."""
    sol = solve_between_nodes(case.flyby(x))
    e2, f_rel = sol.extremum(K.Q_PAYLOAD_ECC, -1.0)
    (rmax, _), (rmin, _) = sol.extrema(K.Q_REEL_RATE, fb=f_rel)
    (tmax, _), (tmin, _) = sol.extrema(K.Q_CONTROL_TENSION, fb=f_rel)
    tcm, _ = sol.extremum(K.Q_TENSION_CM, 1.0, fb=f_rel)
    (lmax, _), (lmin, _) = sol.extrema(K.Q_LENGTH, fb=f_rel)
    q = apoapsis_over_hill(body_elements(sol, f_rel, BODY_PAYLOAD)["apoapsis_m"], data.hill_radius(case["planet"]))
    return (e2, f_rel, max(abs(rmax), abs(rmin)), tmin, tmax, tcm, lmin, lmax, q)


@pytest.mark.parametrize("name,x", [
    ("table4_case1", 1.0 + 0.02 * np.sin(np.arange(13))),
    ("table4_case1", np.ones(13)),
    ("table4_case2", 1.0 + 0.01 * np.cos(np.arange(33))),
])
def test_fused_summary_is_the_solution_searches_bit_for_bit(name, x):
    case = C.load_case(CASES / f"{name}.yaml")
    ev = C.evaluate(case, x)
    ref = _by_solution_searches(case, x)
    got = (ev.e2_at_release, ev.release_true_anomaly, ev.max_reel_rate, ev.tension_min, ev.tension_max,
           ev.tension_cm_max, ev.length_min, ev.length_max, ev.apoapsis_hill)
    assert got == ref
    assert ev.ok and math.isfinite(ev.e2_at_release)


def test_reel_rate_basis_is_the_solution_quantities():
    """The compiled sampling of reel_rate_basis reads the dense output as Solution.quantity does."""
    case = C.load_case(CASES / "table4_case1.yaml")
    fb = case.flyby()
    fs = np.linspace(fb.f_start, 0.0, 17)
    R, Lam = C.reel_rate_basis(case, fs)
    x = np.ones(13)
    x[4] += 0.01
    sol = solve_between_nodes(case.flyby(x))
    assert np.array_equal(R[:, 4], np.array([sol.quantity(K.Q_REEL_RATE, float(f)) / 0.01 for f in fs]))
    assert np.array_equal(Lam[:, 4], np.array([(sol.quantity(K.Q_LENGTH, float(f)) - case["tether_length_m"]) / 0.01
                                              for f in fs]))


def _case1_flyby():
    case = C.load_case(CASES / "table4_case1.yaml")
    return case.flyby(1.0 + 0.02 * np.sin(np.arange(13)))


def test_between_nodes_every_node_is_a_step_boundary_and_the_paths_run_one_algorithm():
    """The closed loop is integrated span by span between the nodes on both paths: every inner node
    is a step end, the compiled loop is the seam's CompiledDOP853 span by span (bit for bit), and
    scipy's DOP853 takes the same steps to within rounding."""
    from tether_capture.core import flyby as F

    fb = _case1_flyby()
    fast = solve_between_nodes(fb)
    ref = solve_between_nodes(fb, "scipy")
    nf, _ = fb.nodes()
    assert set(nf[1:-1]) <= set(fast.ts) and set(nf[1:-1]) <= set(ref.ts)
    # the same spans through the seam, one CompiledDOP853 per span, from a fresh start each
    p, nl = fb.params(), fb.nodes()[1]
    ys, ts = [fb.initial_state()], [fb.f_start]
    for a, b in zip(nf[:-1], nf[1:]):
        d = F.make_solver("compiled", ys[-1], float(a), float(b), p, nf, nl, 1e-9, 1e-9).solve()
        ts += list(d.ts[1:])
        ys += list(d.ys[1:])
    assert np.array_equal(fast.ts, np.array(ts)) and np.array_equal(fast.ys, np.array(ys))
    assert abs(len(fast.ts) - len(ref.ts)) <= 2 and abs(fast.nfev - ref.nfev) <= 0.02 * ref.nfev
    assert np.max(np.abs(fast.ys[-1] - ref.ys[-1])) < 1e-9


def test_between_nodes_is_the_more_accurate_solution_for_fewer_evaluations():
    """Against the same problem solved at 1e-13 (as one span; the two ways agree to 1e-11 there),
    the span-by-span solution at the default 1e-9 is closer than the one that crosses every node
    inside a step, and needs less than half of its right-hand sides (the steps across a node were
    rejected until one ended near it)."""
    from tether_capture.core import solve

    fb = _case1_flyby()
    exact = solve(fb, rtol=1e-13, atol=1e-13)
    spans, whole = solve_between_nodes(fb), solve(fb)
    err_spans = np.max(np.abs(spans.ys[-1] - exact.ys[-1]))
    err_whole = np.max(np.abs(whole.ys[-1] - exact.ys[-1]))
    assert err_spans < 0.1 * err_whole and err_spans < 1e-8
    assert spans.nfev < 0.5 * whole.nfev


def test_the_polish_holds_a_length_cap_on_the_continuous_profile():
    """A cap halfway between L and case 1's uncapped longest length is active at the polished
    optimum; the profile keeps it everywhere up to the release (the global maximum on the dense
    output), not only on the polish's grid (where case 2's 157.7 km was broken by 2 m). The cap alone:
    the paper's reading of the other constraints (T > 0 held at 0.1 N, no reel-power cap), so that the
    tension floor and the power cap, tested on their own, do not decide what this test shows."""
    free = C.load_case(CASES / "table4_case1.yaml")
    free = C.case_from_dict(dict(free.values, optimizer="polish", max_evaluations=150, tension_floor_n=0.1,
                                 reel_power_cap_w=0.0), free.source)
    ev = C.optimize(free).best
    L = free["tether_length_m"]
    assert ev.captured and ev.length_max > L + 50.0
    cap = L + 0.5 * (ev.length_max - L)
    capped = C.case_from_dict(dict(free.values, length_cap_m=cap), free.source)
    best = C.optimize(capped).best
    assert best.captured and C.within_length_cap(capped, best)
    assert best.length_max > cap - 1.0                      # active: the cap costs reel rate
    assert best.max_reel_rate > ev.max_reel_rate


def _general(case, x, integrator="compiled"):
    """evaluate() the general way: the flyby built for these node values, solved span by span
    (solve_between_nodes), its dense samples, loop_summary: what the one compiled call stands for."""
    from tether_capture.core import extrema as E
    from tether_capture.core.flyby import EXTREMUM_XTOL

    sol = solve_between_nodes(case.flyby(x), integrator)
    fs, states = sol.dense_samples()
    return C.loop_summary(sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda, EXTREMUM_XTOL,
                          fs, states, E.BOUND_SAFETY)[:10]


def _summary_of(ev):
    return (ev.e2_at_release, ev.release_true_anomaly, ev.max_reel_rate, ev.tension_min, ev.tension_max,
            ev.tension_cm_max, ev.length_min, ev.length_max, ev.apoapsis_hill, ev.captured, ev.ok)


def test_the_one_compiled_call_is_the_general_path_bit_for_bit():
    """closed_loop (integration, samples and searches in one call, the flyby validated once per case)
    gives loop_summary's values on solve_between_nodes' solution (the same steps and right-hand
    sides), and evaluate() (which makes that call) what the Solution's own searches give."""
    from tether_capture.core import extrema as E
    from tether_capture.core import flyby as F
    from tether_capture.core.control import closed_loop

    case = C.load_case(CASES / "table4_case1.yaml")
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = 1.0 + 0.05 * rng.standard_normal(13)
        fb = case.flyby(x)
        nf, nl = fb.nodes()
        r = closed_loop(fb.f_start, fb.f_end, fb.initial_state(), fb.params(), nf, nl, F.DEFAULT_TOLERANCE,
                        F.DEFAULT_TOLERANCE, F.MAX_STEPS, F.EXTREMUM_XTOL, E.BOUND_SAFETY)
        sol = solve_between_nodes(fb)
        assert r[:4] == (0, fb.f_end, len(sol.ts) - 1, sol.nfev)
        assert r[5:] == _general(case, x)
        ev = C.evaluate(case, x)
        assert ev.ok and _summary_of(ev)[:9] == _by_solution_searches(case, x)


def test_node_values_that_cannot_be_simulated_give_a_not_ok_evaluation_on_both_paths():
    """A node value that is not finite and > 0 is refused by LengthControl on the general path
    (InputError) and by closed_loop's own check on the fast one: both give the same not-ok
    Evaluation; an integration that stops (too few steps allowed) is reported, not summarised."""
    from tether_capture.core import dop853, extrema as E
    from tether_capture.core import flyby as F
    from tether_capture.core.control import LOOP_BAD_NODE, closed_loop

    case = C.load_case(CASES / "table4_case1.yaml")
    for bad in (0.0, -0.5, math.nan, math.inf):
        x = np.ones(13)
        x[5] = bad
        fast = C.evaluate(case, x)
        general = C.evaluate(case, x, "scipy")
        assert not fast.ok and not fast.captured and fast.max_reel_rate == math.inf
        assert _summary_of(fast) == _summary_of(general)
        assert fast.node_values is not None and len(fast.node_values) == 13
    fb = case.flyby()
    nf, nl = fb.nodes()
    args = (fb.f_start, fb.f_end, fb.initial_state(), fb.params(), nf)
    bad = nl.copy()
    bad[0] = math.nan
    assert closed_loop(*args, bad, 1e-9, 1e-9, F.MAX_STEPS, F.EXTREMUM_XTOL, E.BOUND_SAFETY)[0] == LOOP_BAD_NODE
    r = closed_loop(*args, nl, 1e-9, 1e-9, 5, F.EXTREMUM_XTOL, E.BOUND_SAFETY)
    assert r[0] == dop853.STATUS_MAX_STEPS and r[1] < fb.f_end and math.isnan(r[5])


def test_another_count_of_node_values_is_simulated_as_before():
    """The case fixes its node count for the fast path only: 7 node values on a 13-node case are a
    7-node profile, as evaluate() always took them (the flyby built for them)."""
    case = C.load_case(CASES / "table4_case1.yaml")
    x = 1.0 + 0.02 * np.cos(np.arange(7))
    ev = C.evaluate(case, x)
    assert ev.ok and _summary_of(ev)[:9] == _by_solution_searches(case, x)


@pytest.mark.compiles     # the general dispatch beside the call-free evaluators
def test_the_closed_loops_call_free_evaluators_are_the_general_dispatch():
    """The reel rate, the control tension under eq (43) and the length, evaluated without
    extrema.value's dispatch: the same bits at every dense sample of a closed-loop flyby, and the
    same max and min (one set of samples and one curvature window for both)."""
    from tether_capture.core import control as CC, extrema as E
    from tether_capture.core.flyby import EXTREMUM_XTOL

    case = C.load_case(CASES / "table4_case2.yaml")
    sol = solve_between_nodes(case.flyby(1.0 + 0.01 * np.sin(np.arange(33))))
    fs, states = sol.dense_samples()
    a = (sol.ts, sol.ys, sol.Fs, sol.have, sol.p, sol.node_f, sol.node_lambda)
    fa, fb = sol.f_start, 0.3
    for q, fast in ((K.Q_REEL_RATE, CC.REEL_RATE), (K.Q_CONTROL_TENSION, CC.LAW_TENSION), (K.Q_LENGTH, CC.LENGTH)):
        xs, vs, _ = E.samples_of(fast, q, fa, fb, *a, fs, states)
        xs2, vs2, _ = E.sample_values(q, fa, fb, *a, fs, states)
        assert xs.tobytes() == xs2.tobytes() and vs.tobytes() == vs2.tobytes()
        for i in range(0, len(fs), 37):
            assert fast(q, fs[i], states[i], *a[4:]) == E.value(q, fs[i], states[i], *a[4:])
        vmax, vmin, _ = E.max_and_min(fast, q, fa, fb, *a, EXTREMUM_XTOL, fs, states, E.BOUND_SAFETY)
        assert (vmax, vmin) == (sol.extremum(q, 1.0, fb=fb)[0], sol.extremum(q, -1.0, fb=fb)[0])


def test_between_nodes_refuses_what_solve_refuses():
    """solve_between_nodes shares flyby.solve's checks (the integrator, the tolerances' ranges)."""
    from tether_capture.core import InputError

    fb = _case1_flyby()
    with pytest.raises(InputError, match="rtol"):
        solve_between_nodes(fb, rtol=0.5)
    with pytest.raises(InputError, match="integrator"):
        solve_between_nodes(fb, "euler")
