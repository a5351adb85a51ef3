"""Campaigns through the node suite: a sample is a `tether-capture run`, an outside controller in
another process flying the same law gives the built-in's results bit for bit, faults are named,
bad input is one line. Cheap: Table 4 case 1 at 10-s steps (1128 steps a sample; it captures at these steps too)."""
import json
import math

import numpy as np
import pytest
import yaml

from suite_helpers import ROOT, SCENARIOS

from tether_capture import bag as bagmod
from tether_capture import cli
from tether_capture.analysis import campaign as C
from tether_capture.analysis import montecarlo as M
from tether_capture.incore import run_in_core
from tether_capture.replay import compare_rows
from tether_capture.ros.convert import state_msg

PROFILE = yaml.safe_load((ROOT / "config" / "campaigns" / "table4_case1.yaml").read_text())["base"]["length_profile"]
BASE = {"scenario": str(SCENARIOS / "table4_case1.yaml"), "step_s": 10.0, "length_profile": PROFILE}
OUTSIDE = {"name": "outside", "command": ["{python}", str(ROOT / "config" / "campaigns" / "outside_eq43.py")]}


def campaign(**changes):
    raw = {"base": BASE, "samples": 1, "seed": 3, "chunk": 1, "controllers": ["builtin"], "bags": 0, "max_bags": 0}
    raw.update(changes)
    return json.loads(json.dumps(raw))      # no shared objects (YAML aliases, which the loader refuses)


def rows_of(states):
    return bagmod.state_rows([state_msg(s) for s in states])


def test_an_undispersed_sample_is_the_run_and_the_monte_carlos_sample(tmp_path, capsys):
    c = C.campaign_from_dict(campaign())
    row, result = C.run_sample(c, 0, c.controllers[0], keep_result=True)
    # `tether-capture run` on the same scenario, recorded: every state equal, field for field
    scen_file = tmp_path / "case1.yaml"
    scen_file.write_text(yaml.safe_dump(C.sample_scenario(c, 0)[0].as_params_file()))
    bag = tmp_path / "run_bag"
    assert cli.main(["run", str(scen_file), "--record", str(bag), "--no-progress", "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert out["release"] is not None, "the case releases at 10-s steps (a release to compare)"
    assert row["release_step"] == out["release"]["step"]
    assert row["e2_release"] == out["release"]["payload"]["e"]
    recorded = bagmod.read_bag(bag).states
    assert len(recorded) == len(result.states)
    assert compare_rows(bagmod.state_rows(recorded), rows_of(result.states), 0.0, 0.0) is None
    # the in-core Monte Carlo's sample of the same study (no dispersion): its compiled loop holds
    # the tension the controller node sends (the recipe's formula), so the same numbers, bit for bit
    mc = M.evaluate_sample(M.study_from_dict({"base": BASE, "samples": 1, "seed": 3}, "<test>", SCENARIOS), 0)
    assert mc["outcome"] == M.OK
    for key in ("f_release_deg", "e2_release", "e2_min", "tension_max_n", "length_max_m"):
        assert row[key] == mc[key], key


def test_an_outside_controller_from_the_recipe_gives_the_builtins_samples_bit_for_bit(tmp_path, capsys):
    """Dispersed samples with a fault, actuator noise, a sensor model and the release monitor's e2
    noise: the outside controller (docs/interfaces.md's recipe, in another process) sends the
    built-in's tensions bit for bit, so every paired difference is exactly 0.0."""
    values = yaml.safe_load((SCENARIOS / "table4_case1.yaml").read_text())
    values["/**"]["ros__parameters"]["sensor"] = {"angle_noise_rad": 1e-4, "angle_rate_noise_rad_s": 1e-7,
                                                  "length_noise_m": 0.5, "length_rate_noise_m_s": 1e-3}
    scen_file = tmp_path / "case1_sensed.yaml"
    scen_file.write_text(yaml.safe_dump(values))
    dispersions = {"theta0_deg": {"sigma": 1.0}, "tension_bias_n": {"sigma": 0.5}, "tension_noise_n": {"sigma": 2.0},
                   "release_time_s": {"sigma": 10.0, "limits": [0.0, None]}, "release_e2_noise": {"sigma": 1e-5}}
    path = tmp_path / "pair.yaml"
    path.write_text(yaml.safe_dump(campaign(base=dict(BASE, scenario=str(scen_file)), samples=3, dispersions=dispersions,
                                            faults=[{"kind": "tension_bias", "at_s": 3000.0, "bias_n": 0.3}],
                                            controllers=["builtin", OUTSIDE], bags=1, max_bags=1)))
    out_dir = tmp_path / "out"
    code = cli.main(["campaign", str(path), "--out", str(out_dir), "--no-progress", "--json"])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0, obj
    pair = obj["paired"]
    assert pair["release_step_differs"] == 0 and pair["verdict_differs"] == []
    for name, d in pair["differences"].items():
        assert d["one_side_only"] == 0 and d["zero_pairs"] == d["pairs"], (name, d)
        assert d["pairs"] == 0 or d["max_abs"] == 0.0, (name, d)
    a = np.genfromtxt(out_dir / "samples_builtin.csv", delimiter=",", names=True)
    b = np.genfromtxt(out_dir / "samples_outside.csv", delimiter=",", names=True)
    for k in C.FIELDS:
        if k != "wall_s":
            assert np.array_equal(a[k], b[k], equal_nan=True), k
    assert np.nansum(a["released"]) >= 1, "a release to compare"
    assert a["fired_tension_bias"] == pytest.approx([3000.0] * 3, abs=10.0)
    # three different draws, both controllers on the same ones
    assert len(set(a["x_theta0_deg"])) == 3
    for name in ("builtin", "outside"):
        card = obj["scorecards"][name]
        assert card["samples"] == 3
        assert card["captured_ci95"] == M.wilson_interval(card["captured"], 3)
    # the worst sample of each flown again into a bag: the table's run again, and the bag replays
    # (its dispersed scenario, fault, sensor draws and, for the outside controller, its commands)
    assert [k["same_as_table"] for k in obj["bags"]] == [True, True]
    for kept in obj["bags"]:
        assert cli.main(["replay", kept["bag"], "--no-progress", "--json"]) == 0, kept["bag"]
        assert json.loads(capsys.readouterr().out)["identical_within_tolerance"]
    for f in obj["files"]["figures"]:
        assert f.endswith(".png") and (out_dir / f.split("/")[-1]).stat().st_size > 0


def test_the_worst_samples_bag_opens_in_replay_and_bag_plot(tmp_path, capsys):
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(campaign(controllers=["builtin", OUTSIDE], bags=1, max_bags=1)))
    assert cli.main(["campaign", str(path), "--out", str(tmp_path / "out"), "--no-progress", "--json"]) == 0
    obj = json.loads(capsys.readouterr().out)
    assert [k["same_as_table"] for k in obj["bags"]] == [True, True]
    for kept in obj["bags"]:
        assert cli.main(["replay", kept["bag"], "--no-progress", "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["identical_within_tolerance"]
    assert cli.main(["bag", "plot", obj["bags"][-1]["bag"], "--out", str(tmp_path / "plot"), "--json"]) == 0
    assert all(f.endswith(".png") for f in json.loads(capsys.readouterr().out)["figures"])


def test_the_shipped_campaigns_5_s_steps_give_the_verdict_of_1_s_steps():
    """config/campaigns/table4_case1.yaml flies 5-s steps, the Monte Carlo file 1-s: undispersed,
    the case captures at both (its optimised profile reaches e2 = 0.9948 against the 0.995 release
    threshold), their release eccentricities within a tenth of their distance to 1. The in-core
    runner is the suite's arithmetic bit for bit (the test above)."""
    c = C.load_campaign(ROOT / "config" / "campaigns" / "table4_case1.yaml")
    scen, drawn = C.sample_scenario(c, None)
    assert scen["step_s"] == 5.0 and drawn == {}
    coarse = run_in_core(scen)
    fine = run_in_core(scen.with_values(step_s=1.0))
    assert coarse.captured and fine.captured
    e2 = (coarse.release.payload.eccentricity, fine.release.payload.eccentricity)
    assert max(e2) < scen["capture_eccentricity"] and abs(e2[0] - e2[1]) < 0.1 * (1.0 - min(e2)), e2


def test_a_rerun_resumes_from_the_chunks_on_disk(tmp_path):
    c = C.campaign_from_dict(campaign(samples=2, dispersions={"theta0_deg": {"sigma": 1.0}}))
    first = C.run(c, tmp_path)
    calls = []
    again = C.run(c, tmp_path, progress=lambda done, total, resumed=False: calls.append((done, total, resumed)))
    assert calls == [(2, 2, True)]          # nothing flown again
    for k in C.FIELDS:
        assert np.array_equal(first.tables["builtin"][k], again.tables["builtin"][k], equal_nan=True), k


@pytest.mark.parametrize("fault", [{"kind": "reel_jam", "at_s": 2000.0}, {"kind": "tension_dropout", "at_s": 2000.0}])
def test_a_fault_changes_the_outcome_and_is_named_in_the_scorecard(fault):
    nominal = C.run_sample(C.campaign_from_dict(campaign()), 0, C.Controller("builtin"))
    c = C.campaign_from_dict(campaign(faults=[fault]))
    row = C.run_sample(c, 0, c.controllers[0])
    assert row[f"fired_{fault['kind']}"] == pytest.approx(2000.0, abs=10.0)
    changed = (row["captured"] != nominal["captured"] or row["fault"] != nominal["fault"]
               or not row["e2_release"] == nominal["e2_release"])
    assert changed, (row, nominal)
    table = {k: np.array([row[k]]) for k in C.FIELDS}
    card = C.scorecard(c, "builtin", table)
    assert card["faults_fired"] == {fault["kind"]: 1}
    assert "fired in 1" in C.summary_text({"builtin": card}, None, {"summary": "s.json"})


@pytest.mark.parametrize("change, named", [
    ({"controllers": ["builtin", "builtin"]}, "controllers"),
    ({"controllers": [{"name": "Bad Name", "command": ["x"]}]}, "controllers[0].name"),
    ({"controllers": [{"name": "x", "command": []}]}, "controllers[0].command"),
    ({"controllers": ["builtin", dict(OUTSIDE), dict(OUTSIDE, name="other")]}, "controllers"),
    ({"scale_study": {"samples": 10}}, "scale_study"),
    ({"bags": -1}, "bags"),
    ({"start_timeout_s": 0.0}, "start_timeout_s"),
    ({"faults": [{"kind": "no_such_fault", "at_s": 1.0}]}, "faults"),
    ({"dispersions": {"v_inf_km_s": {"sigma": 0.1}}}, "dispersions.v_inf_km_s"),
    ({"dispersions": {"release_time_s": {"sigma": 10.0}}}, "dispersions.release_time_s"),
])
def test_bad_campaign_files_are_one_line_naming_the_key(tmp_path, capsys, change, named):
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(campaign(**change)))
    assert cli.main(["campaign", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"tether-capture: error: {named}"), err


def test_an_outside_controller_that_exits_is_named(tmp_path, capsys):
    path = tmp_path / "dead.yaml"
    path.write_text(yaml.safe_dump(campaign(controllers=[{"name": "dead", "command": ["{python}", "-c",
                                                                                      "raise SystemExit(7)"]}])))
    assert cli.main(["campaign", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "controllers.dead.command" in err[0] and "status 7" in err[0], err


@pytest.mark.slow
def test_a_dask_cluster_gives_the_same_table(tmp_path):
    from distributed import Client, LocalCluster

    c = C.campaign_from_dict(campaign(samples=2, dispersions={"theta0_deg": {"sigma": 1.0}}))
    local = C.run(c, tmp_path / "local", workers=2)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
        dask = C.run(c, tmp_path / "dask", scheduler=client)
    for k in C.FIELDS:
        if k != "wall_s":
            assert np.array_equal(local.tables["builtin"][k], dask.tables["builtin"][k], equal_nan=True), k
