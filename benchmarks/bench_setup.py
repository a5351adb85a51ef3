"""First contact: a fresh clone's `make demo` to its summary, and the compile time of each path.

1. A fresh clone of this checkout's HEAD in a temporary directory, with an empty numba cache of
   its own (XDG_CACHE_HOME; pip keeps its own download cache, PIP_CACHE_DIR, as a newcomer's
   second install would), runs `make demo`. Each line make and the demo print is timed as it
   arrives, and the processes are watched (every 0.2 s) for the message build, so the time to
   the demo's summary splits into:
     install   the venv and the packages (make's recipe lines up to the `touch` of the stamp,
               less the message build), and of it the part before the message build starts
               (the core's four packages, then what the message build needs);
     messages  the message package's build and install (pip on msg_defs), beside which the rest
               of requirements.txt, `pip install -e .` and the venv's byte-compile run;
     compile   the demo's paths (tether_capture/warmup.py --demo), run beside the install: the part of it
               that the install did not hide is what it adds to the total;
     run       `tether-capture run` to its summary (nodes' start, the flyby, the summary).
   Wall and CPU (user + system of every process make started) are printed, with the load.
2. After it, the edits a developer makes, each followed by `make demo` in the same clone (wall
   to the summary): a comment-only change to every core module, then a one-line change to
   core/kernels.py (a constant in an equation).
3. Each path of tether_capture/warmup.py (PATHS) compiled on its own: a fresh process with an empty cache
   (`python -m tether_capture.warmup --only NAME`), wall and CPU, beside the same process
   with nothing to build (`--only` a path already cached: the import and the calls).

`--busy` keeps both cores busy with two spinning processes for the whole run (the loaded
figure of the targets). `--paths-only` skips 1 and 2 (uses this checkout's venv).
Targets (idle 2 cores): fresh `make demo` summary within 120 s; after the kernels.py change
within 60 s; after the comment-only change within 15 s; within 300 s with both cores busy.
On a machine whose scipy flyby in bench_core.py is slower than about 8 ms, scale the limits
by that ratio.

Run: .venv/bin/python benchmarks/bench_setup.py [--busy] [--paths-only | --no-paths] [--keep]
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _common import machine  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
SUMMARY = re.compile(r"\.yaml: \d+ steps in ")
TARGETS = {"fresh": 120.0, "kernels edit": 60.0, "comment edit": 15.0}


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


class _Watch(threading.Thread):
    """First and last time a pip process working in ``cwd`` with ``needle`` in its command line
    was seen."""

    def __init__(self, needle: str, cwd: Path):
        super().__init__(daemon=True)
        self.needle = needle.encode()
        self.cwd = str(cwd)
        self.first = self.last = None
        self.stop = False

    def run(self):
        while not self.stop:
            now = time.perf_counter()
            for d in os.listdir("/proc"):
                if not d.isdigit():
                    continue
                try:
                    with open(f"/proc/{d}/cmdline", "rb") as fh:
                        cmd = fh.read()
                except OSError:
                    continue
                try:
                    here = os.readlink(f"/proc/{d}/cwd")
                except OSError:
                    continue
                if self.needle in cmd and b"pip" in cmd and here == self.cwd:
                    self.first = self.first or now
                    self.last = now
                    break
            time.sleep(0.2)


def make_demo(clone: Path, env: dict, watch_messages: bool = False) -> dict:
    """`make demo` in ``clone``: wall to the summary and to the end, CPU of all it ran, and the
    time each recipe line (and the warm-up's report) appeared."""
    watch = _Watch("msg_defs/tether_capture_msgs", clone) if watch_messages else None
    rest = _Watch("-r\0requirements.txt", clone) if watch_messages else None
    for w in (watch, rest):
        if w:
            w.start()
    marks = []
    cpu0 = _cpu_children()
    t0 = time.perf_counter()
    proc = subprocess.Popen(["make", "demo"], cwd=clone, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, bufsize=1)
    summary = None
    for line in proc.stdout:
        t = time.perf_counter() - t0
        if "WARNING: Location" in line:
            continue   # pip's complaint about a missing extra index, on every package
        marks.append((t, line.rstrip()))
        if summary is None and SUMMARY.search(line):
            summary = t
    rc = proc.wait()
    end = time.perf_counter() - t0
    cpu = _cpu_children() - cpu0
    for w in (watch, rest):
        if w:
            w.stop = True
            w.join()
    if rc != 0:
        print("\n".join(f"{t:7.1f}  {m}" for t, m in marks[-30:]))
        raise SystemExit(f"make demo failed ({rc})")
    res = {"summary": summary, "end": end, "cpu": cpu, "marks": marks}
    if watch and watch.first is not None:
        res["messages"] = (watch.first - t0, watch.last - t0)
    if rest and rest.first is not None:
        res["rest"] = (rest.first - t0, rest.last - t0)
    return res


def _mark(res, pattern):
    for t, line in res["marks"]:
        if re.search(pattern, line):
            return t
    return None


def fresh(keep: bool) -> Path:
    work = Path(tempfile.mkdtemp(prefix="bench_setup_"))
    clone = work / "clone"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
    env = dict(os.environ, XDG_CACHE_HOME=str(work / "cache"),
               PIP_CACHE_DIR=os.environ.get("PIP_CACHE_DIR", str(Path.home() / ".cache" / "pip")),
               ROS_LOG_DIR=str(work / "roslog"))
    for k in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES", "VIRTUAL_ENV", "PYTHONPATH"):
        env.pop(k, None)
    print(f"fresh clone of {subprocess.run(['git', 'rev-parse', '--short', 'HEAD'], cwd=ROOT, capture_output=True, text=True).stdout.strip()} "
          f"in {clone}; {_load()}")
    res = make_demo(clone, env, watch_messages=True)
    combined = _mark(res, r"warmup --demo & warm=")
    touched = _mark(res, r"^touch ")
    warm_line = next(((t, m) for t, m in res["marks"] if "compiled code ready" in m), None)
    run_line = _mark(res, r"tether-capture run ")
    msg = res.get("messages")
    msg_s = (msg[1] - msg[0]) if msg else 0.0   # not seen: counted in the install
    compile_s = float(re.search(r"\(([\d.]+) s\)", warm_line[1]).group(1)) if warm_line else float("nan")
    print(f"  make demo to its summary: {res['summary']:.1f} s wall, {res['cpu']:.1f} s CPU "
          f"(all processes; to the end {res['end']:.1f} s); target {TARGETS['fresh']:.0f} s idle, 300 s busy")
    print(f"    install   {touched - msg_s:6.1f} s (venv, pip; the core's four packages first: {combined:.1f} s; "
          f"the message build started at {msg[0] if msg else float('nan'):.1f} s; all installed at {touched:.1f} s)")
    rest = res.get("rest")
    print(f"    messages  {msg_s:6.1f} s (pip on msg_defs, seen {msg[0]:.1f}-{msg[1]:.1f} s"
          + (f"; beside it the rest of requirements.txt {rest[0]:.1f}-{rest[1]:.1f} s" if rest else "") + ")"
          if msg else "    messages  (not seen)")
    print(f"    compile   {compile_s:6.1f} s (the demo's paths, beside the install from {combined:.1f} s; "
          f"{max(0.0, combined + compile_s - touched):.1f} s of it after the install)")
    print(f"    warm-up   {run_line - touched:6.1f} s (make demo's own `warmup --demo`: loads the cache)")
    print(f"    run       {res['summary'] - run_line:6.1f} s (`tether-capture run` to its summary)")
    for t, m in res["marks"]:
        if re.match(r"\s+[\w-]+: [\d.]+ s \(", m):
            print(f"      {m.strip()} (done at {t:.1f} s)")

    kernels = clone / "tether_capture" / "core" / "kernels.py"
    core = sorted((clone / "tether_capture" / "core").glob("*.py"))
    saved = {f: f.read_text() for f in core}
    for f in core:
        f.write_text("# a comment added at the top of every core module\n" + saved[f])
    res = make_demo(clone, env)
    print(f"  after a comment-only change to every core module: {res['summary']:.1f} s wall to the summary, "
          f"{res['cpu']:.1f} s CPU; target {TARGETS['comment edit']:.0f} s idle; {_load()}")
    for f in core:
        f.write_text(saved[f])
    text = saved[kernels]
    old = "return slr / (1.0 + ecc * math.cos(f))"
    assert old in text
    kernels.write_text(text.replace(old, "return slr / (1.0 + ecc * math.cos(f + 0.0))"))
    res = make_demo(clone, env)
    print(f"  after a one-line change to core/kernels.py: {res['summary']:.1f} s wall to the summary, "
          f"{res['cpu']:.1f} s CPU; target {TARGETS['kernels edit']:.0f} s idle; {_load()}")
    for t, m in res["marks"]:
        if re.match(r"\s+[\w-]+: [\d.]+ s \(", m):
            print(f"      {m.strip()}")
    kernels.write_text(text)
    if not keep:
        shutil.rmtree(work, ignore_errors=True)
    return clone / ".venv" / "bin" / "python"


def paths(python: Path) -> None:
    from tether_capture import warmup

    print(f"each compiled path on its own (a fresh process, an empty cache; {python}); {_load()}")
    print(f"  {'path':24s} {'wall s':>8s} {'CPU s':>8s}   nothing to build: {'wall s':>6s} {'CPU s':>6s}")
    total = 0.0
    for name in warmup.PATHS:
        cache = tempfile.mkdtemp(prefix="bench_setup_cache_")
        env = dict(os.environ, XDG_CACHE_HOME=cache)
        for k in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES"):
            env.pop(k, None)
        runs = []
        for _ in range(2):   # compile, then load
            cpu0 = _cpu_children()
            t0 = time.perf_counter()
            subprocess.run([str(python), "-m", "tether_capture.warmup", "--only", name], env=env, check=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
            runs.append((time.perf_counter() - t0, _cpu_children() - cpu0))
        shutil.rmtree(cache, ignore_errors=True)
        total += runs[0][1] - runs[1][1]
        print(f"  {name:24s} {runs[0][0]:8.1f} {runs[0][1]:8.1f}   {'':17s} {runs[1][0]:6.1f} {runs[1][1]:6.1f}")
    print(f"  compile CPU of the paths on their own, summed: {total:.0f} s (shared functions counted in each); {_load()}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--busy", action="store_true", help="two spinning processes keep both cores busy throughout")
    ap.add_argument("--paths-only", action="store_true", help="only the compile time of each path (this checkout's venv)")
    ap.add_argument("--no-paths", action="store_true", help="skip the compile time of each path")
    ap.add_argument("--keep", action="store_true", help="keep the fresh clone and its cache")
    args = ap.parse_args()
    print(f"machine: {machine()}; {_load()} before the run (other jobs share the cores: wall times scale with it)")
    spinners = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2 if args.busy else 0)]
    try:
        python = Path(sys.executable) if args.paths_only else fresh(args.keep)
        if not args.no_paths:
            paths(python if args.paths_only or args.keep else Path(sys.executable))
    finally:
        for p in spinners:
            p.kill()
            p.wait()
    print(f"done; {_load()}")


if __name__ == "__main__":
    main()
