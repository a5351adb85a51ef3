"""The command line: JSON contracts and bad input (one line, exit status 2)."""
import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tether_capture import cli

VENUS = ["--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16"]


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_arrival_json(capsys):
    code, out, _ = run(capsys, "arrival", "--json")
    assert code == 0
    obj = json.loads(out)
    rows = {r["planet"]: r for r in obj["planets"]}
    assert set(rows) == {"venus", "earth", "mars", "jupiter", "saturn", "uranus", "neptune"}
    assert round(rows["mars"]["e"], 3) == 1.640
    assert round(rows["venus"]["m_prop_kg"], 1) == 104.7


def test_size_json(capsys):
    code, out, _ = run(capsys, "size", *VENUS, "--json")
    assert code == 0
    obj = json.loads(out)
    for key in ("diameter_mm", "tether_mass_kg", "e2_min", "f_at_e2_min_deg", "tension_max_n",
                "tension_min_n", "iterations"):
        assert key in obj
    assert obj["tether_mass_kg"] == pytest.approx(37.1, rel=5e-3)


def test_simulate_writes_outputs(capsys, tmp_path):
    prefix = tmp_path / "v"
    code, out, _ = run(capsys, "simulate", *VENUS, "--line-density-kg-km", "0.371", "--out", str(prefix),
                       "--json", "--samples", "201")
    assert code == 0
    obj = json.loads(out)
    for key in ("e2_min", "f_at_e2_min_deg", "tension_max_n", "rhs_evaluations", "wall_s"):
        assert key in obj
    assert obj["e2_min"] < 0.995
    lines = Path(obj["trajectory_file"]).read_text().splitlines()
    assert len(lines) == 202 and lines[0].startswith("true_anomaly_rad,time_s")
    assert Path(obj["figure_file"]).stat().st_size > 10_000
    assert json.loads(Path(obj["summary_file"]).read_text())["e2_min"] == obj["e2_min"]


def test_simulate_reports_a_warm_call_and_the_first_call_apart(capsys, tmp_path, monkeypatch):
    """The first call in a process loads (or compiles) the compiled path: the flyby is integrated
    again and wall_s is that warm call's, the first call's time given apart; both calls give the
    same summary."""
    import tether_capture.core as core

    calls = []
    real = core.simulate

    def counted(*a, **k):
        sol, summ = real(*a, **k)
        calls.append(summ)
        return sol, summ
    monkeypatch.setattr(core, "simulate", counted)
    code, out, _ = run(capsys, "simulate", *VENUS, "--out", str(tmp_path / "c"), "--no-plot", "--json")
    obj = json.loads(out)
    assert code == 0 and len(calls) == 2 and obj["wall_s"] == calls[1].wall_s
    assert obj["first_call_s"] >= calls[0].wall_s > 0.0
    assert calls[0].e2_min == calls[1].e2_min == obj["e2_min"]
    code, out, _ = run(capsys, "simulate", *VENUS, "--out", str(tmp_path / "t"), "--no-plot")
    assert code == 0 and re.search(r"ms \(the first call, (loading|compiling) the compiled path, [0-9.]+ s\)", out)


def test_simulate_npz_and_scipy(capsys, tmp_path):
    import numpy as np
    code, out, _ = run(capsys, "simulate", *VENUS, "--out", str(tmp_path / "s"), "--format", "npz",
                       "--integrator", "scipy", "--no-plot", "--json")
    assert code == 0
    obj = json.loads(out)
    with np.load(obj["trajectory_file"]) as z:
        assert z["payload_eccentricity"].shape == (1001,)


BAD = [
    (["size", "--planet", "pluto", "--theta0-deg", "0", "--rate0-deg-s", "0"], "planet"),
    (["size", *VENUS, "--main-mass-kg", "0"], "main_mass_kg"),
    (["size", *VENUS, "--payload-mass-kg", "-800"], "payload_mass_kg"),
    (["size", *VENUS, "--length-km", "0"], "length_km"),
    (["size", *VENUS, "--length-km", "-5"], "length_km"),
    (["size", "--planet", "venus", "--theta0-deg", "nan", "--rate0-deg-s", "0.16"], "theta0_deg"),
    (["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "inf"], "rate0_deg_s"),
    (["size", *VENUS, "--strength-pa", "0"], "tether_strength_pa"),
    (["size", *VENUS, "--strength-pa=-4e9"], "tether_strength_pa"),
    (["size", *VENUS, "--safety-factor", "0.9"], "safety_factor"),
    (["size", *VENUS, "--density-kg-m3", "0"], "tether_density_kg_m3"),
    (["size", *VENUS, "--v-inf-km-s", "0"], "v_inf_km_s"),
    (["size", *VENUS, "--phi0-deg", "90"], "phi0_deg"),
    (["size", *VENUS, "--length-km", "7000"], "length_km"),
    (["size", *VENUS, "--length-km", "400"], "length_km"),    # Venus: periapsis altitude 498 km less 150 km
    (["size", *VENUS, "--periapsis-km", "1e10"], "periapsis_km"),   # outside the Hill sphere
    (["size", *VENUS, "--periapsis-km", "6100"], "periapsis_km"),   # in the atmosphere margin
    (["size", *VENUS, "--v-inf-km-s", "1e-6"], "v_inf_km_s"),
    # a spin no uniform tether of 100 km holds: at 5 deg/s, A (1 - (omega r1 / v_c)^2) < F m1 omega^2 r1 / sigma
    # for every A (r1 growing with the mass, v_c = sqrt(2 sigma / (F rho))), so eq (30) diverges; the spin is named
    (["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "5"], "theta_rate0_rad_s"),
    (["simulate", *VENUS, "--line-density-kg-km", "-1"], "line_density_kg_km"),
    (["simulate", *VENUS, "--samples", "1"], "samples"),
    (["size", *VENUS, "--integrator", "euler"], "--integrator"),
    (["size", "--planet", "venus"], "--theta0-deg"),
    (["size", *VENUS, "--rtol", "0"], "rtol"),
]


@pytest.mark.parametrize("argv,name", BAD, ids=[b[1] + str(i) for i, b in enumerate(BAD)])
def test_bad_input_one_line_exit_2(capsys, argv, name):
    code, out, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert name in lines[0]
    assert "Traceback" not in err


def test_bad_input_exit_status_of_the_console_script(tmp_path):
    exe = Path(sys.executable).with_name("tether-capture")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "tether_capture.cli"]
    proc = subprocess.run(cmd + ["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16",
                                 "--main-mass-kg", "-1"], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "main_mass_kg" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_unwritable_output_is_refused_before_the_run(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = run(capsys, "simulate", *VENUS, "--out", str(blocker / "sub" / "x"))
    assert code == 2 and "out" in err


HEAVY = ("numpy", "numba", "scipy", "rclpy", "matplotlib", "tether_capture.core.flyby")


@pytest.mark.parametrize("argv", [["--help"], ["arrival", "--json"]], ids=["help", "arrival"])
def test_light_commands_start_without_the_heavy_modules(argv):
    """The start-up: --help and arrival load none of numpy, numba, scipy, rclpy (what they
    cost to import is the start-up time; benchmarks/bench_startup.py times it)."""
    probe = ("import contextlib, io, json, sys\n"
             "from tether_capture.cli import main\n"
             "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
             "    try:\n"
             f"        code = main({argv!r})\n"
             "    except SystemExit as exc:\n"
             "        code = exc.code\n"
             f"print(json.dumps([code, sorted(m for m in {HEAVY!r} if m in sys.modules), len(out.getvalue())]))\n")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    code, loaded, chars = json.loads(proc.stdout)
    assert code == 0 and chars > 100, proc.stdout
    assert loaded == [], f"{argv} imported {loaded}"


def test_the_command_modules_import_only_the_standard_library():
    """Each cli/<command>.py loads its heavy modules inside its main(): importing them all (what
    --help does) adds nothing outside the standard library but the commands, the schema their
    options are checked by (core/schema.py) and the light modules it needs."""
    light = ("tether_capture", "tether_capture.integrators", "tether_capture.core", "tether_capture.core._numba_cache",
             "tether_capture.core.errors", "tether_capture.core.schema", "tether_capture.core.laws")
    probe = ("import sys\nbefore = set(sys.modules)\nimport tether_capture.cli\n"
             "print(sorted(m for m in set(sys.modules) - before if m.split('.')[0] not in sys.stdlib_module_names "
             f"and not m.startswith('tether_capture.cli') and m not in {light!r}))")
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout


def test_the_integrator_choices_are_the_cores():
    """--integrator offers exactly what the solver seam accepts (a new integrator needs no CLI edit
    beyond this list, and this test says so)."""
    from tether_capture.cli._common import INTEGRATORS
    from tether_capture.core.ode import INTEGRATORS as CORE
    assert INTEGRATORS == CORE


# --- every numeric option of every command, generated from the parsers and OPTION_RANGES ---------------------

def _numeric_options():
    """(words, option string, dest, type) of every numeric option of every command."""
    for words, parser in cli.leaf_commands():
        for a in parser._actions:
            if a.option_strings and a.type in (float, int):
                yield words, a.option_strings[0], a.dest, a.type


def _outside(rng, kind):
    """Values just outside a declared range (the bound itself where it is open), and NaN for floats."""
    import math
    shown, lo, hi, lo_open, hi_open = rng
    values = []
    for bound, is_open, away in ((lo, lo_open, -math.inf), (hi, hi_open, math.inf)):
        if not math.isfinite(bound):
            continue
        if kind is int:
            values.append(int(bound) if is_open else int(math.floor(bound)) - 1 if away < 0 else int(bound) + 1)
        else:
            values.append(bound if is_open else math.nextafter(bound, away))
    if kind is float:
        values.append(math.nan)
    return values


def _bad_value_cases():
    from tether_capture.cli._common import option_range
    cases = []
    for words, opt, dest, kind in _numeric_options():
        rng = option_range(words, dest)
        if rng is None:
            cases.append(pytest.param(words, opt, None, None, id=f"{' '.join(words)} {opt} has no declared range"))
            continue
        for v in _outside(rng, kind):
            cases.append(pytest.param(words, opt, repr(v) if kind is float else str(v), rng[0],
                                      id=f"{' '.join(words)} {opt}={v!r}"))
    return cases


BAD_VALUE_CASES = _bad_value_cases()


def test_the_generated_cases_cover_every_numeric_option():
    """The table below is read from the parsers: every numeric option of every command is in it
    (with at least one value outside its range), so a flag added later is covered the day it is."""
    covered = {(c.values[0], c.values[1]) for c in BAD_VALUE_CASES}
    assert covered == {(w, o) for w, o, _, _ in _numeric_options()}
    assert len({o for _, o in covered}) > 35 and len(BAD_VALUE_CASES) > 150


@pytest.mark.parametrize("words,opt,value,name", BAD_VALUE_CASES)
def test_every_numeric_option_refuses_a_value_outside_its_declared_range(capsys, words, opt, value, name):
    """Exit 2, one line naming the parameter and its range, one JSON object with --json; refused as
    the option is read, before the command starts (a progress bar, a directory): nothing else of the
    command line is needed, so none is given."""
    assert name is not None, f"{' '.join(words)} {opt}: no range declared in cli/_common.py's OPTION_RANGES"
    code = cli.main([*words, f"{opt}={value}", "--json"])
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, (code, err[-400:])
    assert name.split(" ")[0] in lines[0] and "allowed" in lines[0], lines[0]
    assert json.loads(out)["exit_status"] == 2 and len(out.strip().splitlines()) == 1


# the cases a red-team pass found running until killed, or failing late: each is refused at once
WHY = [
    (["threebody", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--orientations", "999999999"],
     "orientations"),
    (["threebody", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16", "--orbits", "1000",
      "--orientations", "100"], "orbits x orientations"),
    (["elastic", *VENUS, "--segments", "2000"], "segments"),
    (["elastic", *VENUS, "--segments", "100000000"], "segments"),
    (["elastic", *VENUS, "--young-gpa", "1e6"], "young_gpa"),
    (["elastic", *VENUS, "--young-gpa", "1e300"], "young_gpa"),
    (["elastic", *VENUS, "--tether-mass-kg", "1e300"], "tether_mass_kg"),
    (["sweep-length", "--planet", "venus", "--theta-step-deg", "0"], "theta_step_deg"),
    (["sweep-length", "--planet", "venus", "--theta-step-deg", "nan"], "theta_step_deg"),
    (["map", "contour", "--theta-step-deg", "0"], "theta_step_deg"),
    (["map", "propellant", "--theta-step-deg", "-0"], "theta_step_deg"),
]


@pytest.mark.parametrize("argv,name", WHY, ids=[" ".join(a[:1] + a[-2:]) for a, _ in WHY])
def test_costly_or_late_failing_values_are_refused_first(capsys, argv, name):
    """With the progress bar on (no --no-progress): the value is refused before it is drawn."""
    code, out, err = run(capsys, *argv, "--json")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and name in lines[0] and "Traceback" not in err, err[-300:]
    assert json.loads(out)["exit_status"] == 2


def test_a_threebody_orbit_count_beyond_the_product_guard_is_refused_in_the_analysis_too():
    from tether_capture.analysis.beyond import threebody_check
    from tether_capture.core import InputError
    with pytest.raises(InputError, match="orbits x orientations"):
        threebody_check("venus", 95.0, 0.16, orbits=500.0, orientations=300)


@pytest.mark.parametrize("given", [".", "dir/"])
def test_simulate_out_naming_a_directory_writes_inside_it(capsys, tmp_path, monkeypatch, given):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "dir").mkdir()
    code, out, err = run(capsys, "simulate", *VENUS, "--out", given, "--no-plot", "--samples", "11", "--json")
    assert code == 0, err
    obj = json.loads(out)
    where = tmp_path / given.rstrip("/")
    assert Path(obj["trajectory_file"]).resolve() == (where / "simulate_venus.csv").resolve()
    assert not (tmp_path / "dir.csv").exists()
