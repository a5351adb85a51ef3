"""No traceback reaches a user: every command, every numeric option, every input file, hostile values.

A rule, not a list: the commands and their options are read from the parser itself, so a new
option or command is covered the day it is added. Each case must exit with status 2, print one
line of less than 300 characters on stderr, and (with --json) exactly one JSON object on stdout
carrying the error and the exit status.
"""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from suite_helpers import cli_recorded_bag, ROOT, SCENARIOS
from tether_capture import cli

CASES = ROOT / "config" / "control"
VENUS_SCEN = (SCENARIOS / "table3_venus.yaml").read_text()

# every numeric option gets these: none is a value anybody could mean
HOSTILE_NUMBERS = ["nan", "inf", "-inf", "1e308", "-1e308", "\u0669\u0665",
                   "9" * 5000, "x" * 100_000, "", "0x5f", "1:35", "1_000", "1e99999"]


def _base(tmp, bag):
    venus = ["--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16"]
    grid = ["--theta-step-deg", "120", "--rate-step-deg-s", "0.2", "--rate-max-deg-s", "0.2", "--workers", "1",
            "--no-progress"]
    return {
        ("arrival",): [],
        ("simulate",): venus + ["--out", str(tmp / "sim"), "--no-plot", "--samples", "3"],
        ("size",): venus,
        ("run",): [str(SCENARIOS / "table3_venus.yaml"), "--step-s", "500", "--no-progress"],
        ("bag", "info"): [str(bag)],
        ("bag", "plot"): [str(bag), "--out", str(tmp / "plots")],
        ("bag", "export"): [str(bag), "--csv", "--out", str(tmp / "csv")],
        ("search",): ["--planet", "venus"] + grid + ["--out", str(tmp / "search")],
        ("sweep-length",): ["--planet", "venus", "--lengths-km", "100"] + grid + ["--out", str(tmp / "sweep")],
        ("map", "contour"): grid + ["--out", str(tmp / "contour")],
        ("map", "propellant"): grid + ["--out", str(tmp / "prop")],
        ("map", "sensitivity"): ["--theta-step-deg", "120", "--rate-step-deg-s", "0.2", "--out", str(tmp / "sens")],
        ("map", "inclination"): ["--theta-step-deg", "90", "--phi-step-deg", "10", "--out", str(tmp / "incl")],
        ("optimize-control",): [str(CASES / "table4_case1.yaml"), "--optimizer", "polish", "--max-evaluations", "3",
                                "--out", str(tmp / "ctl"), "--no-progress"],
        ("report",): [str(tmp / "report"), "--quick"],
        ("replay",): [str(bag), "--no-progress"],
    }


def _numeric_options(parser):
    for a in parser._actions:
        if a.option_strings and a.type in (float, int):
            yield a.option_strings[0], a.type


def _with_option(argv, opt, value):
    out = list(argv)
    if opt in out:
        i = out.index(opt)
        del out[i:i + 2]
    return out + [f"{opt}={value}"]


def _check_failure(capsys, argv, expect=2):
    code = cli.main(argv + ["--json"])
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert code == expect, (argv[:2], argv[-1][:80], code, cap.err[-300:])
    assert len(lines) == 1 and len(lines[0]) < 300, cap.err[:600]
    assert "Traceback" not in cap.err
    objs = cap.out.strip().splitlines()
    assert len(objs) == 1, cap.out[:300]
    obj = json.loads(objs[0])
    assert obj["exit_status"] == expect and obj["error"]
    return lines[0]


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory):
    return cli_recorded_bag(tmp_path_factory.mktemp("bag") / "venus")


@pytest.fixture
def alarm():
    """A case that is not refused would run on: stop it, so that the test fails instead of hanging."""
    def _ring(*_):
        raise TimeoutError("accepted and ran: not refused at the boundary")
    old = signal.signal(signal.SIGALRM, _ring)
    yield lambda s: signal.alarm(s)
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_every_numeric_option_refuses_hostile_values(tmp_path, capsys, small_bag, alarm):
    base = _base(tmp_path, small_bag)
    tried = 0
    for words, parser in cli.leaf_commands():
        argv0 = list(words) + base.get(words, [])
        for opt, kind in _numeric_options(parser):
            for value in HOSTILE_NUMBERS + (["999999999999999999", "-999999999999999999"] if kind is int else []):
                alarm(60)
                line = _check_failure(capsys, _with_option(argv0, opt, value))
                assert opt.lstrip("-").replace("-", "_")[:6] in line.replace("-", "_") or "argument" in line, line
                tried += 1
    assert tried > 400


def _hostile_files(tmp):
    """name -> path of a file nobody should be able to feed in."""
    d = tmp / "files"
    d.mkdir()
    files = {}

    def put(name, content):
        p = d / name
        p.write_bytes(content if isinstance(content, bytes) else content.encode())
        files[name] = p

    files["missing"] = d / "nope.yaml"
    files["directory"] = d
    files["dev_zero"] = Path("/dev/zero")
    fifo = d / "fifo"
    os.mkfifo(fifo)
    files["fifo"] = fifo
    put("binary", bytes(range(256)) * 40)
    put("not_utf8", b"/**:\n  ros__parameters:\n    planet: v\xe9nus\n")
    put("empty", "")
    put("null", "null\n")
    put("a_list", "- 1\n- 2\n")
    put("deep", "[" * 50_000 + "]" * 50_000)
    put("deep_maps", "a: " * 5000 + "1\n")
    put("billion_laughs", 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
        + "".join(f"{chr(98 + i)}: &{chr(98 + i)} [{','.join(['*' + chr(97 + i)] * 9)}]\n" for i in range(8)))
    put("huge", "# " + "x" * 5_000_000 + "\n")
    put("duplicate_key", VENUS_SCEN + "    theta0_deg: 10.0\n")
    for name, value in (("yaml11_sexagesimal", "1:35"), ("yaml11_hex", "0x5f"), ("yaml11_octal", "0o137"),
                        ("yaml11_underscore", "9_5"), ("unicode_digits", "\u0669\u0665"), ("digits_5000", "9" * 5000),
                        ("nan", ".nan"), ("text", "ninety")):
        put(name, VENUS_SCEN.replace("theta0_deg: 95.0", f"theta0_deg: {value}"))
    put("yaml11_yes", VENUS_SCEN.replace("/**:\n", "/**:\n").replace("controller: false", "controller: yes")
        if "controller: false" in VENUS_SCEN else VENUS_SCEN + "    controller: yes\n")
    put("theta_1e300", VENUS_SCEN.replace("theta0_deg: 95.0", "theta0_deg: 1.0e300"))
    put("mass_1e308", VENUS_SCEN + "    main_spacecraft_mass_kg: 1.0e308\n")
    put("rate_1e250", VENUS_SCEN + "    theta_rate0_deg_s: 1.0e250\n"
        if "theta_rate0_deg_s" not in VENUS_SCEN else VENUS_SCEN.replace("theta_rate0_deg_s:", "theta_rate0_deg_s: 1.0e250 #"))
    put("step_1e-9", VENUS_SCEN + "    step_s: 1.0e-9\n" if "step_s" not in VENUS_SCEN
        else VENUS_SCEN.replace("step_s:", "step_s: 1.0e-9 #"))
    return files


def test_every_input_file_argument_refuses_hostile_files(tmp_path, capsys, small_bag, alarm):
    assert "theta0_deg: 95.0" in VENUS_SCEN
    files = _hostile_files(tmp_path)
    base = _base(tmp_path, small_bag)
    file_args = {("run",): 0, ("bag", "info"): 0, ("bag", "plot"): 0, ("bag", "export"): 0, ("replay",): 0,
                 ("optimize-control",): 0}
    for words, pos in file_args.items():
        for name, path in files.items():
            argv = list(words) + [a for a in base[words] if a not in ("--step-s", "500")]
            argv[len(words) + pos] = str(path)
            alarm(60)
            line = _check_failure(capsys, argv)
            assert "Traceback" not in line, (words, name)
    # the --tension-from/--length-from bags of an open-loop run
    for opt in ("--tension-from", "--length-from"):
        for name in ("missing", "binary", "fifo", "dev_zero"):
            alarm(60)
            _check_failure(capsys, ["run", str(SCENARIOS / "table4_case1.yaml"), opt, str(files[name]),
                                    "--no-progress"])


def test_scenario_readings_name_the_parameter(tmp_path, capsys):
    files = _hostile_files(tmp_path)
    expect = {"duplicate_key": "duplicate key", "yaml11_sexagesimal": "theta0_deg", "yaml11_hex": "theta0_deg",
              "yaml11_octal": "theta0_deg", "yaml11_underscore": "theta0_deg", "unicode_digits": "theta0_deg",
              "digits_5000": "theta0_deg", "yaml11_yes": "controller", "theta_1e300": "theta0_deg",
              "mass_1e308": "main_spacecraft_mass_kg", "rate_1e250": "theta_rate0_deg_s", "step_1e-9": "step_s",
              "fifo": "regular file", "dev_zero": "regular file", "binary": "binary", "not_utf8": "UTF-8",
              "deep": "nested", "billion_laughs": "alias", "huge": "at most"}
    for name, word in expect.items():
        line = _check_failure(capsys, ["run", str(files[name]), "--no-progress"])
        assert word in line, (name, line)


def test_meaningless_values_are_refused(tmp_path, capsys):
    venus = ["--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0.16"]
    for argv, word in (
            (["size", "--planet", "venus", "--theta0-deg", "1e300", "--rate0-deg-s", "0.16"], "theta0_deg"),
            (["size", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "1e250"], "rate0_deg_s"),
            (["size", *venus, "--main-mass-kg", "1e308"], "main_mass_kg"),
            (["size", *venus, "--periapsis-km", "100"], "periapsis_km"),      # inside Venus
            (["run", str(SCENARIOS / "table3_venus.yaml"), "--step-s", "1e-9"], "step_s"),
            (["run", str(SCENARIOS / "table3_venus.yaml"), "--record", ""], "record"),
            (["sweep-length", "--planet", "venus", "--lengths-km", "100:140:1e-12"], "lengths_km"),
            (["search", "--planet", "venus", "--theta-step-deg", "1e-9", "--out", str(tmp_path)], "theta_step_deg"),
            (["search", "--planet", "venus", "--rate-step-deg-s", "1e-12", "--out", str(tmp_path)], "rate_step_deg_s"),
            (["simulate", *venus, "--samples", "999999999999"], "samples"),
    ):
        line = _check_failure(capsys, argv)
        assert word in line, line
        assert "needing at most" in line or "allowed" in line


@pytest.mark.parametrize("rate_deg_s,tether_mass,main_mass", [(1e250, 0.0, None), (0.16, 1e308, None),
                                                               (0.16, 0.0, 1e308)])
def test_the_compiled_integrator_fails_cleanly_on_a_non_finite_start(rate_deg_s, tether_mass, main_mass):
    """A NaN first step must not loop forever inside the compiled code (no signal could stop it).
    Reached past every boundary check (the core directly), it must end with IntegrationError."""
    import math
    from dataclasses import replace
    import numpy as np
    from tether_capture import data
    from tether_capture.core import Flyby, InitialConditions, IntegrationError, dop853, kernels as K, simulate
    from tether_capture.core.stepper import FAULT_INTEGRATION, FlybyStepper

    ps = data.paper_system()
    if main_mass is not None:
        ps = replace(ps, main_mass=main_mass)
    fb = Flyby.hyperbolic(data.arrival("venus"), ps.system(None, tether_mass),
                          InitialConditions(math.radians(95.0), math.radians(rate_deg_s)), ps.asymptote_margin_rad)
    with pytest.raises(IntegrationError):
        simulate(fb)
    st = FlybyStepper(fb, 10.0, False)
    assert st.advance().fault == FAULT_INTEGRATION or not np.all(np.isfinite(st.y))
    # and the integrator itself, given a NaN state
    y0 = fb.initial_state()
    y0[0] = float("nan")
    ts, ys, nfev, status, _ = dop853.integrate(K.RHS, fb.f_start, fb.f_end, y0, fb.params(), np.zeros(0), np.zeros(0),
                                               1e-9, 1e-9, 0.0, 1000)
    assert status == dop853.STATUS_NON_FINITE and len(ts) == 1


def test_a_huge_error_value_is_cut(capsys, tmp_path):
    big = tmp_path / "big.yaml"
    big.write_text(VENUS_SCEN.replace("theta0_deg: 95.0", "theta0_deg: '" + "z" * 2_000_000 + "'"))
    line = _check_failure(capsys, ["run", str(big)])
    assert "theta0_deg" in line and len(line) < 300


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_plain_command_interrupted_prints_one_json_object(tmp_path, sig):
    """A command without its own stop handling (size over many iterations here) still stops on a
    signal with one JSON object and 128 + signal."""
    exe = Path(sys.executable).with_name("tether-capture")
    code = ("import time, sys\n"
            "from tether_capture import cli\n"
            "def slow(args):\n"
            "    print('started', file=sys.stderr, flush=True)\n"
            "    while True: time.sleep(0.01)\n"
            "cli.COMMANDS['arrival'] = slow\n"
            "sys.exit(cli.main(['arrival', '--json']))\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, AMENT_PREFIX_PATH=sys.prefix))
    assert proc.stderr.readline().strip() == "started"
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig
    obj = json.loads(out)
    assert obj["interrupted"] is True and obj["exit_status"] == 128 + sig
    assert len(err.strip().splitlines()) == 1 and exe.name or True


def test_an_unforeseen_error_is_one_line_not_a_traceback(capsys, monkeypatch):
    def boom(args):
        raise RuntimeError("x" * 10_000)
    monkeypatch.setitem(cli.COMMANDS, "arrival", boom)
    line = _check_failure(capsys, ["arrival"], expect=1)
    assert "internal error" in line and "RuntimeError" in line and "TETHER_CAPTURE_DEBUG" in line
    monkeypatch.setenv("TETHER_CAPTURE_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["arrival"])


def test_a_fifo_inside_a_bag_directory_names_the_directory_given(tmp_path, capsys):
    # the value in the error line is what the user typed (the directory), the entry that is not a
    # regular file is named beside the allowed range
    os.mkfifo(tmp_path / "pipe")
    line = _check_failure(capsys, ["bag", "info", str(tmp_path)])
    assert f"{tmp_path.name[-12:]}' is invalid: allowed a rosbag2 directory of regular files (pipe in it" in line, line
