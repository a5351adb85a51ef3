"""A campaign's samples in the Monte Carlo's resumable chunks (analysis.search.run_chunks): one
chunk is samples [start, stop) of one controller, run in a worker process (or on a Dask worker),
each sample a node suite under a namespace of its own, so that the suites of several workers on
one ROS domain never hear each other.
"""
from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..montecarlo.chunks import check_workers
from .plan import Campaign
from .sample import FIELDS, run_sample


def evaluate_chunk(spec: dict) -> dict:
    """Samples [start, stop) of one controller. Runs in a worker process."""
    c = spec["campaign"]
    ctl = next(x for x in c.controllers if x.name == spec["controller"])
    rows = [run_sample(c, i, ctl) for i in range(spec["start"], spec["stop"])]
    return {"key": spec["key"], "arrays": {k: np.array([r[k] for r in rows], float) for k in FIELDS}}


def chunk_specs(c: Campaign) -> list:
    from ..search import _manifest_hash

    what = _manifest_hash(c.manifest())
    n, chunk = c.study.samples, c.study.chunk
    specs = []
    # sample-major: both controllers' chunk of the same samples are next to each other, so that a
    # stopped campaign has paired samples to show
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        for ctl in c.controllers:
            specs.append({"key": f"{ctl.name}_{start:08d}_{stop:08d}", "controller": ctl.name, "campaign": c,
                          "start": start, "stop": stop, "size": stop - start,
                          "ident": {"campaign": what, "controller": ctl.name, "start": start, "stop": stop}})
    return specs


@dataclass
class Result:
    campaign: Campaign
    tables: dict                 # controller name -> FIELDS -> array over the samples
    wall_s: float = 0.0


def run(c: Campaign, out_dir, *, scheduler=None, workers=None, progress=None, interrupt=None,
        fresh: bool = False) -> Result:
    """Every chunk not yet on disk, locally (processes) or on Dask; then a table per controller."""
    from .. import search as S

    t0 = time.perf_counter()
    check_workers(workers)
    chunk_dir = S._prepare_out(Path(out_dir), c, fresh)
    specs = chunk_specs(c)
    # spawned workers: a process forked after this one started ROS inherits its logging's state
    # without the thread behind it, and hangs in its first rclpy.init
    res = S.run_chunks(specs, chunk_dir, evaluate_chunk, FIELDS, nan_ok=True, scheduler=scheduler,
                       workers=workers or 1, progress=progress, interrupt=interrupt,
                       mp_context=multiprocessing.get_context("spawn"))
    tables = {}
    for ctl in c.controllers:
        parts = [res[s["key"]] for s in specs if s["controller"] == ctl.name]
        tables[ctl.name] = {k: np.concatenate([p[k] for p in parts]) for k in FIELDS}
    return Result(c, tables, time.perf_counter() - t0)
