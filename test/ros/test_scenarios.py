"""Scenario files: the shipped ones load; bad ones are refused with one clear line."""
import json

import pytest

from suite_helpers import SCENARIOS
from tether_capture import cli
from tether_capture.core import InputError
from tether_capture.scenario import load_scenario

GOOD = """\
/**:
  ros__parameters:
    planet: venus
    tether_mass_kg: 37.1
    theta0_deg: 95.0
    theta_rate0_deg_s: 0.16
"""


def test_shipped_scenarios_load():
    names = sorted(p.stem for p in SCENARIOS.glob("*.yaml"))
    for planet in ("venus", "earth", "mars", "jupiter", "saturn", "uranus", "neptune"):
        assert f"table3_{planet}" in names
    assert "table4_case1" in names and "table4_case2" in names
    for p in SCENARIOS.glob("*.yaml"):
        load_scenario(p)


BAD = {
    "missing planet": (GOOD.replace("    planet: venus\n", ""), "planet"),
    "unknown parameter": (GOOD + "    tether_colour: red\n", "tether_colour"),
    "wrong type": (GOOD.replace("theta0_deg: 95.0", "theta0_deg: ninety"), "theta0_deg"),
    "bool for number": (GOOD.replace("theta0_deg: 95.0", "theta0_deg: true"), "theta0_deg"),
    "out of range": (GOOD + "    step_s: -1.0\n", "step_s"),
    "non-finite": (GOOD + "    step_s: .nan\n", "step_s"),
    "unknown planet": (GOOD.replace("planet: venus", "planet: pluto"), "planet"),
    "bad mode": (GOOD + "    mode: turbo\n", "mode"),
    "inverted clamp": (GOOD + "    tension_min_n: 500.0\n    tension_max_n: 100.0\n", "tension_max_n"),
    "tether too long": (GOOD + "    tether_length_m: 7.0e6\n", "tether_length_m"),
    "malformed yaml": ("/**:\n  ros__parameters: [planet: venus\n", "scenario_file"),
    "not a params file": ("planet: venus\n", "scenario_file"),
    "empty profile": (GOOD + "    length_profile: []\n", "length_profile"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_scenario_file(tmp_path, capsys, case):
    text, name = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(InputError, match=name):
        load_scenario(path)
    code = cli.main(["run", str(path), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and name in err[0] and "Traceback" not in err[0]


def test_missing_scenario_file(capsys, tmp_path):
    assert cli.main(["run", str(tmp_path / "nope.yaml")]) == 2
    assert "scenario_file" in capsys.readouterr().err


def test_run_json_contract(capsys):
    code = cli.main(["run", str(SCENARIOS / "table3_venus.yaml"), "--no-progress", "--json", "--step-s", "20"])
    obj = json.loads(capsys.readouterr().out)
    assert code == 0
    assert obj["captured"] is True and obj["steps"] > 0 and obj["wall_s"] > 0
    rel = obj["release"]
    for body in ("payload", "main"):
        assert set(rel[body]) >= {"a_m", "e", "i_deg", "periapsis_m"}
    assert rel["payload"]["e"] < 0.995 < rel["main"]["e"]
    assert "true_anomaly_deg" in rel and "time_s" in rel


def test_run_without_capture_exits_1(capsys):
    code = cli.main(["run", str(SCENARIOS / "table4_case1.yaml"), "--no-progress", "--json", "--step-s", "20"])
    obj = json.loads(capsys.readouterr().out)
    assert code == 1 and obj["captured"] is False and obj["release"] is None
