"""Controlled capture (Table 4): the closed loop, the optimiser, the suite playing its profiles."""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from tether_capture import cli
from tether_capture.analysis import control as C
from tether_capture.core import InputError
from tether_capture.ros.bringup import run_suite
from tether_capture.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
CASES = ROOT / "config" / "control"


def case(name, **changes):
    c = C.load_case(CASES / f"{name}.yaml")
    return C.case_from_dict(dict(c.values, **changes), c.source) if changes else c


def test_case1_without_control_does_not_capture():
    ev = C.evaluate(case("table4_case1"), np.ones(13))
    assert ev.e2_at_release == pytest.approx(1.006, abs=1e-3)   # "remains above 1"
    assert ev.max_reel_rate == pytest.approx(0.0, abs=1e-9)


def test_case2_uncontrolled_scan():
    # "The minimum achievable eccentricity for a 150-km initially nonspinning tether is 1.0024 (156 deg)"
    theta, e2 = C.uncontrolled_scan("venus", 150e3, 0.371e-3, 0.0, step_deg=1.0)
    assert e2 == pytest.approx(1.0024, abs=1e-4)
    assert abs(theta - 156.0) <= 2.0


@pytest.mark.compiles     # the reel-rate evaluators called from Python
def test_reel_rate_is_linear_in_the_nodes():
    c = case("table4_case1")
    fb = c.flyby()
    fs = np.linspace(fb.f_start, 0.0, 40)
    R, Lam = C.reel_rate_basis(c, fs)
    x = 1.0 + 0.03 * np.sin(np.arange(13))
    from tether_capture.core import solve
    from tether_capture.core import kernels as K
    sol = solve(c.flyby(x))
    direct = np.array([sol.quantity(K.Q_REEL_RATE, f) for f in fs])
    assert np.allclose(R @ (x - 1.0), direct, rtol=1e-6, atol=1e-6 * np.max(np.abs(direct)))


def test_compiled_and_scipy_closed_loops_agree():
    c = case("table4_case1")
    x = 1.0 + 0.02 * np.cos(np.arange(13))
    a = C.evaluate(c, x, "compiled")
    b = C.evaluate(c, x, "scipy")
    assert a.e2_at_release == pytest.approx(b.e2_at_release, abs=1e-6)
    assert a.max_reel_rate == pytest.approx(b.max_reel_rate, rel=1e-5)


@pytest.fixture(scope="module")
def case1_result(tmp_path_factory):
    out = tmp_path_factory.mktemp("case1")
    import io
    import contextlib
    # the case's wall-clock limit (60 s) would make the optimum depend on the machine's speed:
    # here only the evaluation budget (20000, seeded) decides, so the result is the same anywhere
    case = out / "table4_case1.yaml"
    case.write_text((CASES / "table4_case1.yaml").read_text().replace("time_limit_s: 60.0", "time_limit_s: 36000.0"))
    assert "time_limit_s: 36000.0" in case.read_text()
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = cli.main(["optimize-control", str(case), "--out", str(out / "result"), "--json",
                         "--no-progress"])
    return code, json.loads(buf.getvalue()), out


def test_case1_capture_with_a_small_reel_rate(case1_result):
    code, res, _ = case1_result
    assert code == 0 and res["captured"]
    for k in ("captured", "max_reel_rate_m_s", "e2_at_release", "release_true_anomaly_deg", "length_min_m",
              "length_max_m", "tension_min_n", "tension_max_n", "tether_mass_kg", "evaluations", "wall_s"):
        assert k in res
    assert res["max_reel_rate_m_s"] <= 1.5                 # the paper's solution needs about 100 m/s
    assert res["paper_max_reel_rate_m_s"] == 100.0
    assert res["e2_at_release"] < 0.995
    assert -20.0 < res["release_true_anomaly_deg"] < 0.0   # "just prior to the orbit periapsis"
    assert res["tension_min_n"] > 0.0
    assert res["uncontrolled_e2_min"] > 1.0
    assert res["wall_s"] > 0.0
    for f in res["figures"]:
        assert Path(f).stat().st_size > 20_000


def test_case1_profile_through_the_node_suite(case1_result):
    _, res, _ = case1_result
    scen = load_scenario(res["scenario_file"])
    assert scen["controller"] and len(scen["length_profile"]) == 13
    r = run_suite(scen)
    assert r.captured and r.fault == 0 and r.saturated_steps == 0   # the law played as optimised, never clamped
    assert r.release.payload.eccentricity == pytest.approx(res["e2_at_release"], abs=1e-3)


def test_optimiser_is_reproducible():
    c = case("table4_case1", optimizer="polish", max_evaluations=600)
    a = C.optimize(c)
    b = C.optimize(c)
    assert np.array_equal(a.best.node_values, b.best.node_values) and a.evaluations == b.evaluations


@pytest.mark.slow
@pytest.mark.parametrize("cap", [None, 157.7])
def test_case2_capture(tmp_path, capsys, cap):
    case = tmp_path / "table4_case2.yaml"    # only the evaluation budget decides (see case1_result)
    # the paper's problem (T > 0, no reel-power limit): the floor and cap of the defaults are another one
    case.write_text((CASES / "table4_case2.yaml").read_text().replace("time_limit_s: 300.0", "time_limit_s: 36000.0")
                    + "tension_floor_n: 0.1\nreel_power_cap_w: 0.0\n")
    argv = ["optimize-control", str(case), "--out", str(tmp_path / "result"), "--json", "--no-progress"]
    if cap:
        argv += ["--length-cap-km", str(cap)]
    code = cli.main(argv)
    res = json.loads(capsys.readouterr().out)
    assert code == 0 and res["captured"]
    assert res["release_true_anomaly_deg"] > 0.0            # "the optimum payload release point occurs after periapsis"
    assert res["tension_min_n"] > 0.0
    assert res["e2_at_release"] < 0.995
    if cap:
        # the paper's 58.5 kg at 0.371 kg/km: the length may not exceed 157.7 km
        assert res["length_max_m"] <= cap * 1e3 and res["within_length_cap"]
        assert res["tether_mass_line_density_kg"] == pytest.approx(58.5, abs=0.1)
        # 29-30 m/s is attainable with the design margin on e2 kept
        assert res["max_reel_rate_m_s"] <= 30.0
    else:
        assert res["max_reel_rate_m_s"] <= 20.0             # the paper: 135 m/s
    # the suite's 1-s steps with the tension held over each step capture too, the law never clamped
    scen = load_scenario(res["scenario_file"])
    r = run_suite(scen)
    assert r.captured and r.fault == 0 and r.saturated_steps == 0
    assert r.release.payload.eccentricity == pytest.approx(res["e2_at_release"], abs=1e-3)


@pytest.mark.parametrize("change,name", [
    ({"nodes": 1}, "nodes"), ({"node_bounds": [1.1, 0.9]}, "node_bounds"), ({"k1": 0.0}, "k1"),
    ({"k2": -1.0}, "k2"), ({"optimizer": "hill_climbing"}, "optimizer"), ({"colour": 1}, "colour"),
])
def test_bad_case_files(tmp_path, capsys, change, name):
    raw = yaml.safe_load((CASES / "table4_case1.yaml").read_text())
    raw.update(change)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(InputError, match=name):
        C.load_case(path)
    assert cli.main(["optimize-control", str(path), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and name in err[0]
