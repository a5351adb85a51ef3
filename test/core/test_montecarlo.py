"""Monte Carlo dispersions: known answers, exact agreement with the deterministic runs,
reproducibility wherever the samples run, resumption, bad dispersion files."""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tether_capture import cli, data
from tether_capture.analysis import montecarlo as M
from tether_capture.analysis.search import SearchInterrupted
from tether_capture.core import Flyby, InitialConditions, simulate, size_tether
from tether_capture.core import schema
from tether_capture.core.capture import BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY
from tether_capture.incore import run_in_core
from tether_capture.scenario import scenario_from_dict

CONFIG = data.config_dir() / "montecarlo"
VENUS_POINT = {"planet": "venus", "theta0_deg": 95.0, "theta_rate0_deg_s": 0.16}


def theta0_uniform(samples, seed=1):
    return M.study_from_dict({"base": VENUS_POINT, "samples": samples, "seed": seed,
                              "dispersions": {"theta0_deg": {"dist": "uniform", "range": [0.0, 360.0]}},
                              "scale_study": {"samples": 0}})


def table(rows):
    return {k: np.array([r[k] for r in rows], float) for k in M.FIELDS}


def same_table(a, b):
    return all(np.array_equal(a[k], b[k], equal_nan=True) for k in M.FIELDS)


# --- a known answer: Fig. 12a's window ------------------------------------------------------
def _windows_by_scan(tether_mass, step_deg=2.0):
    """The theta0 windows (deg) with min e2 below 1 and below 0.995 at 0.16 deg/s, by a
    deterministic scan refined by bisection on every sign change (independent of the Monte Carlo)."""
    ps = data.paper_system()
    arrival = data.arrival("venus")

    def e2(theta_deg):
        fb = Flyby.hyperbolic(arrival, ps.system(None, tether_mass),
                              InitialConditions(math.radians(theta_deg), math.radians(0.16)), ps.asymptote_margin_rad)
        return simulate(fb)[1].e2_min

    grid = np.arange(0.0, 360.0 + step_deg / 2, step_deg)
    values = np.array([e2(t) for t in grid])
    widths = {}
    for level in (BOUND_ECCENTRICITY, DESIGN_MARGIN_ECCENTRICITY):
        below = values < level
        width = 0.0
        edges = []
        for i in range(len(grid) - 1):
            if below[i] != below[i + 1]:
                a, b = grid[i], grid[i + 1]
                for _ in range(40):
                    m = 0.5 * (a + b)
                    if (e2(m) < level) == below[i]:
                        a = m
                    else:
                        b = m
                edges.append((0.5 * (a + b), below[i]))
        # entering (False -> True) then leaving (True -> False)
        start = None
        for x, was_below in edges:
            if not was_below:
                start = x
            elif start is not None:
                width += x - start
                start = None
        widths[level] = (width, edges)
    return widths


@pytest.fixture(scope="module")
def theta0_run(tmp_path_factory):
    study = M.load_study(CONFIG / "venus_theta0_uniform.yaml")   # 10,000 samples, seed 7
    res = M.run(study, tmp_path_factory.mktemp("theta0"), workers=2)
    return study, res, M.statistics(res)


def test_theta0_uniform_capture_fraction_is_fig12a_window_over_360(theta0_run):
    study, res, stats = theta0_run
    windows = _windows_by_scan(study.base["design_mass_kg"])
    bound_width, edges = windows[BOUND_ECCENTRICITY]
    # one window, where the paper's Fig. 12a and the model notes put it (50 .. 108 deg for e2 < 1,
    # 56.5 .. 97 deg for e2 < 0.995)
    assert len(edges) == 2 and abs(edges[0][0] - 50.0) < 1.0 and abs(edges[1][0] - 108.0) < 1.0
    margin_width, margin_edges = windows[DESIGN_MARGIN_ECCENTRICITY]
    assert len(margin_edges) == 2 and abs(margin_edges[0][0] - 56.5) < 1.0 and abs(margin_edges[1][0] - 97.0) < 1.0
    assert stats["interval_method"] == "wilson"
    assert 0.0 < margin_width < bound_width
    assert stats["samples"] == 10000
    # every sample's verdict is the scan's: captured exactly when its theta0 lies in the window
    # (a sample within 1e-6 deg of an edge may fall either way)
    theta = res.table["x_theta0_deg"]
    inside = (theta > edges[0][0]) & (theta < edges[1][0])
    near = np.minimum(abs(theta - edges[0][0]), abs(theta - edges[1][0])) < 1e-6
    captured = M.rule_mask(study, res.table)
    assert np.array_equal(captured[~near], inside[~near])
    # the samples the verdict refuses are outside the window (a slack tether), never inside it
    assert not np.any(inside & (res.table["outcome"] != M.OK))


def test_theta0_interval_covers_the_window_in_95_percent_of_seeds(theta0_run):
    """The interval as a statistic: over 400 seeds of 200 samples each, the Wilson 95 % interval
    of the captured fraction contains the true window fraction in about 95 % of them. A sample's
    verdict is its theta0's place in the window (the test above shows it on 10,000 samples), so
    each seed's count is its draws inside the window: the sampler and the interval, not one seed."""
    study, _, _ = theta0_run
    windows = _windows_by_scan(study.base["design_mass_kg"])
    (a, _), (b, _) = windows[BOUND_ECCENTRICITY][1]
    truth = (b - a) / 360.0
    seeds, n = 400, 200
    covered = 0
    for seed in range(1, seeds + 1):
        s = replace(study, seed=seed)
        k = sum(a < M.draw(s, i)["theta0_deg"] < b for i in range(n))
        lo, hi = M.wilson_interval(int(k), n)
        covered += lo <= truth <= hi
    # binomial: sd sqrt(0.95 * 0.05 / 400) = 1.1 %; 3 sd, plus 1.2 % for the Wilson interval's own
    # exact coverage near p = 0.16 at n = 200 (94.6 to 96.1 % as p moves by 0.005: k is discrete)
    assert abs(covered / seeds - 0.95) <= 3 * math.sqrt(0.95 * 0.05 / seeds) + 0.012, covered


def test_interval_shrinks_as_one_over_sqrt_n(theta0_run, tmp_path):
    _, _, big = theta0_run
    small = M.statistics(M.run(theta0_uniform(10000 // 16, seed=7), tmp_path, workers=2))
    w_big = big["captured_ci95"][1] - big["captured_ci95"][0]
    w_small = small["captured_ci95"][1] - small["captured_ci95"][0]
    assert w_small / w_big == pytest.approx(4.0, rel=0.2)
    # and the interval itself: width * sqrt(N) tends to 2 z sqrt(p (1 - p))
    for n in (10**4, 10**6):
        lo, hi = M.wilson_interval(int(0.3 * n), n)
        assert (hi - lo) * math.sqrt(n) == pytest.approx(2 * M.Z95 * math.sqrt(0.21), rel=5.0 / math.sqrt(n) + 1e-6)


# --- zero dispersions: the deterministic runs, exactly --------------------------------------
def test_zero_dispersions_give_the_sizing_exactly():
    study = M.study_from_dict({"base": VENUS_POINT, "samples": 3})
    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(), InitialConditions(math.radians(95), math.radians(0.16)),
                          ps.asymptote_margin_rad)
    r = size_tether(fb, ps.material)
    assert study.base["nominal_mass_kg"] == r.tether_mass
    for i in range(3):
        row = M.evaluate_sample(study, i)
        assert row["outcome"] == M.OK
        assert row["e2_release"] == row["e2_min"] == r.e2_min
        assert row["tension_max_n"] == r.tension_max and row["tension_min_n"] == r.tension_min
        assert row["required_mass_kg"] == r.tether_mass
        assert row["f_release_deg"] == math.degrees(r.f_at_e2_min)


def test_zero_dispersions_on_a_rigid_scenario_give_simulate_exactly():
    study = M.study_from_dict({"base": {"scenario": "table3_venus.yaml"}, "samples": 1,
                               "dispersions": {"theta0_deg": {"sigma": 0.0}, "release_time_s": {"sigma": 0.0}}})
    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(None, 37.1),
                          InitialConditions(math.radians(95), math.radians(0.16)), ps.asymptote_margin_rad)
    s = simulate(fb)[1]
    row = M.evaluate_sample(study, 0)
    assert study.base["design_mass_kg"] == 37.1
    assert (row["e2_release"], row["tension_max_n"], row["tension_min_n"]) == (s.e2_min, s.tension_max,
                                                                               s.tension_min)


@pytest.fixture(scope="module")
def controlled_study():
    return M.load_study(CONFIG / "table4_case1_controlled.yaml")


def test_zero_dispersions_controlled_give_the_in_core_run_exactly(controlled_study):
    study = replace(controlled_study, dispersions={})
    row = M.evaluate_sample(study, 0)
    run = run_in_core(scenario_from_dict(study.base["scenario"]), keep_states=True)
    assert run.captured and row["outcome"] == M.OK
    assert row["e2_release"] == run.release.payload.eccentricity
    assert row["f_release_deg"] == math.degrees(run.release.true_anomaly)
    # the peak eq-29 tension up to the release, over the states the suite publishes
    k = run.release.step
    assert row["tension_max_n"] == max(s.tension_cm for s in run.states[:k + 1])
    assert row["apoapsis_m"] == run.release.payload.apoapsis_radius


def test_capture_rule_bound_margin_stable():
    """--capture (the rule of core/capture.py) decides captured_fraction; bound, margin and
    stable fractions are reported beside it. At the Venus optimum the released payload's apoapsis
    is 2.17 Hill radii (from the payload's orbit at release): never a stable capture at
    k = 0.5, always one once k is above the sample's own apoapsis ratio."""
    base = {"base": VENUS_POINT, "samples": 3, "scale_study": {"samples": 0}}
    plain = M.study_from_dict(base)
    res = M.Result(plain, table([M.evaluate_sample(plain, i) for i in range(3)]))
    hill = data.hill_radius("venus")
    ratio = res.table["apoapsis_m"][0] / hill
    assert ratio == pytest.approx(2.17, abs=0.01)
    stats = M.statistics(res)
    assert stats["capture"] == "bound" and stats["captured_fraction"] == stats["bound_fraction"] == 1.0
    assert stats["design_margin_fraction"] == 1.0 and stats["stable_fraction"] == 0.0
    assert stats["apoapsis_hill_quantiles"]["p50"] == pytest.approx(ratio, rel=1e-12)
    for rule, k, expected in (("margin", 0.5, 1.0), ("stable", 0.5, 0.0), ("stable", 1.001 * ratio, 1.0),
                              ("stable", 0.999 * ratio, 0.0)):
        study = M.study_from_dict(dict(base, capture=rule, hill_fraction=k))
        st = M.statistics(M.Result(study, res.table))
        assert (st["capture"], st["captured_fraction"]) == (rule, expected), (rule, k)
    # an unbound payload is never stable, whatever k
    unbound = dict(res.table, e2_release=np.full(3, 1.01), apoapsis_m=np.full(3, -1e9))
    study = M.study_from_dict(dict(base, capture="stable", hill_fraction=10.0))
    assert M.statistics(M.Result(study, unbound))["captured_fraction"] == 0.0
    with pytest.raises(M.InputError, match="capture"):
        M.study_from_dict(dict(base, capture="loose"))


def test_actuator_errors_enter_the_closed_loop(controlled_study):
    base = replace(controlled_study, dispersions={})
    nominal = M.evaluate_sample(base, 0)
    for name in ("tension_bias_n", "tension_noise_n", "tension_lag_s"):
        one = replace(controlled_study, dispersions={name: controlled_study.dispersions[name]})
        row = M.evaluate_sample(one, 3)
        assert row["e2_min"] != nominal["e2_min"], name
        assert M.evaluate_sample(one, 3)["e2_min"] == row["e2_min"]   # its own stream: the same again


def test_shared_step_anomalies_leave_a_sample_as_it_is(controlled_study):
    """The samples of one conic share the array of step anomalies that the closed loop fills as it
    goes: a sample run first (nothing solved yet) and one run after others (reading what they
    solved) give the same row, and the array holds Kepler's solution of every step reached."""
    M._ANOMALIES.clear()
    first = M.evaluate_sample(controlled_study, 5)
    for i in (0, 1, 2):
        M.evaluate_sample(controlled_study, i)
    again = M.evaluate_sample(controlled_study, 5)
    assert all(first[k] == again[k] or (math.isnan(first[k]) and math.isnan(again[k])) for k in M.FIELDS)
    (key, fs), = M._ANOMALIES.items()
    f_start, n, t_start, duration, step, ecc, mu, slr = key
    reached = np.flatnonzero(np.isfinite(fs))
    assert reached[0] == 0 and len(reached) > n // 2
    from tether_capture.core.conic import true_anomaly_at
    for k in reached[1::997]:
        assert fs[k] == true_anomaly_at(t_start + min(k * step, duration), ecc, mu, slr)


def test_uncontrolled_profile_of_case1_is_no_release_with_its_reason():
    """Table 4 case 1 with the nominal commanded length: min e2 about 1.006 (the paper, the model
    notes), so the release monitor never fires: a failure with that reason, not a capture."""
    study = M.study_from_dict({"base": {"scenario": "table4_case1.yaml"}, "samples": 2,
                               "dispersions": {"tension_bias_n": {"sigma": 0.0}}})
    res = M.Result(study, table([M.evaluate_sample(study, i) for i in range(2)]))
    stats = M.statistics(res)
    assert stats["captured_fraction"] == 0.0
    assert list(stats["failures"]) == [M.REASONS[M.FAIL_NO_RELEASE]]
    assert 1.0 < res.table["e2_min"][0] < 1.01
    # the tether still has to hold the flight: its eq-30 mass is reported
    assert np.all(np.isfinite(res.table["required_mass_kg"]))


# --- reproducible wherever it runs -------------------------------------------------------------
def _mixed_study():
    return M.load_study(CONFIG / "venus_optimum_realistic.yaml")


def test_per_sample_results_do_not_depend_on_where_they_ran(tmp_path, controlled_study):
    distributed = pytest.importorskip("distributed")
    study = replace(_mixed_study(), samples=40, chunk=7, scale_samples=0)
    reference = table([M.evaluate_sample(study, i) for i in range(40)])
    for workers in (1, 2):
        res = M.run(study, tmp_path / f"w{workers}", workers=workers)
        assert same_table(res.table, reference), workers
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        res = M.run(study, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert same_table(res.table, reference)
    # a sample's draws are its own: the same whatever the sample count
    assert same_table(M.run(replace(study, samples=25), tmp_path / "w25", workers=2).table,
                      {k: v[:25] for k, v in reference.items()})
    # the controlled path too (its noise sequences come from the sample's own streams)
    ctl = replace(controlled_study, samples=4, chunk=2, scale_samples=0)
    res = M.run(ctl, tmp_path / "ctl", workers=2)
    assert same_table(res.table, table([M.evaluate_sample(ctl, i) for i in range(4)]))


def test_interrupted_run_resumes_to_the_same_result(tmp_path):
    study = replace(_mixed_study(), samples=60, chunk=5, scale_samples=10, scale_factors=(0.0, 1.0))
    whole = M.run(study, tmp_path / "whole", workers=2)
    out = tmp_path / "cut"
    chunk_dir = out / "chunks"
    with pytest.raises(SearchInterrupted):
        M.run(study, out, workers=2, interrupt=lambda: len(list(chunk_dir.glob("*.npz"))) >= 3)
    kept = len(list(chunk_dir.glob("*.npz")))
    assert 3 <= kept < len(M.chunk_specs(study))
    seen = []
    resumed = M.run(study, out, workers=2, progress=lambda d, t, resumed=False: seen.append((d, resumed)))
    assert seen[0] == (kept, True)
    assert same_table(resumed.table, whole.table)
    for k in whole.scale_tables:
        assert same_table(resumed.scale_tables[k], whole.scale_tables[k])
    # another study refuses the directory
    with pytest.raises(M.InputError):
        M.run(replace(study, seed=7), out, workers=1)


# --- statistics and sizing ----------------------------------------------------------------------
def test_mass_for_reliability_is_the_order_statistic():
    req = np.arange(1.0, 1001.0)
    assert M.mass_for_reliability(req, 0.997) == (997.0, 997)
    assert M.mass_for_reliability(req, 0.5) == (500.0, 500)
    req[:2] = np.nan   # invalid samples count against the reliability
    assert M.mass_for_reliability(req, 0.997) == (999.0, 997)
    assert M.mass_for_reliability(req, 0.999)[0] is None   # 2 of 1000 invalid: 99.9 % out of reach


def test_strength_dispersion_alone_scales_the_sizing():
    """With only the strength dispersed, the trajectory is the nominal one: every sample's
    required mass is the sizing of eqs (30)-(31) at its own strength."""
    study = M.study_from_dict({"base": VENUS_POINT, "samples": 5,
                               "dispersions": {"strength_pa": {"sigma": 4e8, "limits": [2e9, 6e9]}}})
    ps = data.paper_system()
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(), InitialConditions(math.radians(95), math.radians(0.16)),
                          ps.asymptote_margin_rad)
    nominal = size_tether(fb, ps.material)
    for i in range(5):
        row = M.evaluate_sample(study, i)
        strength = row["x_strength_pa"]
        assert 2e9 <= strength <= 6e9
        r = size_tether(fb, M.Material(strength, ps.material.density, ps.material.safety_factor))
        assert row["required_mass_kg"] == pytest.approx(r.tether_mass, rel=1e-12)
        assert row["e2_release"] == nominal.e2_min and row["tension_max_n"] == nominal.tension_max


# --- the command line ------------------------------------------------------------------------
def test_cli_json(tmp_path, capsys):
    spec = tmp_path / "d.yaml"
    spec.write_text("base: {planet: venus, theta0_deg: 95.0, theta_rate0_deg_s: 0.16}\n"
                    "dispersions:\n  theta0_deg: {dist: normal, sigma: 1.0}\n"
                    "  theta_rate0_deg_s: {sigma: 0.005}\n  release_time_s: {sigma: 10.0}\n"
                    "scale_study: {factors: [0.0, 2.0], samples: 50}\n")
    rc = cli.main(["montecarlo", str(spec), "--samples", "300", "--seed", "3", "--workers", "2",
                   "--out", str(tmp_path / "o"), "--no-progress", "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    res = json.loads(out)
    for key in ("samples", "captured_fraction", "captured_ci95", "design_margin_fraction", "e2_quantiles",
                "tension_max_quantiles", "tether_mass_for_reliability_kg", "nominal_tether_mass_kg", "failures",
                "wall_s", "files"):
        assert key in res, key
    assert res["samples"] == 300 and res["seed"] == 3
    assert set(res["e2_quantiles"]) == {"p01", "p50", "p99"}
    assert res["captured_ci95"][0] <= res["captured_fraction"] <= res["captured_ci95"][1]
    assert res["design_margin_fraction"] <= res["captured_fraction"]
    assert res["tether_mass_for_reliability_kg"] >= res["required_mass_quantiles"]["p50"]
    lines = Path(res["files"]["table"]).read_text().splitlines()
    assert len(lines) == 301 and lines[0].startswith("sample,outcome,e2_release")
    assert len(res["files"]["figures"]) == 3
    for f in res["files"]["figures"]:
        assert Path(f).read_bytes()[:4] == b"\x89PNG"
    assert set(res["capture_vs_scale"]) == {"theta0_deg", "theta_rate0_deg_s", "release_time_s"}
    assert res["capture"] == "bound" and res["captured_fraction"] == res["bound_fraction"]
    # --capture stable on the same chunks (the rule is not part of them): at Venus no capture is stable
    rc = cli.main(["montecarlo", str(spec), "--samples", "300", "--seed", "3", "--workers", "1", "--capture",
                   "stable", "--out", str(tmp_path / "o"), "--no-progress", "--json"])
    st = json.loads(capsys.readouterr().out)
    assert rc == 0 and st["capture"] == "stable" and st["captured_fraction"] == st["stable_fraction"] == 0.0
    assert st["bound_fraction"] == res["captured_fraction"] and st["apoapsis_hill_quantiles"]["p01"] > 0.5
    assert cli.main(["montecarlo", str(spec), "--capture", "stable", "--hill-fraction", "-1", "--out",
                     str(tmp_path / "o"), "--json"]) == 2


BAD = [
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta9_deg: {sigma: 1}}\n", "dispersions.theta9_deg"),
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta0_deg: {sigma: -1}}\n", "dispersions.theta0_deg.sigma"),
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta0_deg: {dist: uniform}}\n", "dispersions.theta0_deg.range"),
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta0_deg: {dist: cauchy, sigma: 1}}\n",
     "dispersions.theta0_deg.dist"),
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta0_deg: {sigma: 1, limits: [5, 1]}}\n",
     "dispersions.theta0_deg.limits"),
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {tension_bias_n: {sigma: 1}}\n", "dispersions.tension_bias_n"),
    ("base: {planet: pluto, theta0_deg: 95}\n", "planet"),
    ("base: {scenario: nowhere.yaml}\n", "scenario_file"),
    ("dispersions: {}\n", "base"),
    ("base: {planet: venus, theta0_deg: 95}\nsamples: 0\n", "samples"),
    ("base: {planet: venus, theta0_deg: 95}\nreliability: 1.5\n", "reliability"),
    ("base: {planet: venus, theta0_deg: 95\n", "dispersion_file"),
    ("base: {planet: venus, theta0_deg: 95}\nsamplez: 3\n", "samplez"),
    # a Table 3 point's numbers in the scenario file's ranges, not only finite
    ("base: {planet: venus, theta0_deg: 1.0e300}\n", "base.theta0_deg"),
    ("base: {planet: venus, theta0_deg: 95, theta_rate0_deg_s: 50}\n", "base.theta_rate0_deg_s"),
    ("base: {planet: venus, theta0_deg: 95, tether_mass_kg: 1.0e300}\n", "base.tether_mass_kg"),
    # the cost of the whole study: 3,000 factors of 2,000 samples each (6e6 flybies per dispersion)
    ("base: {planet: venus, theta0_deg: 95}\nsamples: 2000\ndispersions: {theta0_deg: {sigma: 1}, "
     "theta_rate0_deg_s: {sigma: 0.01}}\nscale_study: {samples: 2000, factors: ["
     + ", ".join(str(0.001 * (i + 1)) for i in range(3000)) + "]}\n", "scale_study"),
    # the number of factors, whatever the samples: each is a study of its own (schema's bound + 1)
    ("base: {planet: venus, theta0_deg: 95}\ndispersions: {theta0_deg: {sigma: 1}}\nscale_study: {samples: 1, "
     "factors: [" + ", ".join(str(0.01 * (i + 2)) for i in range(int(schema.DISPERSION["scale_study_factors"].high) + 1))
     + "]}\n", "scale_study.factors"),
]


@pytest.mark.parametrize("text,name", BAD)
def test_bad_dispersion_file_is_one_line_and_exit_2(tmp_path, capsys, text, name):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    rc = cli.main(["montecarlo", str(spec), "--out", str(tmp_path / "o"), "--no-progress", "--json"])
    captured = capsys.readouterr()
    assert rc == 2
    assert json.loads(captured.out)["exit_status"] == 2          # --json: one object, on errors too
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tether-capture: error: ") and name in lines[0], lines


def test_bad_options_exit_2(tmp_path, capsys):
    args = ["montecarlo", str(CONFIG / "venus_theta0_uniform.yaml"), "--out", str(tmp_path), "--no-progress"]
    assert cli.main(args + ["--samples", "0"]) == 2
    assert cli.main(args + ["--workers", "0"]) == 2
    assert cli.main(args + ["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "samples" in capsys.readouterr().err


def test_shipped_examples_load():
    for path in sorted(CONFIG.glob("*.yaml")):
        study = M.load_study(path)
        assert study.samples >= 1000 and study.dispersions, path


def test_a_stopped_sampling_keeps_the_json_promise(tmp_path, capsys, monkeypatch):
    """SIGINT while sampling (the analysis raises SearchInterrupted between chunks): exit 130 and,
    with --json, one JSON object saying so (it printed nothing on stdout)."""
    def stopped(*_a, **_k):
        raise SearchInterrupted("stopped after 3 of 12 chunks")
    monkeypatch.setattr(M, "run", stopped)
    rc = cli.main(["montecarlo", str(CONFIG / "venus_theta0_uniform.yaml"), "--out", str(tmp_path), "--json"])
    cap = capsys.readouterr()
    assert rc == 130
    lines = cap.out.strip().splitlines()
    assert len(lines) == 1 and json.loads(lines[0])["interrupted"] is True and json.loads(lines[0])["exit_status"] == 130
    assert len(cap.err.strip().splitlines()) == 1 and "resume" in cap.err
