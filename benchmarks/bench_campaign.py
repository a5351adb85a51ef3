"""Campaign throughput: samples per minute through the node suite with 1 and 2 workers, and a Dask
LocalCluster giving the same per-sample table.

Side by side in one run, on the same campaign (config/campaigns/table4_case1.yaml's dispersions and
controllers, --samples N, default 8, at --step-s, default 1 s as the file flies it), each from a
fresh output directory, worker start-up included:
- 1 worker, 2 workers (local processes, each sample a suite under a namespace of its own);
- a Dask LocalCluster of 2 single-threaded worker processes, whose per-sample table is compared
  field by field with the 1-worker table (all but the wall time): the same draws, the same runs.
Samples per minute count both controllers' samples. On a shared machine the load average beside
the figures says how much of the machine the run had.
Run: .venv/bin/python benchmarks/bench_campaign.py [--samples 8] [--step-s 1.0] [--no-dask]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, ros_environment  # noqa: E402

ROOT = ros_environment(80)


def campaign(samples: int, step_s: float):
    import yaml
    from tether_capture.analysis import campaign as C

    path = ROOT / "config" / "campaigns" / "table4_case1.yaml"
    raw = yaml.safe_load(path.read_text())
    raw["base"] = dict(raw["base"], step_s=step_s)
    raw.update(samples=samples, bags=0, max_bags=0, chunk=1)
    return C.campaign_from_dict(raw, str(path), path.parent)


def timed(c, **kw):
    from tether_capture.analysis import campaign as C
    t0 = time.perf_counter()
    res = C.run(c, tempfile.mkdtemp(prefix="bench_campaign_"), **kw)
    return time.perf_counter() - t0, res


def same_tables(a, b) -> list:
    import numpy as np
    from tether_capture.analysis.campaign import FIELDS
    bad = []
    for name in a.tables:
        for k in FIELDS:
            if k != "wall_s" and not np.array_equal(a.tables[name][k], b.tables[name][k], equal_nan=True):
                bad.append(f"{name}.{k}")
    return bad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--step-s", type=float, default=1.0)
    ap.add_argument("--no-dask", action="store_true")
    a = ap.parse_args()
    c = campaign(a.samples, a.step_s)
    runs = a.samples * len(c.controllers)
    print(f"machine: {machine()}; load average {os.getloadavg()[0]:.2f} at the start")
    print(f"campaign: {a.samples} samples x {len(c.controllers)} controllers "
          f"({', '.join(x.name for x in c.controllers)}), step_s {a.step_s:g} s")
    w1, r1 = timed(c, workers=1)
    print(f"1 worker : {w1:7.1f} s, {60 * runs / w1:6.2f} samples/min (load {os.getloadavg()[0]:.2f})")
    w2, r2 = timed(c, workers=2)
    print(f"2 workers: {w2:7.1f} s, {60 * runs / w2:6.2f} samples/min (load {os.getloadavg()[0]:.2f}); "
          f"speed-up {w1 / w2:.2f}; table {'equal' if not same_tables(r1, r2) else same_tables(r1, r2)}")
    if not a.no_dask:
        from distributed import Client, LocalCluster
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
            wd, rd = timed(c, scheduler=client)
        bad = same_tables(r1, rd)
        print(f"Dask LocalCluster (2 processes): {wd:7.1f} s, {60 * runs / wd:6.2f} samples/min; per-sample table "
              + ("equal to the 1-worker one (every field but the wall time)" if not bad else f"DIFFERS in {bad}"))
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
