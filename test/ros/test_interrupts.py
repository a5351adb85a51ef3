"""Every long command stops on SIGINT/SIGTERM with 128 + signal and exactly one JSON object.

Only what was printed and left behind is asserted, never how fast: benchmarks/signal_latency.py
measures the time from the signal to the exit.
"""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from suite_helpers import ROOT, SCENARIOS

EXE = Path(sys.executable).with_name("tether-capture")


def long_commands(tmp):
    """name -> argv of a command that runs for minutes if left alone."""
    return {
        "run": ["run", str(SCENARIOS / "table3_venus.yaml"), "--step-s", "0.2", "--record", str(tmp / "bag")],
        "search": ["search", "--planet", "venus", "--workers", "2", "--out", str(tmp / "search")],
        "sweep-length": ["sweep-length", "--planet", "venus", "--workers", "2", "--out", str(tmp / "sweep")],
        "map-contour": ["map", "contour", "--workers", "2", "--out", str(tmp / "contour")],
        "optimize-control": ["optimize-control", str(ROOT / "config" / "control" / "table4_case1.yaml"),
                             "--max-evaluations", "1000000", "--out", str(tmp / "ctl")],
    }


def start_and_signal(argv, sig, env=None, ready=None):
    """Start ``argv`` (with its progress bar), signal it once it has shown progress (and ``ready()``
    holds, e.g. its bag exists); (proc, out, err)."""
    import time
    proc = subprocess.Popen([str(EXE), *argv, "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(env or os.environ, AMENT_PREFIX_PATH=sys.prefix), text=True, bufsize=1)
    first = proc.stderr.read(1)          # the progress bar's first character: the work has begun
    assert first, "the command printed nothing and ended"
    t_end = time.monotonic() + 300       # a safety net only
    while ready is not None and not ready() and proc.poll() is None and time.monotonic() < t_end:
        time.sleep(0.01)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=300)
    return proc, out, first + err


# SIGINT takes the same path as SIGTERM (one handler): shown on run and search
CASES = [(n, signal.SIGTERM) for n in long_commands(Path("/x"))] + [("run", signal.SIGINT), ("search", signal.SIGINT)]


@pytest.mark.parametrize("name,sig", CASES, ids=[f"{n}-{signal.Signals(s).name}" for n, s in CASES])
def test_long_commands_stop_on_a_signal_with_one_json_object(tmp_path, name, sig):
    argv = long_commands(tmp_path)[name]
    proc, out, err = start_and_signal(argv, sig, ready=(lambda: (tmp_path / "bag").exists()) if name == "run" else None)
    assert proc.returncode == 128 + sig, err[-500:]
    objs = [line for line in out.splitlines() if line.strip()]
    assert len(objs) == 1, out[:500]
    obj = json.loads(objs[0])
    assert obj["interrupted"] is True
    assert obj["exit_status"] == 128 + sig and obj["error"], obj     # the keys of every interrupted command
    if name == "run":        # with its summary so far
        assert "stopped by signal" in obj["error"] and "steps" in obj
    assert "Traceback" not in err
    # no worker is left behind (they were forked with the out directory on their command line)
    left = []
    for d in Path("/proc").iterdir():
        try:
            if d.name.isdigit() and str(tmp_path) in (d / "cmdline").read_bytes().decode(errors="replace"):
                left.append(d.name)
        except OSError:
            pass
    assert not left, left
    if name == "run":
        from tether_capture import bag as bagmod
        contents = bagmod.read_bag(tmp_path / "bag")        # the bag is closed and readable
        n = len(contents.states)     # 0 if the signal came before the first state was published
        assert [m.step for m in contents.states] == list(range(n))
        assert n == (obj["steps"] + 1 if n else 0)
