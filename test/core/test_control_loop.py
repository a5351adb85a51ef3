"""The closed loop's compiled summary (analysis.control.loop_summary) against the Solution's own
searches, and the optimiser's staging."""
import math

import numpy as np
import pytest

from tether_capture import data
from tether_capture.analysis import control as C
from tether_capture.core import BODY_PAYLOAD, body_elements, kernels as K, solve
from tether_capture.core.hill import apoapsis_over_hill

CASES = data.config_dir() / "control"


def _by_solution_searches(case, x):
    """evaluate() written with one Solution.extremum / extrema call per quantity (the path before
    loop_summary fused them): an independent assembly of the same searches."""
    sol = solve(case.flyby(x))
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
    sol = solve(case.flyby(x))
    assert np.array_equal(R[:, 4], np.array([sol.quantity(K.Q_REEL_RATE, float(f)) / 0.01 for f in fs]))
    assert np.array_equal(Lam[:, 4], np.array([(sol.quantity(K.Q_LENGTH, float(f)) - case["tether_length_m"]) / 0.01
                                              for f in fs]))
