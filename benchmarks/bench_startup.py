"""Start-up of the command line: `tether-capture --help` and `tether-capture arrival`.

Each command is started as a fresh process (the console script's own Python), several times,
and the fastest wall time is kept (the noise on a shared machine is all on the slow side).
Side by side in the same run:
- the bare interpreter (`python -c pass`): the floor no command can beat;
- the reference: the same command after importing the physics core first (numpy, numba,
  scipy.integrate), which is what every command paid before the heavy imports moved into the
  commands that need them.
Also printed: the CPU time (user + system) of the fastest run, less sensitive to a busy machine
than the wall time, and the modules `python -X importtime` shows as the costliest.

Target: both commands under 0.3 s.

Run: .venv/bin/python benchmarks/bench_startup.py [--repeat N]
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine  # noqa: E402

TARGET_S = 0.3
COMMANDS = {"--help": ["--help"], "arrival": ["arrival"]}
ENTRY = "import sys; from tether_capture.cli import main; sys.exit(main(sys.argv[1:]))"
REFERENCE = "import sys; import tether_capture.core.flyby, tether_capture.core.sizing; from tether_capture.cli import main; sys.exit(main(sys.argv[1:]))"


def timed(argv, repeat):
    """(fastest wall s, CPU s of that run) over ``repeat`` fresh processes."""
    best = None
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        if best is None or wall < best[0]:
            best = (wall, cpu)
    return best


def costliest_imports(args, n=5):
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", ENTRY, *args], capture_output=True, text=True)
    rows = []
    for line in proc.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            _, cumulative, name = line.split("|")
            if name.startswith("   ") or not cumulative.strip().isdigit():
                continue   # imported by another module (counted in its cumulative time), or the header
            rows.append((int(cumulative), name.strip()))
    top = rows
    top.sort(reverse=True)
    return sum(c for c, _ in top) / 1e6, top[:n]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args()
    exe = Path(sys.executable).with_name("tether-capture")
    print(f"start-up, fastest of {a.repeat} fresh processes; {machine()}; load {os.getloadavg()[0]:.1f}")
    floor = timed([sys.executable, "-c", "pass"], a.repeat)
    print(f"  bare interpreter               {floor[0] * 1e3:7.1f} ms wall {floor[1] * 1e3:7.1f} ms CPU")
    ok = True
    for name, args in COMMANDS.items():
        script = timed([str(exe), *args] if exe.exists() else [sys.executable, "-c", ENTRY, *args], a.repeat)
        ref = timed([sys.executable, "-c", REFERENCE, *args], a.repeat)
        total, top = costliest_imports(args)
        ok &= script[0] < TARGET_S
        print(f"  tether-capture {name:15s} {script[0] * 1e3:7.1f} ms wall {script[1] * 1e3:7.1f} ms CPU   "
              f"reference (core loaded first) {ref[0] * 1e3:7.1f} ms wall {ref[1] * 1e3:7.1f} ms CPU   "
              f"ratio {ref[0] / script[0]:.1f}x   target < {TARGET_S * 1e3:.0f} ms: "
              f"{'met' if script[0] < TARGET_S else 'NOT met'}")
        print(f"      imports {total * 1e3:.1f} ms in all; costliest: "
              + ", ".join(f"{n} {c / 1e3:.1f} ms" for c, n in top))
    print("all start-up targets met" if ok else "start-up target NOT met (see above)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
