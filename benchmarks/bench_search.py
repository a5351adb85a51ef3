"""The full seven-planet Table 3 grid (theta0 every 5 deg, rate 0..0.40 deg/s every 0.01).

Side by side in one run: the search as it runs by default (the compiled rows in threads of this
process), the same grid in worker processes (how it ran before), both warm (the compiled code
loaded), and the command a person types (`tether-capture search --planet all`, a fresh process:
import, cache load, grid, summary) end to end; then the scipy reference path on a subset of the
grid (per-point time and the ratio). Wall time depends on what else runs on the machine; the CPU
time does not (much), so each run also prints its CPU time and the wall time that CPU time
means on idle cores, and the 3-s target is checked against both.
Run: .venv/bin/python benchmarks/bench_search.py [--no-processes] [--no-cli]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _common import machine  # noqa: E402

TARGET_S = 3.0


def _cpu():
    """(this process with all its threads, its finished children): user + system CPU seconds."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def _threads_run(S, grid, cores):
    """The default search (threads), with each chunk's CPU time taken in the thread that ran it."""
    lock = threading.Lock()
    chunk_cpu = []
    real = S.evaluate_chunk

    def timed(spec, stop=None):
        t = time.thread_time()
        r = real(spec, stop=stop)
        with lock:
            chunk_cpu.append((spec["key"], time.thread_time() - t))
        return r

    S.evaluate_chunk = timed
    try:
        cpu = _cpu()
        t0 = time.perf_counter()
        tables = S.run_search(grid, tempfile.mkdtemp(prefix="bench_search_"), workers=cores)
        wall = time.perf_counter() - t0
        total = _cpu()[0] - cpu[0]
    finally:
        S.evaluate_chunk = real
    rows_cpu = sum(c for _, c in chunk_cpu)
    return tables, wall, total, rows_cpu, chunk_cpu


def _rss_mb(key="VmRSS"):
    """This process's resident memory now (VmRSS) or at its peak so far (VmHWM), MB."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024
    return float("nan")


def _estimate(rows_cpu, main_cpu, longest, cores):
    """Wall time on ``cores`` idle cores: the rows shared among them (never less than the longest
    row), plus what the main thread does meanwhile shared too."""
    return max((rows_cpu + main_cpu) / cores, longest)


# the command with the search forced into worker processes (how it ran before: each worker loads the compiled code)
_PROCESSES = ("import sys; from tether_capture import cli; from tether_capture.analysis import search as S; "
              "run = S.run_search; S.run_search = lambda *a, **k: run(*a, **dict(k, threads=False)); "
              "sys.exit(cli.main(sys.argv[1:]))")


def _command(processes):
    """`tether-capture search --planet all` in a fresh process: (its JSON, wall s, CPU s with its
    children, the load at the start)."""
    exe = Path(sys.executable).with_name("tether-capture")
    with tempfile.TemporaryDirectory(prefix="bench_search_cli_") as tmp:
        argv = ["search", "--planet", "all", "--out", tmp, "--no-progress", "--json"]
        cmd = [sys.executable, "-c", _PROCESSES, *argv] if processes else [str(exe), *argv]
        load = os.getloadavg()[0]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return json.loads(out), wall, cpu, load


def _verdict(seconds):
    return "met" if seconds <= TARGET_S else "not met"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-processes", action="store_true", help="skip the worker-process run")
    ap.add_argument("--no-cli", action="store_true", help="skip the end-to-end command")
    args = ap.parse_args()
    from tether_capture.analysis import search as S

    cores = os.cpu_count() or 1
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {cores} cores")
    grid = S.make_grid("all")
    # load the compiled code in this process (forked workers inherit it; the threads share it)
    S.evaluate_chunk(next(grid.chunks()))

    rss_before = _rss_mb()
    t_load = load = os.getloadavg()[0]
    tables, wall, cpu_all, rows_cpu, chunk_cpu = _threads_run(S, grid, cores)
    main_cpu = cpu_all - rows_cpu
    longest = max(c for _, c in chunk_cpu)
    est = _estimate(rows_cpu, main_cpu, longest, cores)
    peak_threads = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    rows = S.summary(grid, tables)
    print(f"threads ({cores}, the default): {grid.points} sizings, 7 planets, in {wall:.2f} s wall "
          f"({grid.points / wall:.0f} points/s) at load {load:.1f}-{os.getloadavg()[0]:.1f}; "
          f"peak RSS {peak_threads:.0f} MB (the only process; {rss_before:.0f} MB before the search: "
          f"the imports and the compiled code)")
    print(f"  CPU time {cpu_all:.2f} s: rows {rows_cpu:.2f} s ({rows_cpu / grid.points * 1e3:.3f} ms a sizing, "
          f"longest row {longest * 1e3:.0f} ms), the rest (chunk files, scheduling) {main_cpu:.2f} s; "
          f"on {cores} idle cores about {est:.2f} s wall")
    print(S.table_text(rows))

    if not args.no_processes:
        load = os.getloadavg()[0]
        cpu = _cpu()
        t0 = time.perf_counter()
        ptables = S.run_search(grid, tempfile.mkdtemp(prefix="bench_search_"), workers=cores, threads=False)
        pwall = time.perf_counter() - t0
        p_main, p_workers = (b - a for a, b in zip(cpu, _cpu()))
        same = all((ptables[p][k] == tables[p][k]).all() for p in grid.planets for k in S.FIELDS)
        peak_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        p_est = (p_workers + p_main) / cores
        print(f"processes ({cores} forked from this warm process, the path before): {pwall:.2f} s wall at load "
              f"{load:.1f}-{os.getloadavg()[0]:.1f}; CPU workers {p_workers:.2f} s "
              f"({p_workers / grid.points * 1e3:.3f} ms a sizing), main {p_main:.2f} s: on {cores} idle cores "
              f"about {p_est:.2f} s; largest worker {peak_children:.0f} MB RSS; the same bits as the threads: {same}")
        print(f"  threads against processes: wall {pwall / wall:.2f}x, CPU {(p_workers + p_main) / cpu_all:.2f}x")

    if not args.no_cli:
        for how, forced in (("threads", False), ("processes", True)):
            res, cwall, ccpu, load = _command(forced)
            same_opt = [r["tether_mass_kg"] for r in res["results"]] == [r["tether_mass_kg"] for r in rows]
            print(f"`tether-capture search --planet all` end to end in a fresh process, {how}: {cwall:.2f} s wall "
                  f"at load {load:.1f}-{os.getloadavg()[0]:.1f} ({res['wall_s']:.2f} s of it the search, as the "
                  f"command reports); CPU {ccpu:.2f} s with its workers; the same optima: {same_opt}")

    print(f"target: the grid in at most {TARGET_S:.0f} s wall on {cores} cores: {wall:.2f} s at load "
          f"{t_load:.1f}: {_verdict(wall)}; the CPU estimate on idle cores {est:.2f} s: {_verdict(est)}")

    # the reference path on a subset: one rate row of Venus (72 points), compiled against scipy
    spec = next(iter(S.make_grid("venus", rate_min_deg_s=0.16, rate_max_deg_s=0.16).chunks()))
    t0 = time.perf_counter()
    a = S.evaluate_chunk(spec)
    t_c = (time.perf_counter() - t0) / len(spec["thetas_deg"])
    spec_s = dict(spec, integrator="scipy")
    t0 = time.perf_counter()
    b = S.evaluate_chunk(spec_s)
    t_s = (time.perf_counter() - t0) / len(spec["thetas_deg"])
    same = max(abs(x - y) / y for x, y in zip(a["arrays"]["tether_mass_kg"], b["arrays"]["tether_mass_kg"]))
    print(f"subset (Venus, rate 0.16, 72 points, one process): compiled {t_c * 1e3:.2f} ms/point, "
          f"scipy {t_s * 1e3:.1f} ms/point, ratio {t_s / t_c:.0f}x; largest mass difference {same:.1e}")


if __name__ == "__main__":
    main()
