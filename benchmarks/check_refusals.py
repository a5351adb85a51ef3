"""How each hostile or careless command is answered: exit status, stderr, stdout, time taken.

Every case below is a command a user could type that the command line must refuse (exit 2, one
line naming the parameter and its range, no traceback) or judge (exit 1, one line naming the
physics), and answer at once: the check comes before any import of the compiled core, any
integration, progress bar, directory or file. Each runs as its own process twice, plain and
with ``--json`` (then stdout must be one JSON object); the script prints the wall time and the
process's CPU time (the CPU time is what the machine's load does not inflate), and exits 1 if a
case is answered otherwise than it should be.
Run: .venv/bin/python benchmarks/check_refusals.py
"""
from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
ONE_LINE_LIMIT_S = 2.0     # the CPU time a refusal may take (its wall time scales with the load)


def dispersion_files(tmp: Path) -> dict:
    base = "base:\n  planet: venus\n  theta0_deg: 240.0\n  theta_rate0_deg_s: 0.2\n"
    files = {
        "base_theta0_1e300": "base:\n  planet: venus\n  theta0_deg: 1.0e300\n"
                             "dispersions:\n  theta0_deg: {dist: normal, sigma: 1.0}\n",
        "scale_study_product": base + "dispersions:\n  theta0_deg: {dist: normal, sigma: 1.0}\n"
                               "samples: 100\nscale_study:\n  factors: [" + ", ".join(
                                   f"{0.001 * i:.3f}" for i in range(3000)) + "]\n  samples: 2000\n",
        "periapsis_into_venus": base + "dispersions:\n  periapsis_km: {dist: uniform, range: [100, 3000]}\n"
                                "samples: 100000000\n",
    }
    paths = {}
    for name, text in files.items():
        paths[name] = tmp / f"{name}.yaml"
        paths[name].write_text(text)
    return paths


def cases(files: dict) -> list:
    """(what, argv, expected exit status, a word the one line must hold)."""
    return [
        ("threebody --orientations 999999999", ["threebody", "--planet", "venus", "--orientations", "999999999"],
         2, "orientations"),
        ("elastic --segments 2000", ["elastic", "--segments", "2000"], 2, "segments"),
        ("elastic --segments 100000000", ["elastic", "--segments", "100000000"], 2, "segments"),
        ("elastic --young-gpa 1e6", ["elastic", "--young-gpa", "1e6"], 2, "young"),
        ("elastic --young-gpa 1e300", ["elastic", "--young-gpa", "1e300"], 2, "1e+300"),
        ("elastic --tether-mass-kg 1e300", ["elastic", "--tether-mass-kg", "1e300"], 2, "tether_mass"),
        ("montecarlo: scale_study of 3,000 factors x 2,000", ["montecarlo", str(files["scale_study_product"])],
         2, "scale_study"),
        ("montecarlo: base theta0_deg 1e300", ["montecarlo", str(files["base_theta0_1e300"])], 2, "theta0_deg"),
        ("montecarlo: 1e8 samples", ["montecarlo", str(files["periapsis_into_venus"])], 2, "samples"),
        ("sweep-length --theta-step-deg 0", ["sweep-length", "--planet", "venus", "--theta-step-deg", "0"],
         2, "theta_step"),
        ("sweep-length --theta-step-deg nan", ["sweep-length", "--planet", "venus", "--theta-step-deg", "nan"],
         2, "theta_step"),
        ("map contour --theta-step-deg 0", ["map", "contour", "--planet", "venus", "--theta-step-deg", "0"],
         2, "theta_step"),
        ("map propellant --theta-step-deg -0", ["map", "propellant", "--planet", "venus", "--theta-step-deg", "-0"],
         2, "theta_step"),
        ("size --periapsis-km 1e10", ["size", "--planet", "venus", "--theta0-deg", "240", "--rate0-deg-s", "0.2", "--periapsis-km", "1e10"],
         2, "periapsis"),
        ("size --v-inf-km-s 1e-6", ["size", "--planet", "venus", "--theta0-deg", "240", "--rate0-deg-s", "0.2", "--v-inf-km-s", "1e-6"],
         2, "v_inf"),
        ("simulate --length-km 6000 (longer than the periapsis allows)",
         ["simulate", "--planet", "venus", "--theta0-deg", "95", "--rate0-deg-s", "0", "--length-km", "6000",
          "--line-density-kg-km", "0.371"], 2, "length"),
    ]


def run(argv: list, cwd: Path) -> tuple:
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "tether_capture.cli", *argv], cwd=cwd, capture_output=True,
                       text=True, timeout=600, env=dict(os.environ, PYTHONUNBUFFERED="1"))
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return p, wall, cpu


def main() -> int:
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} at the start")
    bad = 0
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for what, argv, status, word in cases(dispersion_files(tmp)):
            for as_json in (False, True):
                p, wall, cpu = run(argv + (["--json"] if as_json else []), tmp)
                lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
                problems = []
                if p.returncode != status:
                    problems.append(f"exit {p.returncode}")
                if "Traceback" in p.stderr:
                    problems.append("traceback")
                if as_json:
                    try:
                        obj = json.loads(p.stdout)
                        if word.lower() not in json.dumps(obj).lower():
                            problems.append(f"the JSON does not name {word}")
                    except ValueError:
                        problems.append("stdout is not one JSON object")
                else:
                    if len(lines) != 1 or word.lower() not in lines[0].lower():
                        problems.append(f"{len(lines)} lines on stderr")
                if cpu > ONE_LINE_LIMIT_S:
                    problems.append(f"{cpu:.2f} s CPU > {ONE_LINE_LIMIT_S} s")
                bad += bool(problems)
                shown = (lines[-1] if lines else p.stdout.strip())[:110]
                print(f"{'FAIL' if problems else 'ok  '} {what}{' --json' if as_json else ''}: exit {p.returncode}, "
                      f"{wall:.2f} s wall, {cpu:.2f} s CPU{'; ' + ', '.join(problems) if problems else ''}\n"
                      f"       {shown}")
    print(f"load average {os.getloadavg()[0]:.1f} at the end; {bad} answered otherwise than they should be")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
