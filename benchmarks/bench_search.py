"""The full seven-planet Table 3 grid (theta0 every 5 deg, rate 0..0.40 deg/s every 0.01).

Side by side: the compiled path on all cores (wall time, peak memory) and the scipy
reference path on a subset of the grid (per-point time and the ratio).
Run: .venv/bin/python benchmarks/bench_search.py
"""
from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from _common import machine  # noqa: E402


def _cpu():
    """(this process, its finished children): user + system CPU seconds."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime


def main():
    from tether_capture.analysis import search as S

    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    grid = S.make_grid("all")
    # load compiled code in this process (the workers load it from the cache)
    S.evaluate_chunk(next(grid.chunks()))
    cpu = _cpu()
    t0 = time.perf_counter()
    tables = S.run_search(grid, tempfile.mkdtemp(prefix="bench_search_"))
    wall = time.perf_counter() - t0
    cpu_main, cpu_workers = (b - a for a, b in zip(cpu, _cpu()))
    rows = S.summary(grid, tables)
    peak_self = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    peak_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    workers = os.cpu_count() or 1
    print(f"full grid: {grid.points} sizings, 7 planets, in {wall:.1f} s wall "
          f"({grid.points / wall:.0f} points/s) at load {os.getloadavg()[0]:.1f}; peak RSS: main {peak_self:.0f} MB, "
          f"largest worker {peak_children:.0f} MB")
    # the wall time depends on what else runs; the CPU time does not (much): on idle cores the grid
    # takes about the workers' CPU time shared among them, plus what the main process does meanwhile
    print(f"  CPU time: workers {cpu_workers:.2f} s ({cpu_workers / grid.points * 1e3:.3f} ms a sizing), "
          f"main {cpu_main:.2f} s: on {workers} idle cores about {cpu_workers / workers:.1f} s wall")
    print(S.table_text(rows))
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
