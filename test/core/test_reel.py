"""What a reeled profile asks of the deployer (core.control.reel_account) and the optimiser's
tension floor and reel-power cap (analysis.control)."""
import math

import numpy as np
import pytest

from tether_capture import data
from tether_capture.analysis import control as C
from tether_capture.core import kernels as K
from tether_capture.core.control import reel_account, solve_between_nodes

CASES = data.config_dir() / "control"
NODES = [1.0, 0.97, 1.02, 1.05, 0.99, 1.0, 1.03, 0.98, 1.0, 1.01, 1.0, 0.99, 1.0]


@pytest.fixture(scope="module")
def flown():
    case = C.load_case(CASES / "table4_case1.yaml")
    sol = solve_between_nodes(case.flyby(NODES))
    e2, f_rel = sol.extremum(K.Q_PAYLOAD_ECC, -1.0)
    return case, sol, f_rel


def test_time_below_a_threshold_is_the_time_of_flight_or_nothing(flown):
    _, sol, f_rel = flown
    c = sol.flyby.conic
    span = c.time_from_periapsis(f_rel) - c.time_from_periapsis(sol.f_start)   # Kepler's equation
    assert reel_account(sol, f_rel, math.inf).time_below_s == pytest.approx(span, rel=1e-12)
    assert reel_account(sol, f_rel, -math.inf).time_below_s == 0.0


def test_power_and_energy_against_a_fine_grid_in_time(flown):
    _, sol, f_rel = flown
    a = reel_account(sol, f_rel, 1.0)
    c = sol.flyby.conic
    t0, t1 = c.time_from_periapsis(sol.f_start), c.time_from_periapsis(f_rel)
    ts = np.linspace(t0, t1, 20001)
    p = np.array([sol.quantity(K.Q_CONTROL_TENSION, f) * sol.quantity(K.Q_REEL_RATE, f)
                  for f in (c.true_anomaly_at(t) for t in ts)])
    assert a.power_peak_w == pytest.approx(np.max(np.abs(p)), rel=1e-3)
    assert a.energy_j == pytest.approx(np.trapezoid(np.abs(p), ts), rel=1e-3)
    assert a.energy_in_j == pytest.approx(np.trapezoid(np.maximum(-p, 0.0), ts), rel=1e-3)
    assert 0.0 < a.energy_in_j < a.energy_j


def _ev(**kw):
    v = dict(node_values=np.ones(13), captured=True, e2_at_release=0.99, release_true_anomaly=-0.1,
             max_reel_rate=1.0, tension_min=10.0, tension_max=1000.0, tension_cm_max=1000.0,
             length_min=99e3, length_max=101e3)
    v.update(kw)
    return C.Evaluation(**v)


def test_the_floor_and_the_power_cap_are_penalised():
    case = C.load_case(CASES / "table4_case1.yaml")
    assert case["tension_floor_n"] == C.TENSION_FLOOR_N and case["reel_power_cap_w"] == C.REEL_POWER_CAP_W
    base = C.penalised(case, _ev())
    assert base == pytest.approx(1.0)
    assert C.penalised(case, _ev(tension_min=0.5 * C.TENSION_FLOOR_N)) > base + 50.0
    over = _ev(max_reel_rate=2.0 * C.REEL_POWER_CAP_W / 1000.0)          # T_max J twice the cap
    assert not C.within_power_cap(case, over) and C.penalised(case, over) > over.max_reel_rate + 50.0
    free = C.case_from_dict(dict(case.values, reel_power_cap_w=0.0, tension_floor_n=0.1))
    assert C.within_power_cap(free, over) and C.penalised(free, over) == pytest.approx(over.max_reel_rate)


@pytest.mark.parametrize("key,value", [("tension_floor_n", 0.0), ("tension_floor_n", -1.0),
                                       ("reel_power_cap_w", -1.0), ("reel_power_cap_w", math.nan)])
def test_bad_floor_or_cap_is_refused_naming_it(key, value):
    case = C.load_case(CASES / "table4_case1.yaml")
    with pytest.raises(ValueError, match=key):
        C.case_from_dict(dict(case.values, **{key: value}))


def test_a_profile_below_the_floor_is_invalid_slack_by_the_one_verdict():
    """The floor is the verdict's slack threshold: the same profile is captured under a floor below its
    least tension and "invalid: slack" under one above it (not a clean capture, whatever its e2)."""
    case = C.load_case(CASES / "table4_case1.yaml")
    low = C.evaluate(C.case_from_dict(dict(case.values, tension_floor_n=0.1)), np.ones(13))
    high_floor = 2.0 * low.tension_min
    high = C.evaluate(C.case_from_dict(dict(case.values, tension_floor_n=high_floor)), np.ones(13))
    assert low.e2_at_release == high.e2_at_release and low.tension_min > 0.1
    assert low.physically_valid and high.verdict.startswith("invalid: slack")
    assert not high.captured and not high.physically_valid
    assert f"below the {high_floor:.4g}-N floor" in high.verdict
